"""Pressure gradient and the velocity / position correction (paper eq. 4 and the
correction that ends the semi-implicit step, paper section III).

    <grad p>_i = (d / n0) sum_j P_ij x_ij w(r_ij) / r_ij^2             (paper eq. 4)

at re = re_grad over non-dummy neighbours, with the pair term P_ij chosen by
the ``gradient`` parameter:

    pmin  P_ij = p_j - p_hat_i, p_hat_i = min(p_i, p_j) over the same
          neighbours (Koshizuka and Oka 1996; the paper's eq. 4).  Not
          antisymmetric: within re_grad of a p = 0 particle the pair forces
          have no reaction, and a still tank gains energy at its surface.
          Summed in one walk as sum_j p_j f_ij - p_hat_i sum_j f_ij,
          f_ij = x_ij w_ij / r_ij^2 (the same sum to round-off; the min, then
          the sum, in two walks took 7.1 against 4.5 ms on the paper preset).
    sum   P_ij = p_i + p_j: antisymmetric (the pair forces of i on j and of
          j on i are opposite, so momentum is conserved; OpenMPS's midpoint
          gradient; Khayyer and Gotoh 2008 build CMPS on it).  Not exact for
          a constant field on an incomplete neighbourhood: a dummy neighbour
          (no pressure of its own) therefore counts as p_j = p_i (a mirror,
          zero normal gradient); leaving it out would mean p_j = -p_i, a pull
          of 2 p_i toward every wall (measured: the dam break blows up at the
          far-wall impact).

Both forms take w_ij / r_ij^2 from ``weight.w_over_r2`` (one division).
Then for fluid particles u' = -(dt / rho) <grad p>_i, u = u* + u', x = x* + dt u'.
"""

import taichi as ti

from .weight import w_over_r2

from ..kinds import DUMMY, FLUID
from .launch import kernel

GRADIENTS = {"pmin": 0, "sum": 1}


@ti.func
def pair_factor(r2, re, wk: ti.template(), cached: ti.template(), pair_f, k):
    """w / r^2 of list slot k: from the pair cache, or computed (``weight.w_over_r2``)."""
    out = 0.0
    if ti.static(cached):
        out = pair_f[k]
    else:
        out = w_over_r2(r2, re, wk)
    return out


@kernel
def pressure_gradient(pos: ti.template(), p: ti.template(), kind: ti.template(), start: ti.template(),
                      nbr: ti.template(), re: float, wk: ti.template(), form: ti.template(), c_grad: float,
                      dvel: ti.template(), cached: ti.template(), pair_f: ti.template()):
    """dvel_i = -c_grad sum_j P_ij x_ij w_ij / r_ij^2;  c_grad = (dt/rho) d/n0;
    form = GRADIENTS[name] (module docstring).  With ``cached`` w_ij / r_ij^2 is the pair cache's
    pair_f[k] (``pressure.divergence_and_matrix``, same list, positions, radius and weight)."""
    for i in pos:
        du = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            g = ti.Vector([0.0, 0.0])
            if ti.static(form == GRADIENTS["pmin"]):
                # one walk: sum_j (p_j - p_hat) f_ij = sum_j p_j f_ij - p_hat sum_j f_ij, f_ij = x_ij w_ij / r_ij^2,
                # p_hat = the min of p_i and the p_j within re, taken in the same walk; a slot beyond re or
                # a dummy is selected away rather than branched over (``weight.w``: paper preset late in
                # its run 3.8 -> 3.5 ms a step, at 2 mm 0.40 -> 0.30 ms, the same bits)
                p_hat = p[i]
                f_sum = ti.Vector([0.0, 0.0])
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r2 = x_ij.dot(x_ij)
                    valid = (kind[j] != DUMMY) & (r2 < re * re)
                    p_hat = ti.select(valid, ti.min(p_hat, p[j]), p_hat)
                    f = x_ij * ti.select(valid, pair_factor(r2, re, wk, cached, pair_f, k), 0.0)
                    g += p[j] * f  # f = 0 for a pair that does not count: it adds exactly 0 (p is finite)
                    f_sum += f
                g -= p_hat * f_sum
            else:
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r2 = x_ij.dot(x_ij)
                    if r2 > 0.0:
                        p_j = p[i] if kind[j] == DUMMY else p[j]  # a dummy mirrors p_i
                        g += (p[i] + p_j) * x_ij * pair_factor(r2, re, wk, cached, pair_f, k)
            du = -c_grad * g
        dvel[i] = du


@kernel
def apply_velocity_change(pos: ti.template(), vel: ti.template(), kind: ti.template(), dvel: ti.template(),
                          dt: float):
    """u += du, x += dt du for fluid particles (pressure correction and collisions)."""
    for i in pos:
        if kind[i] == FLUID:
            vel[i] += dvel[i]
            pos[i] += dt * dvel[i]
