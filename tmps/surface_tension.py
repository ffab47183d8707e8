"""The surface-tension stage (paper III.2, eqs. 8 to 14 as restored in NOTES.md;
Himeno and Watanabe 1999): host side.

``runner.run`` builds ``SurfaceTension(solver)`` only when the scene's
sigma > 0, and ``Solver.explicit_forces`` calls ``add_acceleration`` after the
viscosity and gravity acceleration is in ``solver.state.acc`` and before the
prediction moves the particles.  A scene without surface tension therefore
compiles none of these kernels and allocates none of these fields.

The surface flags used are the previous step's judgement (the flags in
``solver.state.surface`` when the explicit stage runs; at the first step,
those of ``Solver.initialise``).  The kernels and the two [our reading, tmps]
choices (the outer-layer filter, the spreading of the force beneath the
surface) are documented in ``tmps/kernels/surface_tension.py``.

Stability (measured on scenes/droplet.py, zero gravity): the model needs a
grid-scale Ohnesorge number Oh_l0 = nu sqrt(rho / (sigma l0)) of about 0.4
(stable at 0.37 to 0.52, kinetic energy growing at 0.26 and below); with
water's viscosity (Oh_l0 = 0.005 at l0 = 0.5 mm) the surface layer of a free
drop heats up and breaks apart within about 0.05 s, also without the two
[our reading] choices and with smaller time steps.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from . import backend, geometry
from .kernels import surface_tension as kst

ROUND_OFF = 1.0e-6  # relative allowance on r_st: lattice neighbours at exactly re_st l0 count
R_CONE = 1.5  # l0, reach of the outer-layer scan cone (between the 1st and 2nd lattice shells)
COS_SPREAD = 0.5  # cos 60 deg: half-angle of the cone beneath a surface particle that shares its force


class SurfaceTension:
    """Surface-tension acceleration of fluid surface particles (SI units).

    Parameters (keywords, for studies; the runner uses the defaults):
        spread_radius  m, radius r_s over which the force of a surface particle
                       is shared with the fluid beneath it; None = re_grad
                       (the pressure-gradient radius), 0 = no spreading.
        r_cone         m, reach of the outer-layer scan cone; None = 1.5 l0.

    Fields (allocated here, N = particle count):
        force     (N, 2) N/m, the paper's force per outer fluid particle (before spreading)
        acc       (N, 2) m/s^2, the acceleration added to solver.state.acc
        partners  (N,) number of partners found; -1 for particles that were not
                  fluid outer particles
        outer     (N,) 1 = surface particle of the model (outer layer)
        normal    (N, 2) unit outward normal of outer particles (0 elsewhere)
    """

    def __init__(self, solver, *, spread_radius: float | None = None, r_cone: float | None = None):
        """Constants from ``solver`` (sigma N/m, rho kg/m^3, re_st in l0, l0 m) and the fields."""
        phys, num = solver.phys, solver.num
        if phys.sigma <= 0:
            raise ValueError("SurfaceTension needs sigma > 0 (the stage must not exist otherwise)")
        if phys.re_st <= 0 or phys.re_st > num.re_max:
            raise ValueError(f"re_st = {phys.re_st} l0 must be in (0, re_max = {num.re_max}] "
                             "(the neighbour list only covers re_max)")
        self.sigma = float(phys.sigma)  # N/m
        self.r_st = float(phys.re_st * num.l0)  # m, partner search radius
        self.mass = float(phys.rho * geometry.cell_area(num.lattice, num.l0))  # kg/m, per unit depth
        self.re_n = float(solver.k.re_pnd)  # m, radius of the outward-normal estimate
        self.r_cone = float(R_CONE * num.l0 if r_cone is None else r_cone)  # m
        self.r_spread = float(solver.k.re_grad if spread_radius is None else spread_radius)  # m
        if max(self.r_cone, self.r_spread) > solver.k.r_list:
            raise ValueError("the surface-tension radii must not exceed the neighbour-list radius")
        self.wk = solver.wk
        n = solver.state.n
        real = backend.real()
        self.force = ti.Vector.field(2, real, n)
        self.acc = ti.Vector.field(2, real, n)
        self.normal = ti.Vector.field(2, real, n)
        self.wsum = ti.field(real, n)
        self.partners = ti.field(ti.i32, n)
        self.outer = ti.field(ti.i32, n)

    def add_acceleration(self, solver) -> None:
        """solver.state.acc += surface-tension acceleration (m/s^2) of fluid particles (eqs. 8 to 12)."""
        s, nl = solver.state, solver.nl
        kst.outer_layer(s.pos, s.kind, s.surface, nl.start, nl.nbr, self.re_n, self.wk, self.r_cone,
                        self.outer, self.normal)
        kst.surface_tension_force(s.pos, s.kind, self.outer, nl.start, nl.nbr, self.r_st * (1.0 + ROUND_OFF),
                                  self.sigma, self.force, self.partners)
        kst.spread_weights(s.pos, s.kind, nl.start, nl.nbr, self.force, self.normal, self.r_spread, COS_SPREAD,
                           self.wsum)
        kst.spread_force(s.pos, s.kind, nl.start, nl.nbr, self.force, self.normal, self.wsum, self.r_spread,
                         COS_SPREAD, 1.0 / self.mass, s.acc, self.acc)

    def partner_fraction(self) -> float:
        """Fraction (0..1) of the fluid outer particles of the last call that found >= 2 partners."""
        c = self.partners.to_numpy()
        c = c[c >= 0]
        return float(np.mean(c >= 2)) if len(c) else float("nan")

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies of the last call: force (N, 2) N/m, acc (N, 2) m/s^2, partners (N,),
        outer (N,) bool, normal (N, 2)."""
        return {"force": self.force.to_numpy().astype(np.float64),
                "acc": self.acc.to_numpy().astype(np.float64),
                "partners": self.partners.to_numpy(),
                "outer": self.outer.to_numpy().astype(bool),
                "normal": self.normal.to_numpy().astype(np.float64)}
