"""The run loop: time-step control, output schedule, health, checkpoints.

Outputs in the run folder (README, "Outputs"):
    manifest.json            parameters, versions, counts, steps, wall time, status
    series.csv               one row per ``series_every`` of simulated time
    snapshots/snap_*.npz     the particle state every ``snapshot_every``
    checkpoint/state.npz     everything needed to resume bit for bit
    frames/*.png             with ``frames_every``: frames rendered during the run
    vtk/*.vtu, vtk/run.pvd   with ``vtk``: ParaView files, one per snapshot

Health checks run every step (``check_health``).  A fatal one, an exception,
Ctrl-C or SIGTERM stops the run after the current step: it writes a final
snapshot and a checkpoint, flushes the series, records status "failed" (or
"interrupted") with the reason, and nothing written so far is lost.
"""

from __future__ import annotations

import math
import shutil
import signal
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__, backend
from .outputs.files import atomic_savez, atomic_write_json
from .outputs.series import SeriesWriter
from .outputs.snapshots import SnapshotWriter, list_snapshots, load_snapshot
from .scene import Scene


class RunDirExists(FileExistsError):
    """The output folder already holds results and --force was not given."""


class SimulationError(RuntimeError):
    """A health check stopped the run."""


class Interrupted(RuntimeError):
    """SIGINT or SIGTERM asked the run to stop."""


OUTPUT_NAMES = ("manifest.json", "series.csv", "snapshots", "checkpoint", "frames", "vtk")

