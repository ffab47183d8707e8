"""The run loop: time-step control, output schedule, progress, failure handling.

Outputs in the run folder (README, "Outputs"):
    manifest.json            parameters, versions, counts, steps, wall time, status
    series.csv               one row per ``series_every`` of simulated time
    snapshots/snap_*.npz     the particle state every ``snapshot_every``

A run that stops on an error (a health check, an exception, Ctrl-C) writes a
final snapshot, flushes the series and records status "failed" with the reason.
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__, backend
from .outputs.files import atomic_write_json
from .outputs.series import SeriesWriter
from .outputs.snapshots import SnapshotWriter
from .scene import Scene


class RunDirExists(FileExistsError):
    """The output folder already holds results and --force was not given."""


class SimulationError(RuntimeError):
    """A health check stopped the run."""


OUTPUT_NAMES = ("manifest.json", "series.csv", "snapshots", "checkpoint", "frames", "vtk")


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out``; refuse to overwrite results unless ``force``."""
    existing = [n for n in OUTPUT_NAMES if (out / n).exists()]
    if existing and not force:
        raise RunDirExists(f"{out} already holds results ({', '.join(existing)}); "
                           "choose another --out or pass --force to replace them")
    for n in existing:
        target = out / n
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    out.mkdir(parents=True, exist_ok=True)


def choose_dt(scene: Scene, max_speed: float) -> float:
    """The time step (s): fixed, or CFL-adaptive for ``dt = 'auto'``.

    auto: dt = min(dt_max, courant l0 / max(u_max, u_ref), 0.125 l0^2 / nu,
                   sqrt(rho l0^3 / (2 pi sigma)))
    (Courant, with the scene's velocity scale u_ref as a floor so that a flow
    starting from rest does not take huge steps; explicit viscous diffusion;
    capillary wave limit of Brackbill et al. 1992, only with surface tension).
    """
    num, phys = scene.numerics, scene.physics
    if num.dt != "auto":
        return float(num.dt)
    l0 = num.l0
    dt = num.dt_max
    u = max(max_speed, scene.u_ref)
    if u > 0:
        dt = min(dt, num.courant * l0 / u)
    if phys.nu > 0:
        dt = min(dt, 0.125 * l0**2 / phys.nu)
    if phys.sigma > 0:
        dt = min(dt, math.sqrt(phys.rho * l0**3 / (2 * math.pi * phys.sigma)))
    return dt


@dataclass
class RunResult:
    out: Path
    status: str
    steps: int
    t: float
    wall_s: float
    reason: str = ""


