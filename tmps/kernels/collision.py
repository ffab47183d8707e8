"""Collision model (Koshizuka's textbook MPS; Lee et al. 2011, Comput. Methods
Appl. Mech. Engrg. 200, 1113): a stabiliser, switchable by ``collision``.

For a fluid particle i and any active neighbour j closer than the collision
distance that approaches it, i.e. v_n = (u_i - u_j) . e_ij > 0 with
e_ij = x_ij / r_ij, the normal relative velocity is reduced as in an
inelastic collision of equal masses with restitution e:
    du_i = -(1 + e)/2 v_n e_ij       (walls count as particles at rest)
and x_i moves by dt du_i (applied by correction.apply_velocity_change).
Fluid-wall pairs may have a distance of their own (``collision_wall_distance``,
0 = ``collision_distance``).  Measured (benchmarks/results/scheme/FINDINGS_candidates.md,
sixth pass): at 0.75 l0 the fluid-wall pairs quiet the still tank and damp the slow
flows (the U-tube, the slosh), and the fluid pairs raise the draining tank's discharge
coefficient; so the two distances are set apart.
"""

import taichi as ti

from ..kinds import FLUID
from .launch import kernel


@kernel
def collision_velocity(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                       nbr: ti.template(), r_col: float, r_col_wall: float, restitution: float,
                       dvel: ti.template()):
    """dvel_i from all approaching pairs closer than r_col (m; r_col_wall for a fluid-wall pair);
    gathers only."""
    for i in pos:
        du = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r2 = x_ij.dot(x_ij)
                r_c = ti.select(kind[j] == FLUID, r_col, r_col_wall)
                if r2 < r_c * r_c and r2 > 0.0:
                    e_ij = x_ij / ti.sqrt(r2)
                    v_n = (vel[i] - vel[j]).dot(e_ij)
                    if v_n > 0.0:
                        du -= 0.5 * (1.0 + restitution) * v_n * e_ij
        dvel[i] = du
