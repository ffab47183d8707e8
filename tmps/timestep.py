"""The time-step policy: a fixed dt, or the CFL-adaptive one, and the clock
that lands a run on its end time."""

from __future__ import annotations

import math

from .scene import Scene


def choose_dt(scene: Scene, max_speed: float, previous: float = 0.0) -> float:
    """The time step (s): fixed, or CFL-adaptive for ``dt = 'auto'``.

    auto: dt = min(dt_max, courant l0 / U, 0.125 l0^2 / nu,
                   f_cap sqrt(rho l0^3 / (2 pi sigma)))
    (Courant; explicit viscous diffusion; capillary wave limit of Brackbill
    et al. 1992, only with surface tension; f_cap = ``capillary_factor``, 1 by
    default).  ``max_speed`` is u_max (m/s) of
    the current state, ``previous`` the dt of the step before (0 at the start).

    The Courant speed U (``courant_speed``):
      u_ref  U = max(u_max, u_ref), the scene's velocity scale as a floor, so a
             flow that starts from rest takes no large first steps.  A flow
             slower than u_ref never leaves the floor (the paper's pipe case
             took 14,355 steps where 2 s / (0.2 l0 / u_ref) predicts 14,348).
      u_max  U = u_max, the state's own speed.  The first step is the u_ref one;
             after it dt grows by at most ``dt_growth`` per step (and shrinks at
             once when u_max rises).  The growth limit keeps dt smooth: the
             number-density source scales like 1/dt^2, and a still tank feels an
             abrupt change of dt (``last_steps``).
    """
    ts, phys = scene.numerics.time, scene.physics
    if ts.dt != "auto":
        return float(ts.dt)
    l0 = scene.numerics.l0
    dt = ts.dt_max
    by_state = ts.courant_speed == "u_max" and previous > 0
    u = max_speed if by_state else max(max_speed, scene.u_ref)
    if by_state:
        dt = min(dt, ts.dt_growth * previous)
    if u > 0:
        dt = min(dt, ts.courant * l0 / u)
    if phys.nu > 0:
        dt = min(dt, 0.125 * l0**2 / phys.nu)
    if phys.sigma > 0:
        cap = scene.numerics.tension.capillary_factor
        dt = min(dt, cap * math.sqrt(phys.rho * l0**3 / (2 * math.pi * phys.sigma)))
    return dt


def last_steps(dt: float, remaining: float) -> float:
    """dt, shortened so that equal steps land on t_end: remaining / n with
    n = ceil(remaining / dt).

    The number-density part of the source term scales like 1/dt^2, so a
    resting state feels any change of dt: a last step 20 % shorter than the
    others raised a still tank's kinetic energy 100 times (measured).  Taking
    the remainder in n equal steps from the start changes dt by at most dt / n
    at a time, and never leaves a sliver."""
    n = max(1, math.ceil(remaining / dt * (1.0 - 1e-12)))
    return remaining / n if n > 1 else remaining


class Clock:
    """Simulated time t (s), step count and the last dt of one run.

    A fixed dt runs round(t_end / dt) steps and sets t = step dt (no drift);
    ``auto`` adds each step's dt and shortens the last two (``last_steps``).
    """

    def __init__(self, scene: Scene, t: float = 0.0, step: int = 0, dt: float = 0.0):
        self.scene, self.t, self.step, self.dt = scene, t, step, dt
        self.t_end = scene.t_end
        self.fixed = scene.numerics.time.dt != "auto"
        self.n_fixed = int(round(self.t_end / float(scene.numerics.time.dt))) if self.fixed else 0

    def running(self) -> bool:
        """True while the end time has not been reached."""
        return self.step < self.n_fixed if self.fixed else self.t < self.t_end * (1 - 1e-12)

    def next_dt(self, max_speed: float) -> float:
        """The dt of the coming step, from u_max (m/s) of the current state."""
        self.dt = choose_dt(self.scene, max_speed, self.dt)
        if not self.fixed:
            self.dt = last_steps(self.dt, self.t_end - self.t)
        return self.dt

    def advance(self) -> None:
        """Count the step just taken with ``dt``."""
        self.step += 1
        self.t = self.step * self.dt if self.fixed else self.t + self.dt

    def where(self) -> str:
        return f"at step {self.step}, t = {self.t:.6f} s"
