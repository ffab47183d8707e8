"""Reductions for the time-step control and the health checks.

Only order-independent reductions (max, integer counts) are done here, so the
results are deterministic whatever the thread count.
"""

import taichi as ti

from ..kinds import DEACTIVATED, FLUID


@ti.kernel
def max_fluid_speed(vel: ti.template(), kind: ti.template()) -> float:
    """max |u_i| over fluid particles (m/s)."""
    m = 0.0
    for i in vel:
        if kind[i] == FLUID:
            ti.atomic_max(m, vel[i].norm())
    return m


@ti.kernel
def count_nonfinite(pos: ti.template(), vel: ti.template(), p: ti.template(), kind: ti.template()) -> ti.i32:
    """Number of active particles with a NaN or inf in position, velocity or pressure."""
    n = 0
    for i in pos:
        if kind[i] != DEACTIVATED:
            s = pos[i].sum() + vel[i].sum() + p[i]
            bad = ti.math.isnan(s) or ti.math.isinf(s)
            n += ti.cast(bad, ti.i32)
    return n


@ti.kernel
def max_fluid_density(nd: ti.template(), kind: ti.template()) -> float:
    """max n*_i over fluid particles."""
    m = 0.0
    for i in nd:
        if kind[i] == FLUID:
            ti.atomic_max(m, nd[i])
    return m


@ti.kernel
def deactivate_outside(pos: ti.template(), kind: ti.template(), lo: ti.math.vec2, hi: ti.math.vec2) -> ti.i32:
    """Fluid particles outside the box [lo, hi] (m) become DEACTIVATED; returns how many (integer count)."""
    n = 0
    for i in pos:
        if kind[i] == FLUID:
            x = pos[i]
            if x[0] < lo[0] or x[0] > hi[0] or x[1] < lo[1] or x[1] > hi[1]:
                kind[i] = DEACTIVATED
                n += 1
    return n
