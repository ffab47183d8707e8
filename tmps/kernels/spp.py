"""Space potential particles (SPP; Tsuruta, Khayyer and Gotoh 2015, Int. J.
Comput. Fluid Dyn. 29, 100; the OpenMPS recipe): the weight of the virtual
p = 0 neighbour that completes a free-surface particle's neighbourhood.

For a fluid or pressure-wall particle i and the Laplacian radius re,
    n_i = sum_j w(r_ij, re) over all active neighbours (fluid, wall, dummy:
          the full geometric neighbourhood, so a particle beside a wall gets none)
    w_s = max(n0(re) - n_i, 0)
The virtual particle has p = 0 and u = u_i, so it enters only the pressure
equation's diagonal (``pressure.fill_matrix``); in the viscosity and the
divergence u_s - u_i = 0.  It is left out of the pressure gradient: there its
w_s / r_s stands in for a missing sum of w / r and over-pushes (measured: the
still tank blows up).  Gather: i writes only spp_w[i].
"""

import taichi as ti

from ..kinds import FLUID, WALL
from .weight import w


@ti.kernel
def spp_weights(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(), re: float,
                n0: float, wk: ti.template(), spp_w: ti.template()):
    """spp_w[i] = max(n0 - n_i, 0) at radius re (m) for fluid and wall particles, else 0."""
    for i in pos:
        ws = 0.0
        if kind[i] == FLUID or kind[i] == WALL:
            n = 0.0
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                n += w((pos[j] - pos[i]).norm(), re, wk)
            ws = ti.max(n0 - n, 0.0)
        spp_w[i] = ws
