"""The run loop: one scene, one output folder, from t = 0 (or a checkpoint) to t_end.

Outputs in the run folder (README.md, "Outputs"):
    manifest.json            parameters, versions, counts, steps, wall time, status
    series.csv               one row per ``series_every`` of simulated time
    snapshots/snap_*.npz     the particle state every ``snapshot_every``
    checkpoint/state.npz     everything needed to resume bit for bit
    frames/*.png             with ``frames_every``: frames rendered during the run
    vtk/*.vtu, vtk/run.pvd   with ``vtk``: ParaView files, one per snapshot

The jobs around the loop each have their own module: the time step
(``timestep``), the output schedules and writers (``schedule``,
``outputs.recorder``), health (``health``), checkpoints (``checkpoint``), the
manifest (``manifest``), the progress line and stop signals (``console``).
A fatal health check, an exception, Ctrl-C, SIGTERM or the live view's Escape stops the run after the
current step: it writes a final snapshot and a checkpoint, flushes the
series, records status "failed" (or "interrupted") with the reason, and
nothing written so far is lost.

A write the file system refuses (``errors.OutputError``: a full disk, a folder
that cannot be written) stops the run at once: no further output is tried
except the series and the manifest (status "failed", the reason), every file
completed so far is kept, and the OutputError is raised again.  The last
checkpoint written before it is complete (writes are atomic), so ``--resume``
continues from there, bit for bit, once the cause is gone.
"""

from __future__ import annotations

import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from . import backend, checkpoint
from .console import Progress, StopSignals
from .errors import OutputError
from .health import Health, SimulationError
from .manifest import write_manifest
from .outputs.files import check_writable
from .outputs.recorder import Recorder
from .scene import Scene
from .timestep import Clock

OUTPUT_NAMES = ("manifest.json", "series.csv", "snapshots", "checkpoint", "frames", "vtk", "plots",
                "anim_pressure.mp4", "anim_velocity.mp4")
PREVIEW = "geometry preview (t_end = 0): no step taken; the first snapshot and its frame"
TIMED_FROM_STEP = 10  # stage_seconds count the steps after this one (the first ones compile kernels)


class RunDirExists(FileExistsError):
    """The output folder already holds results and --force was not given."""


class Interrupted(RuntimeError):
    """SIGINT or SIGTERM asked the run to stop."""


@dataclass
class RunResult:
    out: Path
    status: str
    steps: int
    t: float
    wall_s: float
    reason: str = ""