# health limits (the README documents them)
COURANT_FATAL = 1.0  # u_max dt / l0 above this: particles jump over neighbours
DENSITY_FATAL = 3.0  # max n*/n0 above this: particles have collapsed onto each other
CG_FAIL_STREAK = 20  # consecutive solves at the iteration cap
TIMED_FROM_STEP = 10  # stage_seconds count the steps after this one


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out``; refuse to overwrite results unless ``force``."""
    existing = [n for n in OUTPUT_NAMES if (out / n).exists()]
    if existing and not force:
        raise RunDirExists(f"{out} already holds results ({', '.join(existing)}); "
                           "choose another --out, pass --force to replace them, or --resume to continue")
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


def last_steps(dt: float, remaining: float) -> float:
    """dt, shortened so the run lands on t_end without a tiny last step: the
    MPS pressure scales like 1/dt (source terms), so a sliver of a step would
    give a pressure spike.  The last two steps share the remainder."""
    if remaining <= dt:
        return remaining
    if remaining < 2.0 * dt:
        return 0.5 * remaining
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
        self.step0 = None
        self.sim0 = None

    def show(self, t: float, step: int, final: bool = False) -> None:
        now = time.monotonic()
        if self.step0 is None:
            self.step0, self.sim0 = step, t
        if not self.enabled or (not final and now - self.last < self.every_s):
            return
        self.last = now
        el = now - self.t0
        rate = (step - self.step0) / el if el > 0 else 0.0
        done = t - self.sim0
        left = el * (self.t_end - t) / done if done > 0 else float("nan")
        eta = time.strftime("%H:%M:%S", time.gmtime(left)) if math.isfinite(left) else "--:--:--"
        sys.stderr.write(f"\r t = {t:.4f} / {self.t_end:.4f} s  step {step}  {rate:.0f} steps/s  left {eta}  ")
        if final:
            sys.stderr.write("\n")
        sys.stderr.flush()


class StopSignals:
    """Turn SIGINT / SIGTERM into a flag checked after each step (main thread only)."""

    def __init__(self):
        self.received = None
        self._old = {}

    def __enter__(self):
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.received = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


class Runner:
    """One run of one scene into one folder."""

    def __init__(self, scene: Scene, out: str | Path, *, arch: str | None = None, progress: bool = True,
                 frames_every: float = 0.0, vtk: bool = False, checkpoint_every: float = 0.0, gui: bool = False):
        self.scene, self.out = scene, Path(out)
        self.gui = LiveWindow(scene) if gui else None
        self.progress_on = progress
        self.frames_every, self.vtk, self.checkpoint_every = frames_every, vtk, checkpoint_every
        values = scene.values
        backend.init(arch=arch, precision=values["precision"], threads=values["threads"] or None)
        from .stepper import Solver

        self.solver = Solver(scene)
        if scene.physics.sigma > 0:
            from .surface_tension import SurfaceTension

            self.solver.surface_tension = SurfaceTension(self.solver)
        self.t, self.step, self.dt = 0.0, 0, 0.0
        self.next = {"series": 0.0, "snap": 0.0, "frame": 0.0, "gui": 0.0, "checkpoint": checkpoint_every}
        self.written = {"series": None, "snap": None}
        self.warned = {"left_domain": 0, "cg_cap": 0}
        self.cg_streak = 0
        self.frames = 0
        self.wall_before = 0.0  # wall time of earlier segments of a resumed run
        self.wall0 = None  # monotonic time the loop started

    # -- setup --------------------------------------------------------------
    def start(self, force: bool) -> None:
        prepare_out_dir(self.out, force)
        self._open_writers(resume=False)
        self.solver.initialise()
        self._write_manifest("running")

    def resume(self) -> None:
        ck = self.out / "checkpoint" / "state.npz"
        if not ck.exists():
            raise FileNotFoundError(f"no checkpoint to resume from: {ck}")
        with np.load(ck, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        if data["pos"].shape[0] != self.solver.state.n:
            raise ValueError("the checkpoint does not match this scene (particle count differs); "
                             "resume with the same scene, preset and parameters")
        self.solver.state.load(data)
        self.solver.nl.restore(data)
        self.t, self.step, self.dt = float(data["t"]), int(data["step"]), float(data["dt"])
        self.solver.last.cg_iterations = int(data["cg_iterations"])
        self.solver.last.cg_residual = float(data["cg_residual"])
        for k in self.next:
            self.next[k] = float(data["next_" + k])
        self.frames = int(data["frames"])
        self.wall_before = float(data["wall_s"])
        self._open_writers(resume=True)
        self._write_manifest("running")

    def _open_writers(self, resume: bool) -> None:
        self.series = SeriesWriter(self.out / "series.csv")
        self.snaps = SnapshotWriter(self.out / "snapshots", self.scene.numerics.l0)
        self.pvd = None
        if self.vtk:
            from .outputs.vtk import PvdWriter

            (self.out / "vtk").mkdir(parents=True, exist_ok=True)
            self.pvd = PvdWriter(self.out / "vtk" / "run.pvd", resume=resume)
        if resume:
            # outputs written after the checkpoint are recomputed identically: drop them
            self.series.load_existing(keep_until=self.t)
            snaps = list_snapshots(self.out)
            for f in snaps:
                if float(load_snapshot(f)["t"]) > self.t + 1e-12:
                    f.unlink()
            self.snaps.index = len(list_snapshots(self.out))
            self.written = {"series": self.t, "snap": self.t}

    def _write_manifest(self, status: str, reason: str = "") -> None:
        import taichi as ti

        sc = self.scene
        wall = self.wall_before + (time.monotonic() - self.wall0 if self.wall0 is not None else 0.0)
        man = {
            "scene": sc.name, "status": status, "reason": reason,
            "params": sc.values, "info": sc.info, "counts": sc.particles.counts(),
            "domain": [[sc.domain.x0, sc.domain.y0], [sc.domain.x1, sc.domain.y1]],
            "versions": {"tmps": __version__, "taichi": ".".join(map(str, ti.__version__)),
                         "numpy": np.__version__, "python": sys.version.split()[0]},
            "backend": vars(backend.current()), "constants": vars(self.solver.k),
            "steps": self.step, "t": self.t, "wall_s": wall,
            "stage_seconds": dict(self.solver.timer.total), "timed_from_step": min(self.step, TIMED_FROM_STEP),
            "neighbour_builds": self.solver.nl.builds,
            "frames": self.frames, "warnings": dict(self.warned),
        }
        atomic_write_json(self.out / "manifest.json", man)

    # -- outputs ------------------------------------------------------------
    def _due(self, what: str, every: float) -> bool:
        if self.t >= self.next[what] - 1e-12:
            while self.next[what] <= self.t + 1e-12:
                self.next[what] += every if every > 0 else math.inf
            return True
        return False

    def record(self, final: bool = False) -> None:
        sc, solver = self.scene, self.solver
        host = None
        if self._due("series", sc.series_every) or (final and self.written["series"] != self.t):
            self.written["series"] = self.t
            host = solver.state.host()
            row = {"t": self.t, "step": self.step, "dt": self.dt, "cg_iterations": solver.last.cg_iterations,
                   "cg_residual": solver.last.cg_residual, "max_speed": solver.max_speed()}
            if sc.observables is not None:
                row.update(sc.observables(host))
            for probe in sc.probes:
                row[probe.name] = probe(host)
            self.series.add(row)
        if self._due("snap", sc.snapshot_every) or (final and self.written["snap"] != self.t):
            self.written["snap"] = self.t
            host = host if host is not None else solver.state.host()
            self.snaps.write(self.t, self.step, host)
            if self.pvd is not None:
                from .outputs.vtk import write_vtu

                vtu = self.out / "vtk" / f"snap_{self.snaps.index - 1:06d}.vtu"
                write_vtu(vtu, host["pos"], host["vel"], host["p"], host["n"], host["kind"], host["surface"],
                          t=self.t)
                self.pvd.add(self.t, vtu)
        if self.frames_every > 0 and self._due("frame", self.frames_every):
            host = host if host is not None else solver.state.host()
            self._render(host)
        if self.gui is not None and self._due("gui", self.gui.every):
            self.gui.show(host if host is not None else solver.state.host(), self.t)
        if self.checkpoint_every > 0 and self._due("checkpoint", self.checkpoint_every):
            self.checkpoint()

    def _render(self, host: dict) -> None:
        from .render import frame_path, render_frame

        with self.solver.timer("output_frames"):
            d = self.scene.domain
            snap = dict(host, t=self.t, l0=self.scene.numerics.l0)
            dom = ((d.x0 - 8 * self.scene.numerics.l0, d.y0 - 8 * self.scene.numerics.l0),
                   (d.x1 + 8 * self.scene.numerics.l0, d.y1))
            render_frame(snap, frame_path(self.out / "frames", self.frames, prefix="run_pressure"),
                         what="pressure", l0=self.scene.numerics.l0, domain=dom)
            self.frames += 1

    def checkpoint(self) -> None:
        """Everything needed to continue bit for bit: state, warm start, neighbour list, schedule."""
        s = self.solver.state
        host = s.host()
        data = dict(host, x=s.x.to_numpy(), t=self.t, step=self.step, dt=self.dt,
                    cg_iterations=self.solver.last.cg_iterations, cg_residual=self.solver.last.cg_residual,
                    frames=self.frames, wall_s=self.wall_before + time.monotonic() - (self.wall0 or time.monotonic()),
                    **{"next_" + k: v for k, v in self.next.items()}, **self.solver.nl.dump())
        atomic_savez(self.out / "checkpoint" / "state.npz", compress=False, **data)

    # -- health ---------------------------------------------------------------
    def check_health(self) -> None:
        """Stop (SimulationError) or warn; the message names what happened and what to change."""
        solver, num = self.solver, self.scene.numerics
        where = f"at step {self.step}, t = {self.t:.6f} s"
        bad = solver.count_nonfinite()
        if bad:
            raise SimulationError(f"{bad} particles have NaN or infinite values {where}: the run went unstable; "
                                  "reduce dt (or use --dt auto with a smaller courant)")
        left = solver.deactivate_outside()
        if left:
            if self.warned["left_domain"] == 0:
                warnings.warn(f"{left} particles left the domain {where} and were deactivated; later departures "
                              "are only counted (manifest: warnings.left_domain)", RuntimeWarning, stacklevel=2)
            self.warned["left_domain"] += left
        u = solver.max_speed()
        courant = u * self.dt / num.l0
        if courant > COURANT_FATAL:
            raise SimulationError(f"Courant number {courant:.2f} (u_max = {u:.3g} m/s, dt = {self.dt:.3g} s) "
                                  f"exceeds {COURANT_FATAL} {where}: reduce dt (or use --dt auto)")
        if solver.last.cg_iterations >= num.cg_max_iter and solver.last.cg_residual > num.cg_tol:
            self.cg_streak += 1
            self.warned["cg_cap"] += 1
            if self.cg_streak >= CG_FAIL_STREAK:
                raise SimulationError(f"the pressure solve hit cg_max_iter = {num.cg_max_iter} without reaching "
                                      f"cg_tol = {num.cg_tol:g} for {self.cg_streak} steps {where} (residual "
                                      f"{solver.last.cg_residual:.2e}): raise cg_max_iter or cg_tol, or reduce dt")
        else:
            self.cg_streak = 0
        dens = solver.max_density_ratio()
        if dens > DENSITY_FATAL:
            raise SimulationError(f"particles collapsed onto each other (max n*/n0 = {dens:.2f} > {DENSITY_FATAL}) "
                                  f"{where}: reduce dt, or keep the collision model on")

    # -- the loop -------------------------------------------------------------
    def loop(self) -> tuple[str, str]:
        sc = self.scene
        self.wall0 = time.monotonic()
        prog = Progress(sc.t_end, self.progress_on)
        fixed = sc.numerics.dt != "auto"
        n_fixed = int(round(sc.t_end / float(sc.numerics.dt))) if fixed else 0
        status, reason = "finished", ""
        with StopSignals() as stop:
            try:
                if self.step == 0:
                    self.record()
                while (self.step < n_fixed) if fixed else (self.t < sc.t_end * (1 - 1e-12)):
                    self.dt = choose_dt(sc, self.solver.max_speed())
                    if not fixed:
                        self.dt = last_steps(self.dt, sc.t_end - self.t)
                    self.solver.step(self.dt)
                    self.step += 1
                    self.t = self.step * self.dt if fixed else self.t + self.dt
                    self.check_health()
                    if self.step == TIMED_FROM_STEP:  # stage timings exclude the JIT compile of the first steps
                        self.solver.timer.total.clear()
                    with self.solver.timer("output"):
                        self.record()
                    prog.show(self.t, self.step)
                    if stop.received:
                        raise Interrupted(f"stopped by {stop.received}")
            except KeyboardInterrupt:
                status, reason = "interrupted", f"stopped by SIGINT at step {self.step}, t = {self.t:.6f} s"
            except Interrupted as e:
                status, reason = "interrupted", f"{e} at step {self.step}, t = {self.t:.6f} s"
            except SimulationError as e:
                status, reason = "failed", str(e)
            except Exception as e:  # keep outputs, record the reason, then re-raise
                self.finish("failed", f"{type(e).__name__}: {e}")
                raise
        self.finish(status, reason)
        prog.show(self.t, self.step, final=True)
        return status, reason

    def finish(self, status: str, reason: str) -> None:
        """Final outputs.  An interrupted run writes no extra series row or snapshot
        (its checkpoint holds the state, and a resumed run then has exactly the
        outputs of an uninterrupted one); a failed run writes both."""
        try:
            if status != "interrupted":
                self.record(final=True)
            if status != "finished" or self.checkpoint_every > 0:
                self.checkpoint()
        finally:
            self.series.flush()
            self._write_manifest(status, reason)


class LiveWindow:
    """``--gui``: a live Taichi window of the particles (pressure-coloured), only
    where a display exists; nothing is opened or imported otherwise."""

    every = 0.005  # s of simulated time between window updates

    def __init__(self, scene: Scene):
        import os

        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform in ("darwin", "win32")):
            raise RuntimeError("--gui needs a display (DISPLAY is not set); leave --gui out, or use "
                               "--frames-every S to write frames instead")
        self.scene = scene
        self.window = None

    def show(self, host: dict, t: float) -> None:
        import taichi as ti

        d = self.scene.domain
        span = max(d.x1 - d.x0, d.y1 - d.y0)
        if self.window is None:
            self.window = ti.GUI(f"tmps: {self.scene.name}", res=(800, 800), background_color=0xFFFFFF)
        pos = (host["pos"] - (d.x0, d.y0)) / span
        p = np.clip(host["p"] / max(1.0, float(np.percentile(host["p"], 99))), 0.0, 1.0)
        col = ((p * 255).astype(np.uint32) << 16) | (((1 - p) * 255).astype(np.uint32))
        col[host["kind"] != 0] = 0x888888
        self.window.circles(pos, radius=max(1.0, 800 * self.scene.numerics.l0 / span / 2), color=col)
        self.window.text(f"t = {t:.3f} s", (0.02, 0.98), color=0x000000)
        self.window.show()


def run(scene: Scene, out: str | Path, *, force: bool = False, resume: bool = False, arch: str | None = None,
        progress: bool = True, frames_every: float = 0.0, vtk: bool = False,
        checkpoint_every: float = 0.0, gui: bool = False) -> RunResult:
    """Simulate ``scene`` to its end time, writing outputs into ``out``."""
    r = Runner(scene, out, arch=arch, progress=progress, frames_every=frames_every, vtk=vtk,
               checkpoint_every=checkpoint_every, gui=gui)
    r.resume() if resume else r.start(force)
    status, reason = r.loop()
    if status != "finished" and progress:
        sys.stderr.write(f"run {status}: {reason}\n")
    return RunResult(out=r.out, status=status, steps=r.step, t=r.t,
                     wall_s=r.wall_before + time.monotonic() - r.wall0, reason=reason)
