"""The energy budget of one step (diagnostics; issue "a free surface that
injects no energy"): the work each force did, split where it matters.

For a fluid particle of mass m = rho A_cell (kg/m per unit depth) the
pressure correction changed the velocity from u* to u = u* + du_p (stage 6),
so its kinetic energy changed by
    dE_p = m/2 (|u|^2 - |u*|^2) = m (u . du_p - |du_p|^2 / 2)      (J/m),
the work the pressure did on it in the step.  The surface-tension work is
taken as m dt a_st . u (J/m).  Sums are split between particles judged at
the free surface and interior ones, and the flags that changed since the
previous step are counted (the Dirichlet set's flicker).

One serialized loop: the float sums are then the same on every run and
thread count (a parallel float reduction is not).
"""

import taichi as ti

from ..kinds import FLUID, WALL


@ti.kernel
def step_work(vel: ti.template(), dvel: ti.template(), st_acc: ti.template(), kind: ti.template(),
              surface: ti.template(), surface_prev: ti.template(), with_st: ti.template(), mass: ti.f64,
              dt: ti.f64) -> ti.types.vector(4, ti.f64):
    """(pressure work on surface particles, on interior particles, surface-tension work (J/m),
    surface flags that changed); then surface_prev = surface.  dvel holds du_p of stage 6."""
    w_surface, w_interior, w_st, flips = 0.0, 0.0, 0.0, 0.0
    ti.loop_config(serialize=True)
    for i in range(vel.shape[0]):  # a range-for: serialize has no effect on a struct-for
        if kind[i] == FLUID:
            u = ti.cast(vel[i], ti.f64)
            du = ti.cast(dvel[i], ti.f64)
            de = mass * (u.dot(du) - 0.5 * du.dot(du))
            if surface[i] == 1:
                w_surface += de
            else:
                w_interior += de
            if ti.static(with_st):
                w_st += mass * dt * ti.cast(st_acc[i], ti.f64).dot(u)
        if kind[i] == FLUID or kind[i] == WALL:
            if surface[i] != surface_prev[i]:
                flips += 1.0
            surface_prev[i] = surface[i]
    return ti.Vector([w_surface, w_interior, w_st, flips])
