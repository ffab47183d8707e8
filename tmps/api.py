"""The Python API, for scripts, notebooks and classroom worksheets.

    import tmps
    run = tmps.run("scenes/pipe_in_tank.py", preset="classroom", pipe_width=0.012)
    run.series["column_length"]          # numpy arrays, one per series.csv column
    run.snapshot(0.3)                    # the snapshot nearest t = 0.3 s (a dict of arrays)
    for snap in run: ...                 # every snapshot, in time order
    run.manifest["predictions"]          # what the scene predicts, next to what it measured
    run.render(what="velocity", times=[0.1, 0.4])    # the renderer's options as keywords
    run.plot()                           # the levels and series plots
    run.frame(0.3, what="pressure")      # one frame in memory; shows inline in Jupyter
    tmps.load("renders/pipe_in_tank")    # a finished run

``tmps.run`` goes through the same checks as ``tmps run`` (an unknown or
out-of-range parameter raises ``ParameterError`` with the same one-line
message, before any Taichi work) and shows the same progress line.  It does
not render at the end unless ``render=True`` (``tmps run`` does): in a
notebook, ``run.render()`` or ``run.frame(t)`` when wanted.  One process has
one Taichi backend (``tmps.backend``): runs in one session must share arch,
precision and thread count.  The default ``threads = 1`` pins the process to
one core (``backend.pin_to_one_core``), and a notebook's kernel stays pinned
after the run; pass ``threads=0`` to use every core instead.

A run folder's file that is damaged or missing (the manifest, series.csv, a
snapshot) raises ``tmps.RunFileError`` (a ``ValueError``; ``tmps.RunFileMissing``,
also a ``FileNotFoundError``, where it is absent) whose message names the file
and what is wrong with it.  A write the file system refuses raises
``tmps.OutputError`` (an ``OSError``) naming the file, the reason and what to do.

Nothing here needs Jupyter: ``Run`` and ``Picture`` define ``_repr_png_``,
which notebooks call when they display an object.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .errors import RunFileMissing


class Picture:
    """A PNG image (bytes), shown inline by Jupyter (``_repr_png_``); ``save(path)`` writes it."""

    def __init__(self, png: bytes, path: Path | None = None):
        self.png, self.path = png, path

    @classmethod
    def from_file(cls, path: Path) -> "Picture":
        return cls(Path(path).read_bytes(), Path(path))

    def _repr_png_(self) -> bytes:
        return self.png

    def save(self, path) -> Path:
        Path(path).write_bytes(self.png)
        return Path(path)

    def __repr__(self) -> str:
        return f"Picture({self.path or f'{len(self.png)} bytes'})"


class Run:
    """One run folder: its manifest, series, snapshots, and the renderer on it."""

    def __init__(self, run_dir):
        self.dir = Path(run_dir)
        if not (self.dir / "manifest.json").is_file():
            raise RunFileMissing(f"{self.dir} is not a run folder (no manifest.json)")

    def __repr__(self) -> str:
        m = self.manifest
        return (f"Run({str(self.dir)!r}: scene {m.get('scene')!r}, {m.get('status')}, t = {m.get('t', 0):.4g} s, "
                f"{m.get('steps', 0)} steps, {len(self)} snapshots)")

    # -- data ------------------------------------------------------------------
    @property
    def manifest(self) -> dict:
        """manifest.json as a dict (read each time: a run in progress updates it)."""
        from .manifest import read_manifest

        return read_manifest(self.dir / "manifest.json")

    @property
    def series(self) -> dict[str, np.ndarray]:
        """series.csv as {column: numpy array}."""
        from .outputs.series import read_series

        return read_series(self.dir / "series.csv")

    def snapshot_files(self) -> list[Path]:
        from .outputs.snapshots import list_snapshots

        return list_snapshots(self.dir)

    def times(self) -> np.ndarray:
        """The snapshot times (s)."""
        from .render.data import snapshot_times

        return snapshot_times(self.snapshot_files())

    def snapshot(self, t: float) -> dict[str, Any]:
        """The snapshot nearest t (s): pos, vel, p, n, kind, surface, t, ... as arrays."""
        from .render.data import load_snapshot

        files = self.snapshot_files()
        if not files:
            raise RunFileMissing(f"{self.dir} has no snapshots (snapshots/snap_*.npz)")
        return load_snapshot(files[int(np.argmin(np.abs(self.times() - float(t))))])

    def __iter__(self) -> Iterator[dict[str, Any]]:
        from .render.data import load_snapshot

        for f in self.snapshot_files():
            yield load_snapshot(f)

    def __len__(self) -> int:
        return len(self.snapshot_files())

    # -- pictures --------------------------------------------------------------
    def render(self, what: str = "both", **options) -> int:
        """``tmps render RUN --what WHAT ...`` with the options as keywords, e.g.
        ``times=[0.1, 0.4]``, ``video="mp4"``, ``sheet=True``, ``speed_range=(0, 0.5)``,
        ``size=(800, 600)``, ``jobs=2`` (``tmps render --help`` lists them; a keyword is the
        option's name with ``_`` for ``-``).  Returns the command's exit status (0 = done)."""
        return _render(self.dir, ["--what", what] + _as_cli(options))

    def plot(self, overlay=(), **options) -> Picture:
        """The levels plot (column length and tank level, where the scene has them) and the
        series overview into plots/; returns the levels plot (or the overview) as a Picture.
        ``overlay``: other runs' series.csv or experimental csv files to draw with it."""
        args = ["--plot", "--overwrite"] + _as_cli(options)
        for o in overlay:
            args += ["--overlay", str(o)]
        if _render(self.dir, args) != 0:
            raise RuntimeError(f"plotting {self.dir} failed (see the message above)")
        levels = self.dir / "plots" / "levels.png"
        return Picture.from_file(levels if levels.is_file() else self.dir / "plots" / "series.png")

    def frame(self, t: float, what: str = "pressure", size: tuple[int, int] | None = None) -> Picture:
        """One frame of the snapshot nearest t (s), drawn in memory (nothing is written)."""
        import io

        from .render.data import run_l0, view_domain
        from .render.frame import FrameOptions, FrameRenderer

        snap = self.snapshot(t)
        m = self.manifest
        l0 = run_l0(m, snap)
        opts = FrameOptions(size=size) if size else FrameOptions()
        img = FrameRenderer(view_domain(m, snap, l0), l0, what, opts).render_image(snap)
        buf = io.BytesIO()
        img.save(buf, format="PNG")
        return Picture(buf.getvalue())

    def _repr_png_(self) -> bytes | None:
        """A notebook shows a run as its levels plot (drawn on first display), else its last frame."""
        levels = self.dir / "plots" / "levels.png"
        try:
            if not levels.is_file():
                return self.plot()._repr_png_()
            return levels.read_bytes()
        except Exception:  # a run without series: its last frame
            return self.frame(float(self.times()[-1]))._repr_png_() if len(self) else None


def _as_cli(options: dict) -> list[str]:
    out = []
    for k, v in options.items():
        flag = "--" + k.replace("_", "-")
        if v is True:
            out.append(flag)
        elif v is False or v is None:
            continue
        elif isinstance(v, (list, tuple)):
            sep = "x" if k == "size" else ","
            out += [flag, sep.join(str(x) for x in v)]
        else:
            out += [flag, str(v)]
    return out


def _render(run_dir: Path, args: list[str]) -> int:
    from .render.command import render_argv

    return render_argv(run_dir, args)[0]


def run(scene, out=None, *, preset: str | None = None, force: bool = False, progress: bool = True,
        render: bool = False, arch: str | None = None, vtk: bool = False, checkpoint_every: float = 0.1,
        **params) -> Run:
    """Run a scene script (path) to its end and return the ``Run``.

    ``params`` are scene parameters by name (``l0=1e-3``, ``t_end=0.5``, ``surface_tension=False``,
    ``scheme="paper2004"`` for another physical model, tmps/schemes.py;
    ``tmps params SCENE`` lists them), checked as the CLI checks them: a bad value raises
    ``tmps.params.ParameterError`` before any Taichi work.  ``out`` defaults to
    renders/<scene name>/; a folder that already holds results raises unless ``force``.
    A run that fails (instability) raises ``tmps.health.SimulationError``-derived
    ``RuntimeError`` after writing what it had; the folder keeps it."""
    from .runner import run as run_scene
    from .scene import load_scene

    sc = load_scene(scene, preset=preset, overrides={k: v for k, v in params.items()})
    out = Path(out) if out is not None else Path("renders") / sc.name
    from .runner import RunDirExists

    try:
        res = run_scene(sc, out, force=force, arch=arch, progress=progress, vtk=vtk,
                        checkpoint_every=checkpoint_every)
    except RunDirExists as e:
        raise RunDirExists(f"{out} already holds results: give another out=, or force=True to replace "
                           f"them (tmps.load({str(out)!r}) opens them)") from e
    if res.status != "finished":
        raise RuntimeError(f"the run {res.status} ({res.reason}); what it wrote is in {out}")
    if render:  # what ``tmps run`` renders at its end
        from .render.command import render_run

        render_run(out)
    return Run(out)


def load(run_dir) -> Run:
    """Open a run folder (finished or in progress); a folder without manifest.json raises
    ``RunFileMissing``, and reading a damaged file later ``RunFileError``."""
    return Run(run_dir)
