"""Particle shifting: a regulariser of particle order that acts in slow flow too
(the delta+-SPH shift of Sun, Colagrossi, Marrone and Zhang 2017, Comput. Phys.
Commun. 211, 2, in MPS units), a stage after the pressure correction
(``shifting`` > 0; off by default).

    dr_i = -C re_s^2 sum_j [1 + R (W_ij / W(l0))^n] grad_i W_ij V_j

W is the Wendland C2 kernel of support re_s (``shift_radius``; h = re_s / 2,
W = 7/(4 pi h^2) (1 - q/2)^4 (1 + 2q), q = r/h), V_j the area of one particle,
R = ``shift_r`` (0.2) and n = ``shift_n`` (4) the anti-clustering term (pairs
closer than l0 push harder).  C (``shifting``) is per step, so unlike Lind et
al. 2012's D = A h |u| dt (Fickian) it does not vanish in still water, and unlike
the sum gradient's pair potential it does not scale with the pressure.

Every active neighbour (fluid, wall, dummy) counts, so a wall is a neighbour like
the fluid.  Only fluid particles move.  The free surface: with
lambda_i the smallest eigenvalue of the normalised moment matrix
A_i = (1/a0) sum_j x_ij (grad_i W_ij)^T V_j (1 in the bulk; a0 its value on the
perfect lattice, so the lattice's discretisation is divided out):
    lambda_i <  lambda_s (``shift_surface``, 0.4)      no shift (surface particles);
    lambda_i <  lambda_t (``shift_tangential``, 0.75)  tangential only: the normal
                n_i = -grad C_i / |grad C_i|, grad C_i = sum_j grad_i W_ij V_j,
                is projected out;
|dr_i| is capped at ``shift_cap`` l0.  Optionally (``shift_velocity``) the
velocity is carried to the new position, u_i += (grad u)_i dr_i with
(grad u)_i = sum_j (u_j - u_i) (grad_i W_ij)^T V_j.
"""

import numpy as np
import taichi as ti

from .. import geometry
from ..kinds import FLUID
from .correction import clipped_inverse
from .launch import kernel


def wendland(r: np.ndarray, re: float) -> np.ndarray:
    """Wendland C2 in 2D of support re (numpy, for the host constants)."""
    h = 0.5 * re
    q = np.asarray(r, dtype=np.float64) / h
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return 7.0 / (4.0 * np.pi * h * h) * t**4 * (1.0 + 2.0 * q)


def lattice_moment(lattice: str, l0: float, re: float, area: float) -> float:
    """a0: half the trace of sum_j x_ij (grad_i W_ij)^T V on the perfect lattice (1 for the continuum)."""
    span = re + 2 * l0
    pts = geometry.lattice_points(lattice, l0, (-span, -span), (span, span))
    c = pts[np.argmin(np.sum(pts**2, axis=1))]
    x = pts - c
    r = np.linalg.norm(x, axis=1)
    m = (r > 0) & (r < re)
    h = 0.5 * re
    q = r[m] / h
    f = -5.0 * 7.0 / (4.0 * np.pi * h * h) * (1.0 - 0.5 * q) ** 3 / (h * h)  # dW/dr / r
    return float(0.5 * np.sum(-f * r[m] ** 2) * area)


@kernel
def shift_compute(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                  nbr: ti.template(), re: float, area: float, w_l0: float, anti_r: float, anti_n: int,
                  coef: float, cap: float, lam_surface: float, lam_tangential: float, a0: float,
                  velocity: ti.template(), dr: ti.template(), du: ti.template()):
    """dr_i (m) and du_i (m/s) of every fluid particle (module docstring); coef = C re_s^2 (m^2),
    cap in m.  Gathers only."""
    h = 0.5 * re
    alpha = 7.0 / (4.0 * 3.141592653589793 * h * h)
    for i in pos:
        d = ti.Vector([0.0, 0.0])
        dv = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            grad_c = ti.Vector([0.0, 0.0])
            sh = ti.Vector([0.0, 0.0])
            a = ti.Matrix([[0.0, 0.0], [0.0, 0.0]])
            gu = ti.Matrix([[0.0, 0.0], [0.0, 0.0]])
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r2 = x_ij.dot(x_ij)
                if r2 > 0.0 and r2 < re * re:
                    q = ti.sqrt(r2) / h
                    t = 1.0 - 0.5 * q
                    wq = alpha * t * t * t * t * (1.0 + 2.0 * q)
                    f = -5.0 * alpha * t * t * t / (h * h)  # dW/dr / r (< 0)
                    gw = -f * area * x_ij  # grad_i W_ij V_j
                    grad_c += gw
                    sh += (1.0 + anti_r * (wq / w_l0) ** anti_n) * gw
                    a += x_ij.outer_product(gw)
                    if ti.static(velocity):
                        gu += (vel[j] - vel[i]).outer_product(gw)
            _, lam = clipped_inverse(a / a0, 1.0)
            d = -coef * sh
            if lam < lam_surface:
                d = ti.Vector([0.0, 0.0])
            elif lam < lam_tangential:
                gn = grad_c.norm()
                if gn > 0.0:
                    nrm = grad_c / gn
                    d -= d.dot(nrm) * nrm
            dn = d.norm()
            if dn > cap:
                d *= cap / dn
            if ti.static(velocity):
                dv = gu @ d
        dr[i] = d
        du[i] = dv


@kernel
def shift_apply(pos: ti.template(), vel: ti.template(), kind: ti.template(), dr: ti.template(),
                du: ti.template()):
    """x += dr, u += du for fluid particles."""
    for i in pos:
        if kind[i] == FLUID:
            pos[i] += dr[i]
            vel[i] += du[i]