class Progress:
    """A one-line progress report on stderr, at most once per ``every_s``."""

    def __init__(self, t_end: float, enabled: bool, every_s: float = 1.0):
        self.t_end, self.enabled, self.every_s = t_end, enabled, every_s
        self.t0 = time.monotonic()
        self.last = -1e9

    def show(self, t: float, step: int, final: bool = False) -> None:
        now = time.monotonic()
        if not self.enabled or (not final and now - self.last < self.every_s):
            return
        self.last = now
        el = now - self.t0
        rate = step / el if el > 0 else 0.0
        left = el * (self.t_end - t) / t if t > 0 else float("nan")
        eta = time.strftime("%H:%M:%S", time.gmtime(left)) if math.isfinite(left) else "--:--:--"
        sys.stderr.write(f"\r t = {t:.4f} / {self.t_end:.4f} s  step {step}  {rate:.0f} steps/s  "
                         f"left {eta}  ")
        if final:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run(scene: Scene, out: str | Path, *, force: bool = False, arch: str | None = None,
        progress: bool = True, surface_tension_factory=None) -> RunResult:
    """Simulate ``scene`` to its end time, writing outputs into ``out``."""
    out = Path(out)
    prepare_out_dir(out, force)
    values = scene.values
    backend.init(arch=arch, precision=values["precision"], threads=values["threads"] or None)

    import taichi as ti

    from .stepper import Solver

    solver = Solver(scene)
    if scene.physics.sigma > 0:
        from .surface_tension import SurfaceTension

        solver.surface_tension = SurfaceTension(solver)
    manifest = {
        "scene": scene.name, "status": "running", "reason": "",
        "params": values, "info": scene.info,
        "counts": scene.particles.counts(),
        "domain": [[scene.domain.x0, scene.domain.y0], [scene.domain.x1, scene.domain.y1]],
        "versions": {"tmps": __version__, "taichi": ".".join(map(str, ti.__version__)),
                     "numpy": np.__version__, "python": sys.version.split()[0]},
        "backend": vars(backend.current()),
        "constants": vars(solver.k),
        "steps": 0, "t": 0.0, "wall_s": 0.0,
    }
    atomic_write_json(out / "manifest.json", manifest)
    series = SeriesWriter(out / "series.csv")
    snaps = SnapshotWriter(out / "snapshots", scene.numerics.l0)

    t, step, dt = 0.0, 0, 0.0
    wall0 = time.monotonic()
    next_series, next_snap = 0.0, 0.0
    status, reason = "finished", ""
    prog = Progress(scene.t_end, progress)
    solver.initialise()

    written = {"series": None, "snap": None}  # time of the last row / snapshot

    def record(final: bool = False) -> None:
        nonlocal next_series, next_snap
        host = None
        if t >= next_series - 1e-12 or (final and written["series"] != t):
            written["series"] = t
            host = solver.state.host()
            row = {"t": t, "step": step, "dt": dt, "cg_iterations": solver.last.cg_iterations,
                   "cg_residual": solver.last.cg_residual, "max_speed": solver.max_speed()}
            if scene.observables is not None:
                row.update(scene.observables(host))
            series.add(row)
            while next_series <= t + 1e-12:
                next_series += scene.series_every if scene.series_every > 0 else math.inf
        if t >= next_snap - 1e-12 or (final and written["snap"] != t):
            written["snap"] = t
            snaps.write(t, step, host if host is not None else solver.state.host())
            while next_snap <= t + 1e-12:
                next_snap += scene.snapshot_every if scene.snapshot_every > 0 else math.inf

    try:
        record()
        fixed = scene.numerics.dt != "auto"
        n_fixed = int(round(scene.t_end / float(scene.numerics.dt))) if fixed else 0
        while (step < n_fixed) if fixed else (t < scene.t_end * (1 - 1e-12)):
            dt = choose_dt(scene, solver.max_speed())
            if not fixed:
                dt = min(dt, scene.t_end - t)
            solver.step(dt)
            step += 1
            t = step * dt if fixed else t + dt
            bad = solver.count_nonfinite()
            if bad:
                raise SimulationError(
                    f"{bad} particles have NaN or infinite values at step {step}, t = {t:.6f} s; "
                    "the run went unstable: reduce dt (or use --dt auto with a smaller courant)")
            record()
            prog.show(t, step)
    except KeyboardInterrupt:
        status, reason = "failed", f"interrupted by the user at step {step}, t = {t:.6f} s"
    except SimulationError as e:
        status, reason = "failed", str(e)
    except Exception as e:  # keep outputs, record the reason, then re-raise
        status, reason = "failed", f"{type(e).__name__}: {e}"
        _finish(out, manifest, series, snaps, solver, t, step, dt, wall0, status, reason, record)
        raise
    _finish(out, manifest, series, snaps, solver, t, step, dt, wall0, status, reason, record)
    prog.show(t, step, final=True)
    if status != "finished" and progress:
        sys.stderr.write(f"run failed: {reason}\n")
    return RunResult(out=out, status=status, steps=step, t=t, wall_s=time.monotonic() - wall0, reason=reason)


def _finish(out, manifest, series, snaps, solver, t, step, dt, wall0, status, reason, record) -> None:
    try:
        record(final=True)
    finally:
        series.flush()
        manifest.update(status=status, reason=reason, steps=step, t=t, wall_s=time.monotonic() - wall0,
                        stage_seconds=dict(solver.timer.total), neighbour_builds=solver.nl.builds)
        atomic_write_json(out / "manifest.json", manifest)
