"""Stage 7 and the reductions for the time-step control and the health checks.

The energy budget (diagnostics of the free surface): for a fluid particle of
mass m = rho A_cell (kg/m per unit depth) the pressure correction changed the
velocity from u* to u = u* + du_p (stage 6), so its kinetic energy changed by
    dE_p = m/2 (|u|^2 - |u*|^2) = m (u . du_p - |du_p|^2 / 2)      (J/m),
the work the pressure did on it in the step.  The surface-tension work is
taken as m dt a_st . u (J/m).  Sums are split between particles judged at
the free surface and interior ones, and the flags that changed since the
previous step are counted (the Dirichlet set's flicker).  Those float sums
run in one serialized loop, so they are the same on every run and thread
count; the other reductions here are max and integer counts, which do not
depend on the order.
"""

import taichi as ti

from ..kinds import DEACTIVATED, FLUID, WALL
from .launch import kernel


@kernel
def max_fluid_speed(vel: ti.template(), kind: ti.template()) -> float:
    """max |u_i| over fluid particles (m/s)."""
    m = 0.0
    for i in vel:
        if kind[i] == FLUID:
            ti.atomic_max(m, vel[i].norm())
    return m


@kernel
def host_copy(pos: ti.template(), vel: ti.template(), p: ti.template(), nd: ti.template(), kind: ti.template(),
              surface: ti.template(), pos_out: ti.types.ndarray(dtype=ti.f64, ndim=2),
              vel_out: ti.types.ndarray(dtype=ti.f64, ndim=2), p_out: ti.types.ndarray(dtype=ti.f64, ndim=1),
              nd_out: ti.types.ndarray(dtype=ti.f64, ndim=1), kind_out: ti.types.ndarray(dtype=ti.i8, ndim=1),
              surface_out: ti.types.ndarray(dtype=ti.i8, ndim=1)) -> float:
    """The host's copy of the particle state in one launch (series rows, snapshots; the
    fields' own ``to_numpy`` took one launch each), in f64 whatever the state's precision;
    returns max |u_i| over fluid particles (m/s), the same reduction as ``max_fluid_speed``."""
    m = 0.0
    for i in pos:
        for d in ti.static(range(2)):
            pos_out[i, d] = ti.cast(pos[i][d], ti.f64)
            vel_out[i, d] = ti.cast(vel[i][d], ti.f64)
        p_out[i] = ti.cast(p[i], ti.f64)
        nd_out[i] = ti.cast(nd[i], ti.f64)
        kind_out[i] = ti.cast(kind[i], ti.i8)
        surface_out[i] = ti.cast(surface[i], ti.i8)
        if kind[i] == FLUID:
            ti.atomic_max(m, vel[i].norm())
    return m


@kernel
def step_end(pos: ti.template(), vel: ti.template(), dvel: ti.template(), p: ti.template(), nd: ti.template(),
             st_acc: ti.template(), kind: ti.template(), surface: ti.template(), surface_prev: ti.template(),
             with_st: ti.template(), mass: ti.f64, dt: ti.f64, lo: ti.math.vec2, hi: ti.math.vec2,
             budget: ti.template()) -> (ti.f64, ti.f64, ti.f64, ti.f64, ti.f64, ti.f64, ti.f64, ti.f64):
    """Stage 7 in one launch and one host read: the energy budget, deactivation and the
    health figures.

    First loop (serialized, so the float sums are the same on every run; the module
    docstring has the formulas): budget[0..3] += the pressure work on surface and on interior
    fluid particles, the surface-tension work (J/m) and the flags that changed; then
    surface_prev = surface.
    Second loop (parallel; only max and integer counts): active particles with a
    non-finite value; fluid outside [lo, hi] becomes DEACTIVATED; max |u| and max n*
    over the fluid left.  Returns (non-finite count, deactivated count, max |u| (m/s),
    max n*, budget[0], budget[1], budget[2], budget[3]): the budget so far comes with the
    health figures, so a series row reads it from the host."""
    w_surface, w_interior, w_st, flips = 0.0, 0.0, 0.0, 0.0
    ti.loop_config(serialize=True)
    for i in range(vel.shape[0]):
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
    for _ in range(1):
        budget[0] += w_surface
        budget[1] += w_interior
        budget[2] += w_st
        budget[3] += flips
    bad, left, umax, nmax = 0, 0, 0.0, 0.0
    for i in pos:
        if kind[i] != DEACTIVATED:
            s = pos[i].sum() + vel[i].sum() + p[i]
            if ti.math.isnan(s) or ti.math.isinf(s):
                bad += 1
        if kind[i] == FLUID:
            x = pos[i]
            if x[0] < lo[0] or x[0] > hi[0] or x[1] < lo[1] or x[1] > hi[1]:
                kind[i] = DEACTIVATED
                left += 1
            else:
                ti.atomic_max(umax, vel[i].norm())
                ti.atomic_max(nmax, nd[i])
    return (ti.cast(bad, ti.f64), ti.cast(left, ti.f64), ti.cast(umax, ti.f64), ti.cast(nmax, ti.f64), budget[0],
            budget[1], budget[2], budget[3])