def check_out_dir(out: Path, force: bool) -> list[str]:
    """Refuse ``out`` where it holds results and not ``force`` (RunDirExists), or where the file
    system refuses to write there (OutputError); creates it.  Returns the result names there."""
    existing = [n for n in OUTPUT_NAMES if (out / n).exists()]
    if existing and not force:
        raise RunDirExists(f"{out} already holds results ({', '.join(existing)}); "
                           "choose another --out, pass --force to replace them, or --resume to continue")
    check_writable(out)
    return existing


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out``; refuse to overwrite results unless ``force`` (then remove them)."""
    for n in check_out_dir(out, force):
        target = out / n
        shutil.rmtree(target) if target.is_dir() else target.unlink()


class Runner:
    """One run of one scene into one folder."""

    def __init__(self, scene: Scene, out: str | Path, *, arch: str | None = None, progress: bool = True,
                 frames_every: float = 0.0, vtk: bool = False, checkpoint_every: float = 0.0,
                 gui: bool | str = False, gui_size: tuple[int, int] | None = None):
        self.scene, self.out, self.progress_on = scene, Path(out), progress
        live = None
        if gui:  # the renderer's import (about 40 ms) only where a window is asked for
            from .render.live import LiveView

            # refuses before ti.init where there is no display
            live = LiveView(scene, self.out, "pressure" if gui is True else gui, gui_size)
        b = scene.numerics.backend
        backend.init(arch=arch, precision=b.precision, threads=b.threads or None, fast_math=b.fast_math)
        from .stepper import Solver

        self.solver = Solver(scene)
        self.clock = Clock(scene)
        self.health = Health(scene.numerics)
        self.outputs = Recorder(self.out, scene, self.solver, frames_every=frames_every, vtk=vtk,
                                checkpoint_every=checkpoint_every, live=live)
        self.wall_before = 0.0  # wall time (s) of earlier segments of a resumed run
        self.wall0: float | None = None  # monotonic time the loop started

    def wall_s(self) -> float:
        """Wall time of the run so far (s), earlier segments of a resumed run included."""
        return self.wall_before + (time.monotonic() - self.wall0 if self.wall0 is not None else 0.0)

    def start(self, force: bool) -> None:
        prepare_out_dir(self.out, force)
        self.outputs.open()
        self.solver.initialise()
        self.write_manifest("running")

    def resume(self, data: dict | None = None) -> None:
        """Continue from the checkpoint's arrays ``data`` (read from the run folder if not given)."""
        if data is None:
            data = checkpoint.load(self.out / "checkpoint" / "state.npz")
        self.outputs.frames, self.wall_before = checkpoint.restore(data, self.solver, self.clock,
                                                                   self.outputs.schedules)
        self.outputs.open(resume_t=self.clock.t)
        self.write_manifest("running")

    def write_manifest(self, status: str, reason: str = "") -> None:
        write_manifest(self.out / "manifest.json", self.scene, self.solver, status=status, reason=reason,
                       steps=self.clock.step, t=self.clock.t, wall_s=self.wall_s(),
                       timed_from_step=min(self.clock.step, TIMED_FROM_STEP), frames=self.outputs.frames,
                       warnings=self.health.warned)

    def loop(self) -> tuple[str, str]:
        """Step to t_end; returns (status, reason)."""
        clock, solver, outputs = self.clock, self.solver, self.outputs
        self.wall0 = time.monotonic()
        progress = Progress(clock.t_end, self.progress_on)
        status, reason = "finished", ""
        with StopSignals() as stop:
            if outputs.live is not None:  # a paused live view stops waiting on Ctrl-C or SIGTERM
                outputs.live.interrupted = lambda: stop.received is not None
            try:
                if clock.step == 0:
                    outputs.record(clock, self.wall_s)
                while clock.running():
                    stats = solver.step(clock.next_dt(solver.last.max_speed))
                    clock.advance()
                    self.health.check(stats, clock.dt, clock.where())
                    if clock.step == TIMED_FROM_STEP:
                        solver.timer.reset()
                    outputs.record(clock, self.wall_s)
                    progress.show(clock.t, clock.step)
                    why = f"stopped by {stop.received}" if stop.received else outputs.stop_asked()
                    if why:  # Ctrl-C, SIGTERM, or Escape / the window closed in the live view
                        raise Interrupted(why)
            except KeyboardInterrupt:
                status, reason = "interrupted", f"stopped by SIGINT {clock.where()}"
            except Interrupted as e:
                status, reason = "interrupted", f"{e} {clock.where()}"
            except SimulationError as e:
                status, reason = "failed", str(e)
            except OutputError as e:
                self.write_failed(e)
                raise
            except Exception as e:  # keep outputs, record the reason, then re-raise
                self.finish("failed", f"{type(e).__name__}: {e}")
                raise
            finally:
                if outputs.live is not None:
                    outputs.live.close()
        try:
            self.finish(status, reason)
        except OutputError as e:
            self.write_failed(e)
            raise
        progress.show(clock.t, clock.step, final=True)
        return status, reason

    def finish(self, status: str, reason: str) -> None:
        """Final outputs.  An interrupted run writes no extra series row or snapshot
        (its checkpoint holds the state, and a resumed run then has exactly the
        outputs of an uninterrupted one); a failed run writes both.  A refused
        write (OutputError) is left to ``write_failed``."""
        try:
            if status != "interrupted":
                self.outputs.record(self.clock, self.wall_s, final=True)
            if status != "finished" or self.outputs.checkpoint_s.every > 0:
                self.outputs.checkpoint(self.clock, self.wall_s())
        except OutputError:
            raise
        except BaseException:
            self.outputs.flush()
            self.write_manifest(status, reason)
            raise
        self.outputs.flush()
        self.write_manifest(status, reason)

    def write_failed(self, e: OutputError) -> None:
        """After a refused write: the series and the manifest (status "failed") where the
        file system still takes them; no snapshot or checkpoint more (the last checkpoint
        stays the one to resume from)."""
        for write in (self.outputs.flush, lambda: self.write_manifest("failed", f"{e} {self.clock.where()}")):
            try:
                write()
            except OutputError:
                pass


def run(scene: Scene, out: str | Path, *, force: bool = False, resume: bool = False, arch: str | None = None,
        progress: bool = True, frames_every: float = 0.0, vtk: bool = False,
        checkpoint_every: float = 0.0, gui: bool | str = False,
        gui_size: tuple[int, int] | None = None) -> RunResult:
    """Simulate ``scene`` to its end time, writing outputs into ``out``.  A folder that
    holds results (without ``force``) or that cannot be written is refused before any
    kernel compiles; a write refused during the run raises ``OutputError`` after
    recording status "failed" (``Runner.write_failed``).  ``gui``: a live view of that field
    ('pressure', 'velocity', 'vorticity'; True: pressure) ``gui_size`` (width, height) px
    (``render.live``); Escape there stops the run as Ctrl-C does."""
    out = Path(out)
    # refused before any kernel compiles: a checkpoint that cannot be read, a folder that cannot take the outputs
    saved = checkpoint.load(out / "checkpoint" / "state.npz") if resume else None
    if not resume:
        check_out_dir(out, force)
    from .sanity import suspect_settings

    for line in suspect_settings(scene):
        sys.stderr.write(f"tmps: warning: {line}\n")
    if scene.t_end == 0:  # a geometry preview: the first snapshot and its pressure frame, no step
        sys.stderr.write(f"tmps: t_end = 0: a geometry preview, no step is taken; it writes the first snapshot "
                         f"and its frame into {out}\n")
        frames_every = frames_every or 1.0
    r = Runner(scene, out, arch=arch, progress=progress, frames_every=frames_every, vtk=vtk,
               checkpoint_every=checkpoint_every, gui=gui, gui_size=gui_size)
    r.resume(saved) if resume else r.start(force)
    status, reason = r.loop()
    if scene.t_end == 0 and status == "finished":
        reason = PREVIEW
        r.write_manifest(status, reason)
    if status != "finished" and progress:
        sys.stderr.write(f"run {status}: {reason}\n")
    return RunResult(out=r.out, status=status, steps=r.clock.step, t=r.clock.t, wall_s=r.wall_s(), reason=reason)
