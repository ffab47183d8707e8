"""The surface-tension stage (paper III.2, eqs. 8 to 14; after
Himeno and Watanabe 1999): host side.

The Solver builds this stage only when the scene's sigma > 0, so a scene
without surface tension compiles none of these kernels and allocates none of
these fields.  Step 2a calls ``compute`` after the viscosity and gravity
acceleration (step 2) and before the prediction (step 2b); the stage reads
the particle state and the neighbour list and writes only its own fields,
``acc`` among them, which the Solver adds to the particle acceleration.

The surface flags it reads are those of the previous step's judgement
(step 4; at the first step, those of ``Solver.initialise``): the flags of
x* do not exist yet when the explicit forces are computed.  The kernels and
the two [our reading, tmps] choices (the outer-layer filter, the spreading of
the force beneath the surface) are documented in
``tmps/kernels/surface_tension.py``.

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

from . import backend
from .constants import Constants
from .kernels import surface_tension as kst
from .kernels.neighbours import NeighbourList
from .particles import ParticleState

ROUND_OFF = 1.0e-6  # relative allowance on r_st: lattice neighbours at exactly re_st l0 count
R_CONE = 1.5  # l0, reach of the outer-layer scan cone (between the 1st and 2nd lattice shells)
COS_SPREAD = 0.5  # cos 60 deg: half-angle of the cone beneath a surface particle that shares its force


class SurfaceTension:
    """Surface-tension acceleration of fluid surface particles (SI units).

    Parameters (keywords, for studies; the Solver uses the defaults):
        spread_radius  m, radius r_s over which the force of a surface particle
                       is shared with the fluid beneath it; None = r_grad
                       (the pressure-gradient radius), 0 = no spreading.
        r_cone         m, reach of the outer-layer scan cone; None = 1.5 l0.

    Fields (allocated here, N = particle count):
        force     (N, 2) N/m, the paper's force per outer fluid particle (before spreading)
        acc       (N, 2) m/s^2, the stage's output: the surface-tension acceleration
        partners  (N,) number of partners found; -1 for particles that were not
                  fluid outer particles
        outer     (N,) 1 = surface particle of the model (outer layer)
        normal    (N, 2) unit outward normal of outer particles (0 elsewhere)
    """

    def __init__(self, count: int, const: Constants, sigma: float, re_st: float, l0: float, weight: int, *,
                 spread_radius: float | None = None, r_cone: float | None = None):
        """sigma (N/m), re_st (l0, partner search radius), l0 (m); the rest from ``const``."""
        if sigma <= 0:
            raise ValueError("SurfaceTension needs sigma > 0 (the stage must not exist otherwise)")
        self.sigma = float(sigma)  # N/m
        self.r_st = float(re_st * l0)  # m, partner search radius
        self.particle_mass = const.particle_mass  # kg/m, per unit depth
        self.r_normal = float(const.r_pnd)  # m, radius of the outward-normal estimate
        self.r_cone = float(R_CONE * l0 if r_cone is None else r_cone)  # m
        self.r_spread = float(const.r_grad if spread_radius is None else spread_radius)  # m
        if max(self.r_cone, self.r_spread, self.r_st) > const.r_list:
            raise ValueError("the surface-tension radii must not exceed the neighbour-list radius")
        self.wk = weight
        real = backend.real()
        self.force = ti.Vector.field(2, real, count)
        self.acc = ti.Vector.field(2, real, count)
        self.normal = ti.Vector.field(2, real, count)
        self.wsum = ti.field(real, count)
        self.partners = ti.field(ti.i32, count)
        self.outer = ti.field(ti.i32, count)

    def compute(self, s: ParticleState, nl: NeighbourList) -> None:
        """acc = surface-tension acceleration (m/s^2) of fluid particles (eqs. 8 to 12)."""
        kst.outer_layer(s.pos, s.kind, s.surface, nl.start, nl.nbr, self.r_normal, self.wk, self.r_cone,
                        self.outer, self.normal)
        kst.surface_tension_force(s.pos, s.kind, self.outer, nl.start, nl.nbr, self.r_st * (1.0 + ROUND_OFF),
                                  self.sigma, self.force, self.partners)
        kst.spread_weights(s.pos, s.kind, nl.start, nl.nbr, self.force, self.normal, self.r_spread, COS_SPREAD,
                           self.wsum)
        kst.spread_force(s.pos, s.kind, nl.start, nl.nbr, self.force, self.normal, self.wsum, self.r_spread,
                         COS_SPREAD, 1.0 / self.particle_mass, self.acc)

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies of the last call: force (N, 2) N/m, acc (N, 2) m/s^2, partners (N,),
        outer (N,) bool, normal (N, 2)."""
        return {"force": self.force.to_numpy().astype(np.float64),
                "acc": self.acc.to_numpy().astype(np.float64),
                "partners": self.partners.to_numpy(),
                "outer": self.outer.to_numpy().astype(bool),
                "normal": self.normal.to_numpy().astype(np.float64)}
