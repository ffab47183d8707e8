"""The health policy: after each step, read its ``StepStats`` and stop the run
(``SimulationError``) or warn.  Every message names what happened, where, and
the parameter to change.  docs/method.md, "Health checks", lists the limits.
"""

from __future__ import annotations

import warnings

from .params import Numerics

COURANT_FATAL = 1.0  # u_max dt / l0 above this: particles jump over neighbours
DENSITY_FATAL = 3.0  # max n*/n0 above this: particles have collapsed onto each other
CG_FAIL_STREAK = 20  # consecutive solves at the iteration cap


class SimulationError(RuntimeError):
    """A health check stopped the run."""


class Health:
    """Health checks of one run; ``warned`` counts what was only warned about."""

    def __init__(self, numerics: Numerics):
        self.l0, self.solver = numerics.l0, numerics.solver
        self.warned = {"left_domain": 0, "cg_cap": 0, "coarse_dropped": 0}
        self.cg_streak = 0

    def check(self, stats, dt: float, where: str) -> None:
        """Raise SimulationError for a fatal condition of the step just taken; warn otherwise.

        ``stats`` is the step's ``StepStats``, dt (s) its time step, ``where``
        "at step N, t = T s"."""
        if stats.nonfinite:
            raise SimulationError(f"{stats.nonfinite} particles have NaN or infinite values {where}: the run went "
                                  "unstable; reduce dt (or use --dt auto with a smaller courant)")
        if stats.left_domain:
            if self.warned["left_domain"] == 0:
                warnings.warn(f"{stats.left_domain} particles left the domain {where} and were deactivated; later "
                              "departures are only counted (manifest: warnings.left_domain)", RuntimeWarning,
                              stacklevel=3)
            self.warned["left_domain"] += stats.left_domain
        if stats.coarse_dropped:
            if self.warned["coarse_dropped"] == 0:
                warnings.warn(f"the pressure solve's deflation could not use its coarse space {where} and ran as "
                              "the plain SSOR CG (the same tolerance, several times the iterations), most likely because "
                              "its coarse matrix was singular, as it is where fluid has no free surface and "
                              "compressibility = 0; later steps like it are only counted (manifest: "
                              "warnings.coarse_dropped)",
                              RuntimeWarning, stacklevel=3)
            self.warned["coarse_dropped"] += 1
        u = stats.max_speed
        courant = u * dt / self.l0
        if courant > COURANT_FATAL:
            raise SimulationError(f"Courant number {courant:.2f} (u_max = {u:.3g} m/s, dt = {dt:.3g} s) "
                                  f"exceeds {COURANT_FATAL} {where}: reduce dt (or use --dt auto)")
        ls = self.solver
        if stats.cg_iterations >= ls.cg_max_iter and stats.cg_residual > ls.cg_tol:
            self.cg_streak += 1
            self.warned["cg_cap"] += 1
            if self.cg_streak >= CG_FAIL_STREAK:
                raise SimulationError(f"the pressure solve hit cg_max_iter = {ls.cg_max_iter} without reaching "
                                      f"cg_tol = {ls.cg_tol:g} for {self.cg_streak} steps {where} (residual "
                                      f"{stats.cg_residual:.2e}): raise cg_max_iter or cg_tol, or reduce dt")
        else:
            self.cg_streak = 0
        if stats.max_density_ratio > DENSITY_FATAL:
            raise SimulationError(f"particles collapsed onto each other (max n*/n0 = {stats.max_density_ratio:.2f} "
                                  f"> {DENSITY_FATAL}) {where}: reduce dt, or keep the collision model on")
