"""The surface-tension stage (paper III.2, eqs. 8 to 14 as restored in NOTES.md;
Himeno and Watanabe 1999): host side.

``runner.run`` builds ``SurfaceTension(solver)`` only when the scene's
sigma > 0, and ``Solver.explicit_forces`` calls ``add_acceleration`` after the
viscosity and gravity acceleration is in ``solver.state.acc`` and before the
prediction moves the particles.  A scene without surface tension therefore
compiles none of these kernels and allocates none of these fields.

The surface flags used are the previous step's judgement (the flags in
``solver.state.surface`` when the explicit stage runs); at the first step,
those of ``Solver.initialise``.  The kernel is in
``tmps/kernels/surface_tension.py``.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from . import backend, geometry
from .kernels import surface_tension as kst

# relative allowance on the partner radius: lattice neighbours at exactly
# re_st l0 count despite round-off in |x_ij|
ROUND_OFF = 1.0e-6


import os
R_CONE = float(os.environ.get("R_CONE", "1.5"))
MODE = int(os.environ.get("ST_MODE", "0"))  # l0, reach of the outer-layer scan cone


class SurfaceTension:
    """Surface-tension acceleration of fluid surface particles (SI units).

    Fields (allocated here, N = particle count):
        acc       (N, 2) m/s^2, the surface-tension acceleration of the last call
        partners  (N,) number of partner surface particles found; -1 for particles
                  that were not fluid surface particles at the last call
    """

    def __init__(self, solver):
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
        self.r_cone = float(R_CONE * num.l0)  # m
        self.wk = solver.wk
        n = solver.state.n
        self.acc = ti.Vector.field(2, backend.real(), n)
        self.partners = ti.field(ti.i32, n)
        self.outer = ti.field(ti.i32, n)

    def add_acceleration(self, solver) -> None:
        """solver.state.acc += a_i (m/s^2) for fluid particles flagged at the surface (eqs. 8-14)."""
        s, nl = solver.state, solver.nl
        kst.outer_layer(s.pos, s.kind, s.surface, nl.start, nl.nbr, self.re_n, self.wk, self.r_cone, self.outer)
        kst.surface_tension_acceleration(s.pos, s.kind, self.outer, nl.start, nl.nbr,
                                         self.r_st * (1.0 + ROUND_OFF), self.sigma, 1.0 / self.mass,
                                         s.acc, self.acc, self.partners, MODE)

    def partner_fraction(self) -> float:
        """Fraction (0..1) of the fluid surface particles of the last call that found >= 2 partners."""
        c = self.partners.to_numpy()
        c = c[c >= 0]
        return float(np.mean(c >= 2)) if len(c) else float("nan")

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies: ``acc`` (N, 2) m/s^2 and ``partners`` (N,) of the last call."""
        return {"acc": self.acc.to_numpy().astype(np.float64), "partners": self.partners.to_numpy(),
                "outer": self.outer.to_numpy().astype(bool)}
