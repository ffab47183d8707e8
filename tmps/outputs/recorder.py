"""The outputs of a run, each on its own simulated-time ``Schedule``:

    series      series.csv row: t, step, dt, CG figures, u_max, the scene's
                observables and probes
    snapshots   snapshots/snap_*.npz (and vtk/*.vtu with ``vtk``)
    frames      frames/run_pressure_*.png rendered during the run (``frames_every``)
    live view   the window of ``--gui`` (``render.live``): after every step, redrawn
                when a snapshot is written; not a schedule of its own
    checkpoint  checkpoint/state.npz (``checkpoint_every``)
"""

from __future__ import annotations

import math
from pathlib import Path

from .. import checkpoint
from .. import observables as obs
from ..schedule import EPS_T, Schedule
from .files import make_dir
from .series import SeriesWriter
from .snapshots import SnapshotWriter, list_snapshots, snapshot_time


class Recorder:
    def __init__(self, out: Path, scene, solver, *, frames_every: float = 0.0, vtk: bool = False,
                 checkpoint_every: float = 0.0, live=None):
        self.out, self.scene, self.solver, self.live = out, scene, solver, live
        cad = scene.numerics.outputs
        self.series_s = Schedule("series", cad.series_every)
        self.snapshot_s = Schedule("snapshots", cad.snapshot_every)
        # an output that is off is never due
        self.frame_s = Schedule("frames", frames_every, 0.0 if frames_every > 0 else math.inf)
        self.checkpoint_s = Schedule("checkpoint", checkpoint_every, checkpoint_every if checkpoint_every > 0
                                     else math.inf)
        self.schedules = (self.series_s, self.snapshot_s, self.frame_s, self.checkpoint_s)
        self.vtk = vtk
        self.frames = 0  # frames rendered so far
        self._renderers = None  # render.frame.Renderers of the frames drawn during the run (first frame)

    def open(self, resume_t: float | None = None) -> None:
        """Open the writers; on resume, drop what was written after the checkpoint time
        (it is recomputed identically)."""
        self.series = SeriesWriter(self.out / "series.csv")
        self.snaps = SnapshotWriter(self.out / "snapshots", self.scene.numerics.l0)
        self.pvd = None
        if self.vtk:
            from .vtk import PvdWriter

            make_dir(self.out / "vtk")
            self.pvd = PvdWriter(self.out / "vtk" / "run.pvd", resume=resume_t is not None)
        if resume_t is not None:
            self.series.load_existing(keep_until=resume_t)
            for f in list_snapshots(self.out):
                if snapshot_time(f) > resume_t + EPS_T:
                    f.unlink()
            self.snaps.index = len(list_snapshots(self.out))
            self.series_s.written_at = self.snapshot_s.written_at = resume_t

    def record(self, clock, wall_s, final: bool = False) -> None:
        """Write whatever is due at the clock's time; ``final``: also the last series row
        and snapshot if not written at this time.  ``wall_s()`` gives the run's wall time."""
        T, t = self.solver.timer, clock.t
        snapshot = False  # a snapshot written at this time (the live view shows those)
        copy = []  # the host copy of the state and its max fluid speed, fetched at most once

        def host() -> dict:
            if not copy:
                copy.extend(self.solver.state.host_and_max_speed())
            return copy[0]

        with T("output"):
            if self.series_s.due(t) or (final and self.series_s.final_due(t)):
                self.series_s.written_at = t
                self.series.add(self._row(clock, host(), copy[1]))
            if self.snapshot_s.due(t) or (final and self.snapshot_s.final_due(t)):
                self.snapshot_s.written_at = t
                self.snaps.write(t, clock.step, host())
                snapshot = True
                if self.pvd is not None:
                    self._write_vtu(host(), t)
        if self.frame_s.due(t):
            with T("frames"):
                self._render(host(), t)
        if self.live is not None:
            with T("frames"):
                self.live.update(t, host, snapshot)
        if self.checkpoint_s.due(t):
            with T("output"):
                self.checkpoint(clock, wall_s())

    def checkpoint(self, clock, wall_s: float) -> None:
        checkpoint.save(self.out / "checkpoint" / "state.npz", self.solver, clock, self.schedules,
                        frames=self.frames, wall_s=wall_s)

    def stop_asked(self) -> str:
        """Why the live view asks the run to stop (Escape, its window closed), or ''."""
        return self.live.stop_reason if self.live is not None else ""

    def flush(self) -> None:
        self.series.flush()

    # -- the parts ------------------------------------------------------------
    def _row(self, clock, host: dict, max_speed: float) -> dict:
        """One series row from the host copy and its max fluid speed (m/s)."""
        sc, solver = self.scene, self.solver
        last, budget, rho, area = solver.last, solver.budget, sc.physics.rho, solver.const.cell_area
        row = {"t": clock.t, "step": clock.step, "dt": clock.dt, "cg_iterations": last.cg_iterations,
               "cg_residual": last.cg_residual, "max_speed": max_speed,
               "kinetic_energy": obs.kinetic_energy(host, rho, area),
               "potential_energy": obs.potential_energy(host, rho, area, sc.physics.gravity),
               "work_pressure_surface": budget.work_pressure_surface,
               "work_pressure_interior": budget.work_pressure_interior,
               "surface_flips": budget.surface_flips}
        if solver.surface_tension is not None:
            row["work_surface_tension"] = budget.work_surface_tension
        if sc.observables is not None:
            row.update(sc.observables(host))
        for probe in sc.probes:
            row[probe.name] = probe(host)
        return row

    def _write_vtu(self, host: dict, t: float) -> None:
        from .vtk import write_vtu

        vtu = self.out / "vtk" / f"snap_{self.snaps.index - 1:06d}.vtu"
        write_vtu(vtu, host["pos"], host["vel"], host["p"], host["n"], host["kind"], host["surface"], t=t)
        self.pvd.add(t, vtu)

    def _render(self, host: dict, t: float) -> None:
        from ..render.frame import Renderers, frame_path

        if self._renderers is None:
            self._renderers = Renderers()
        d, l0 = self.scene.domain, self.scene.numerics.l0
        snap = dict(host, t=t, l0=l0)
        dom = ((d.x0 - 8 * l0, d.y0 - 8 * l0), (d.x1 + 8 * l0, d.y1))
        self._renderers.render_frame(snap, frame_path(self.out / "frames", self.frames, prefix="run_pressure"),
                                     what="pressure", l0=l0, domain=dom)
        self.frames += 1
