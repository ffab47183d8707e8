"""Particle number density (paper eq. 2): n_i = sum_{j != i} w(|r_ij|).

Summed over every active neighbour (fluid, pressure wall, dummy) within
``re`` (m); computed for fluid and pressure-wall particles.
"""

import taichi as ti

from .weight import w

from ..kinds import FLUID, WALL
from .launch import kernel


@kernel
def number_density(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(),
                   re: float, wk: ti.template(), nd: ti.template()):
    """nd[i] = sum_j w(r_ij, re) (eq. 2); 0 for dummy and deactivated particles."""
    for i in pos:
        s = 0.0
        if kind[i] == FLUID or kind[i] == WALL:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                r_ij = (pos[j] - pos[i]).norm()
                s += w(r_ij, re, wk)
        nd[i] = s
