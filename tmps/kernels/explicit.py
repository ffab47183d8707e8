"""Explicit prediction, the first half of the paper's semi-implicit step (section
III): viscosity, gravity, external force.

Viscosity is the MPS Laplacian model (paper eq. 5 applied to u):
    <lap u>_i = (2d / (lambda n0)) sum_j (u_j - u_i) w(r_ij)     at re = re_visc,
summed over all active neighbours (walls and dummies carry u = 0: no slip).
Then u*_i = u_i + dt (nu <lap u>_i + g + f_i) and x*_i = x_i + dt u*_i for
fluid particles (paper eq. 3 without the pressure term, eq. 6 for f).
"""

import taichi as ti

from .weight import w

from ..kinds import FLUID
from .launch import kernel


@kernel
def explicit_acceleration(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                          nbr: ti.template(), re: float, wk: ti.template(), c_visc: float,
                          gravity: ti.math.vec2, acc: ti.template()):
    """acc_i = nu (2d/(lambda n0)) sum_j (u_j - u_i) w_ij + g;  c_visc = nu 2d/(lambda n0) (1/s)."""
    for i in pos:
        a = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            lap = ti.Vector([0.0, 0.0])
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                r_ij = (pos[j] - pos[i]).norm()
                lap += (vel[j] - vel[i]) * w(r_ij, re, wk)
            a = c_visc * lap + gravity
        acc[i] = a


@kernel
def add_acceleration(kind: ti.template(), extra: ti.template(), acc: ti.template()):
    """acc_i += extra_i (m/s^2) for fluid particles: a force stage's output, e.g. surface tension (eq. 6)."""
    for i in acc:
        if kind[i] == FLUID:
            acc[i] += extra[i]


@kernel
def predict(pos: ti.template(), vel: ti.template(), kind: ti.template(), acc: ti.template(), dt: float):
    """u* = u + dt acc,  x* = x + dt u*  (fluid only; walls are fixed)."""
    for i in pos:
        if kind[i] == FLUID:
            vel[i] += dt * acc[i]
            pos[i] += dt * vel[i]
