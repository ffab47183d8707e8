"""The ``tmps render RUN_DIR`` command: frames, videos, contact sheets and plots of a finished (or running) run.

``add_render_arguments`` fills an argparse parser; ``render_command`` runs it
and returns an exit status (0 done, 1 error, with the reason on stderr).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..errors import damaged
from ..outputs.files import atomic_path
from ..outputs.snapshots import DAMAGED_NPZ
from .data import (FLUID, every_indices, load_manifest, load_snapshot, nearest_indices, read_series,
                   readable_snapshots, run_l0, snapshot_times, view_domain)
from .frame import (FIELDS, LAYERS, MAX_DEFAULT_HEIGHT, MIN_PARTICLE_PX, FrameOptions, FrameRenderer, auto_speed_max,
                    frame_path)
from .piv import piv_from_snapshot, write_piv_field
from .raster import colormap_lut
from .plots import LEVEL_COLUMNS, load_overlay, plot_levels, plot_series_overview
from .sheet import DEFAULT_SHEET_TIMES, render_contact_sheet
from .smooth import SUPPORT_L0, centred_window
from . import video
from .video import VideoFallbackWarning

PROG = "tmps render"
DEFAULT_P_RANGE = (0.0, 100.0)  # Pa, for scenes that name no range of their own


class RenderError(Exception):
    """A problem with the user's request or run directory, reported as one line on stderr."""


# ----------------------------------------------------------------------------- argument parsing

def _float_list(text: str) -> list[float]:
    """Parse ``T1,T2,...`` into floats (argparse type)."""
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _positive(text: str) -> float:
    """Parse a number > 0 (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _float_pair(text: str) -> tuple:
    """Parse ``A,B`` into a pair of floats with A < B (argparse type)."""
    values = _float_list(text)
    if len(values) != 2 or not values[0] < values[1]:
        raise argparse.ArgumentTypeError(f"expected MIN,MAX with MIN < MAX, got {text!r}")
    return tuple(values)


def _size(text: str) -> tuple:
    """Parse ``WxH`` (pixels) into (width, height) (argparse type)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH in pixels, e.g. 800x600, got {text!r}") from None
    if w < 16 or h < 16:
        raise argparse.ArgumentTypeError("image size must be at least 16x16")
    return w, h


def _layers(text: str) -> frozenset:
    """Parse a comma-separated list of layer names (argparse type)."""
    names = frozenset(x.strip() for x in text.split(",") if x.strip())
    unknown = names - set(LAYERS)
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown layer(s) {sorted(unknown)}; choose from {','.join(LAYERS)}")
    return names


def _one_line_error(parser: argparse.ArgumentParser):
    """An argparse ``error`` that prints one line (what is wrong, where to look) and exits 2,
    instead of the usage block and the message."""
    def error(message: str):
        parser.exit(2, f"{parser.prog}: error: {message} (see {parser.prog} --help)\n")
    return error


def add_render_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``tmps render`` arguments to ``parser``; a bad argument is refused in one line."""
    p = parser
    p.error = _one_line_error(p)
    p.add_argument("run_dir", metavar="RUN_DIR", help="run directory (manifest.json, series.csv, snapshots/)")
    p.add_argument("--what", choices=("pressure", "velocity", "vorticity", "both", "all"), default="pressure",
                   help="frames to draw: pressure, velocity, vorticity (from the PIV grid, diverging colours "
                        "centred on 0, 1/s), both (pressure and velocity) or all three (default: pressure)")
    p.add_argument("--vorticity-range", type=_positive, metavar="W",
                   help="|vorticity| (1/s) at the ends of the vorticity colour map (default: a round number "
                        "above the frame's 98th percentile)")
    p.add_argument("--every", type=_positive, metavar="S", help="render a frame every S simulated seconds "
                   "(nearest snapshot; default: every snapshot)")
    p.add_argument("--times", type=_float_list, metavar="T1,T2,...",
                   help="times (s): the contact sheet's panels with --sheet, else the frames to render")
    p.add_argument("--sheet", action="store_true", help="write a contact sheet (default times "
                   + ",".join(f"{t:g}" for t in DEFAULT_SHEET_TIMES) + " s) to plots/sheet_WHAT.png")
    p.add_argument("--plot", action="store_true", help="plot series.csv to plots/levels.png and plots/series.png")
    p.add_argument("--overlay", nargs="+", action="extend", default=[], metavar="CSV",
                   help="draw other runs' series.csv or experimental csv (t, value in m) on the levels plot; "
                        "LABEL=CSV sets the legend label; implies --plot")
    p.add_argument("--video", choices=("mp4", "gif", "both"), help="also write anim.mp4 / anim.gif from the frames")
    p.add_argument("--fps", type=_positive, default=20.0, help="video frame rate (default 20)")
    p.add_argument("--size", type=_size, metavar="WxH",
                   help=f"frame size in pixels (default: 600 px tall, or taller until a particle l0 spans "
                        f"{MIN_PARTICLE_PX:g} px, at most {MAX_DEFAULT_HEIGHT} px; width from the domain)")
    p.add_argument("--scale", type=_positive, default=1.0, metavar="F",
                   help="multiply the frame size (default or --size), its text and lines by F, e.g. 2 for print "
                        "(default 1)")
    p.add_argument("--field", choices=FIELDS, default="particles",
                   help="how fluid is drawn: particles (a disc per particle, default) or smooth (values "
                        f"interpolated to pixels with a Wendland C2 kernel of radius {SUPPORT_L0:g} l0, normalised by "
                        "the kernel sum, shown where the particle discs would be; walls stay particles); display only")
    p.add_argument("--average", type=_positive, metavar="S",
                   help="with --field smooth: each frame is the mean over the snapshots within S/2 seconds of its "
                        "time (a window centred on it, shorter at the run's ends), labelled with the window and "
                        "the number of snapshots; display only")
    p.add_argument("--streamlines", action="store_true",
                   help="draw streamlines of the PIV window field (matplotlib streamplot; empty windows masked) "
                        "on velocity and vorticity frames")
    p.add_argument("--p-range", type=_float_pair, metavar="PMIN,PMAX",
                   help="pressure (Pa) at the colour map's ends; default the scene's own range where it names one "
                        "(its manifest's info.p_range_pa: the droplet's is 0 to 2 sigma/R), else 0,100; use "
                        "--p-range=-10,100 for negatives")
    p.add_argument("--speed-range", type=_float_pair, metavar="VMIN,VMAX",
                   help="speed (m/s) at the colour map's ends (default: 0 to a round top speed of the frames)")
    p.add_argument("--cmap", default="jet", help="pressure colour map (matplotlib name, default jet)")
    p.add_argument("--speed-cmap", default="YlOrRd", help="speed colour map (matplotlib name, default YlOrRd)")
    p.add_argument("--hide", type=_layers, default=frozenset(), metavar="LAYER,...",
                   help="layers not to draw: " + ",".join(LAYERS))
    p.add_argument("--arrows", choices=("piv", "particles", "none"), default="piv",
                   help="velocity arrows: PIV-style window means (default), one particle per window, or none")
    p.add_argument("--window", type=_positive, metavar="M",
                   help="PIV window side in m (default: 15/512 of the domain's longer side)")
    p.add_argument("--piv-format", choices=("csv", "npz", "none"), default="csv",
                   help="file format of the gridded velocity written beside each velocity frame (default csv)")
    p.add_argument("--disc-scale", type=_positive, default=1.0, metavar="F",
                   help="draw particles F times their true diameter l0 (default 1)")
    p.add_argument("--true-size", action="store_true",
                   help="draw every fluid disc at its true diameter l0 (by default the discs of a "
                        "disordered lattice grow to close its gaps; the free surface stays sharp)")
    p.add_argument("--out", metavar="SUBDIR", help="write everything into SUBDIR (relative to RUN_DIR unless "
                   "absolute) instead of RUN_DIR/frames, RUN_DIR/plots and RUN_DIR/anim.*")
    p.add_argument("--overwrite", action="store_true",
                   help="allow replacing existing files outside RUN_DIR (inside RUN_DIR earlier renders are replaced)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="render the frames in N processes (default 1; the frames are the same)")


# ----------------------------------------------------------------------------- planning

@dataclass
class Plan:
    """What ``render_command`` will write, decided before anything is drawn."""

    run_dir: Path
    frames_dir: Path
    plots_dir: Path
    video_dir: Path
    whats: list[str]
    frame_indices: list[int] = field(default_factory=list)
    videos: dict[str, list[Path]] = field(default_factory=dict)
    sheet_times: list[float] = field(default_factory=list)
    plot: bool = False

    def frame_files(self, what: str) -> list[Path]:
        """Return the frame PNG paths for ``what``, numbered from 0 in time order."""
        return [frame_path(self.frames_dir, k, prefix=what) for k in range(len(self.frame_indices))]

    def index_file(self) -> Path:
        """Return the csv that maps frame numbers to snapshots and times."""
        return self.frames_dir / "index.csv"

    def piv_files(self, fmt: str) -> list[Path]:
        """Return the gridded-velocity file paths (``piv_NNNNNN.csv|npz``), one per velocity frame."""
        return [self.frames_dir / f"piv_{k:06d}.{fmt}" for k in range(len(self.frame_indices))]


def _is_inside(path: Path, root: Path) -> bool:
    """Tell whether ``path`` lies inside directory ``root`` (after resolving links)."""
    try:
        Path(path).resolve().relative_to(Path(root).resolve())
        return True
    except ValueError:
        return False


def check_overwrites(paths: Iterable[Path], run_dir: Path, overwrite: bool) -> None:
    """Raise RenderError if any of ``paths`` exists outside ``run_dir`` and ``overwrite`` is false."""
    if overwrite:
        return
    clash = [p for p in paths if Path(p).exists() and not _is_inside(p, run_dir)]
    if clash:
        raise RenderError(f"refusing to overwrite {len(clash)} existing file(s) outside {run_dir}, "
                          f"e.g. {clash[0]}; choose another --out or pass --overwrite")


def _select_frames(args: argparse.Namespace, times: np.ndarray) -> list[int]:
    """Return the snapshot indices to draw frames of, in time order without repeats."""
    if args.every is not None:
        return every_indices(times, args.every)
    if args.times and not args.sheet:
        return sorted(set(nearest_indices(times, args.times)))
    return list(range(len(times)))


def _video_paths(args: argparse.Namespace, video_dir: Path, whats: Sequence[str]) -> dict[str, list[Path]]:
    """Return the animation paths per kind: ``anim.EXT`` for one kind, ``anim_KIND.EXT`` for both."""
    if args.video is None:
        return {}
    exts = ["mp4", "gif"] if args.video == "both" else [args.video]
    return {w: [video_dir / (f"anim.{e}" if len(whats) == 1 else f"anim_{w}.{e}") for e in exts] for w in whats}


def make_plan(args: argparse.Namespace, times: np.ndarray) -> Plan:
    """Decide the output folders and files from the arguments and the snapshot times (s)."""
    run_dir = Path(args.run_dir)
    whats = {"both": ["pressure", "velocity"], "all": ["pressure", "velocity", "vorticity"]}.get(args.what,
                                                                                            [args.what])
    if args.out:
        out = Path(args.out) if Path(args.out).is_absolute() else run_dir / args.out
        frames_dir = plots_dir = video_dir = out
    else:
        frames_dir, plots_dir, video_dir = run_dir / "frames", run_dir / "plots", run_dir
    plot = args.plot or bool(args.overlay)
    want_frames = (args.every is not None or args.video is not None or (bool(args.times) and not args.sheet)
                   or not (plot or args.sheet))
    plan = Plan(run_dir=run_dir, frames_dir=frames_dir, plots_dir=plots_dir, video_dir=video_dir, whats=whats,
                plot=plot)
    if want_frames:
        if len(times) == 0:
            raise RenderError(f"no snapshots in {run_dir / 'snapshots'}")
        plan.frame_indices = _select_frames(args, times)
        plan.videos = _video_paths(args, video_dir, whats)
    if args.sheet:
        plan.sheet_times = list(args.times or DEFAULT_SHEET_TIMES)
    return plan


def planned_files(plan: Plan, args: argparse.Namespace) -> list[Path]:
    """Return every file the plan may write (for the overwrite check)."""
    files: list[Path] = []
    for w in plan.whats:
        if plan.frame_indices:
            files += plan.frame_files(w) + [plan.index_file()]
        for v in plan.videos.get(w, []):
            files += [v, v.with_suffix(".gif")]
        if plan.sheet_times:
            files.append(plan.plots_dir / f"sheet_{w}.png")
    if plan.frame_indices and "velocity" in plan.whats and _writes_piv(args):
        files += plan.piv_files(args.piv_format)
    if plan.plot:
        files += [plan.plots_dir / "levels.png", plan.plots_dir / "series.png"]
    return files


def _writes_piv(args: argparse.Namespace) -> bool:
    """Tell whether gridded velocity files are written beside velocity frames (also when no arrows are drawn)."""
    return args.piv_format != "none"


def scene_p_range(manifest: dict) -> tuple[float, float]:
    """The pressure range (Pa) a scene names for its frames (manifest info.p_range_pa), else 0 to 100 Pa."""
    named = (manifest.get("info") or {}).get("p_range_pa")
    return (float(named[0]), float(named[1])) if named else DEFAULT_P_RANGE


def frame_options(args: argparse.Namespace) -> FrameOptions:
    """Build the FrameOptions the arguments ask for; unknown colour map names raise here, before any drawing."""
    for name in (args.cmap, args.speed_cmap):
        colormap_lut(name)
    hidden = set(args.hide) | ({"arrows"} if args.arrows == "none" else set())
    if args.average is not None and args.field != "smooth":
        raise RenderError(f"--average {args.average:g} needs --field smooth (time means are drawn only "
                          "in the smooth view)")
    return FrameOptions(size=args.size, p_range=tuple(args.p_range or DEFAULT_P_RANGE), pressure_cmap=args.cmap,
                        speed_range=tuple(args.speed_range) if args.speed_range else None,
                        vorticity_range=args.vorticity_range,
                        speed_cmap=args.speed_cmap, layers=frozenset(LAYERS) - hidden,
                        arrows="particles" if args.arrows == "particles" else "piv", window=args.window,
                        disc_scale=args.disc_scale, cover=not args.true_size, field=args.field,
                        average_s=args.average, streamlines=args.streamlines, scale=args.scale)


# ----------------------------------------------------------------------------- doing

def _say(text: str) -> None:
    """Print a progress or summary line to stderr."""
    print(f"{PROG}: {text}", file=sys.stderr, flush=True)


def _speed_range_over(paths: Sequence[Path]) -> tuple:
    """Return (0, round top fluid speed in m/s) over snapshot files, reading only their vel and kind arrays."""
    tops = []
    for p in paths:
        try:
            with np.load(p) as z:
                vel, kind = z["vel"], z["kind"]
        except DAMAGED_NPZ as e:
            raise damaged(p, "the snapshot", e) from None
        fluid = kind == FLUID
        tops.append(auto_speed_max(np.hypot(vel[fluid, 0], vel[fluid, 1])))
    return 0.0, max(tops, default=auto_speed_max(np.zeros(0)))


def _remove_stale(directory: Path, pattern: str, keep: Sequence[Path]) -> None:
    """Delete files matching ``pattern`` in ``directory`` that are not in ``keep`` (earlier, longer renders)."""
    keep_set = {Path(k).resolve() for k in keep}
    for f in directory.glob(pattern):
        if f.resolve() not in keep_set:
            f.unlink()


def write_frame_index(path: Path, rows: Sequence[tuple]) -> Path:
    """Write ``frame,snapshot,t`` rows (t in s) as csv: which snapshot each numbered frame shows."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("frame,snapshot,t\n")
            for k, name, t in rows:
                fh.write(f"{k},{name},{float(t)!r}\n")
    return path


def render_frames(plan: Plan, args: argparse.Namespace, snaps: list[Path], l0: float, domain) -> None:
    """Render the planned frames (and gridded velocity files) for each kind in ``plan.whats``."""
    options = frame_options(args)
    chosen = [snaps[i] for i in plan.frame_indices]
    renderers = {}
    for w in plan.whats:
        opts = options
        if w == "velocity" and opts.speed_range is None:
            opts = replace(opts, speed_range=_speed_range_over(chosen))
        renderers[w] = FrameRenderer(domain, l0, w, opts)
    files = {w: plan.frame_files(w) for w in plan.whats}
    write_piv = "velocity" in plan.whats and _writes_piv(args)
    piv_files = plan.piv_files(args.piv_format) if write_piv else []
    times_all = snapshot_times(snaps) if args.average is not None else None
    jobs = [(path, {w: files[w][k] for w in plan.whats}, piv_files[k] if write_piv else None,
             _mean_window(snaps, times_all, plan.frame_indices[k], args.average))
            for k, path in enumerate(chosen)]
    n_proc = max(1, min(args.jobs, len(jobs)))
    if n_proc > 1 and not _spawn_can_import_main():
        n_proc = 1  # a notebook or a script on stdin: spawned workers could not re-import __main__
    config = (domain, l0, {w: r.options for w, r in renderers.items()})
    if n_proc == 1:
        _init_worker(*config)
        times = []
        step = max(1, len(chosen) // 10)
        for k, job in enumerate(jobs):
            times.append(_render_one(job))
            if (k + 1) % step == 0 or k + 1 == len(chosen):
                _say(f"frame {k + 1}/{len(chosen)} (t = {times[-1]:.4f} s)")
    else:  # each process renders every n-th snapshot; the files are the same as with one process
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(n_proc, initializer=_init_worker, initargs=config) as pool:
            times = pool.map(_render_one, jobs, chunksize=max(1, len(jobs) // (4 * n_proc)))
        _say(f"rendered {len(jobs)} snapshots in {n_proc} processes")
    index_rows = [(k, path.name, t) for k, (path, t) in enumerate(zip(chosen, times))]
    if _is_inside(plan.frames_dir, plan.run_dir):
        for w in plan.whats:
            _remove_stale(plan.frames_dir, f"{w}_[0-9]*.png", files[w])
        if write_piv:
            _remove_stale(plan.frames_dir, f"piv_[0-9]*.{args.piv_format}", piv_files)
    write_frame_index(plan.index_file(), index_rows)
    for w in plan.whats:
        _say(f"wrote {len(files[w])} {w} frames: {plan.frames_dir}/{w}_NNNNNN.png")
    if write_piv:
        _say(f"wrote gridded velocity (window {renderers['velocity'].window * 1e3:.3g} mm): "
             f"{plan.frames_dir}/piv_NNNNNN.{args.piv_format}")


def _mean_window(snaps: Sequence[Path], times, i: int, seconds: float | None) -> list[Path] | None:
    """The snapshot files of frame ``i``'s time mean (``--average``), or None without one."""
    if seconds is None:
        return None
    return [snaps[j] for j in centred_window(times, float(times[i]), seconds)]


def _spawn_can_import_main() -> bool:
    """True when processes started by ``spawn`` can re-import this program's ``__main__``
    (``python -m``, a console script or a script file; not a notebook or stdin)."""
    import os

    main = sys.modules.get("__main__")
    if getattr(main, "__spec__", None) is not None:
        return True
    f = getattr(main, "__file__", None)
    return bool(f) and os.path.isfile(f)


_WORKER: dict = {}


def _init_worker(domain, l0: float, options: dict) -> None:
    """Per-process renderers of ``render_frames`` (one per kind, built once).  A worker
    started from a run pinned to one core (``backend.pin_to_one_core``) inherits that
    pin; it is lifted here so the workers spread over the cores."""
    import os

    if hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, range(os.cpu_count() or 1))
        except OSError:
            pass
    _WORKER.clear()
    _WORKER.update(domain=domain, renderers={w: FrameRenderer(domain, l0, w, o) for w, o in options.items()},
                   snaps={})


def _load_kept(path: Path) -> dict:
    """``load_snapshot``, keeping the last few loaded: consecutive time means share most of their
    snapshots, and the renderers cache pixel fields by the snapshot's arrays."""
    kept = _WORKER["snaps"]
    key = str(path)
    if key not in kept:
        if len(kept) >= 24:
            kept.pop(next(iter(kept)))
        kept[key] = load_snapshot(path)
    return kept[key]


def _render_one(job) -> float:
    """Render one snapshot's frames (and its gridded velocity file); returns its t (s)."""
    path, outs, piv_file, window = job
    snap = _load_kept(path) if window else load_snapshot(path)
    over = [_load_kept(p) for p in window] if window else None
    for w, out in outs.items():
        _WORKER["renderers"][w].save(snap, out, over)
    if piv_file is not None:
        field_ = piv_from_snapshot(snap, _WORKER["domain"], _WORKER["renderers"]["velocity"].window)
        write_piv_field(field_, piv_file, t=snap.get("t"))
    return float(snap.get("t", float("nan")))


def write_videos(plan: Plan, args: argparse.Namespace) -> None:
    """Write the planned animations from the rendered frame files; report an MP4-to-GIF fallback on stderr."""
    reason = video.mp4_unavailable_reason()
    for w, paths in plan.videos.items():
        frames = plan.frame_files(w)
        for path in paths:
            if path.suffix == ".mp4" and reason and path.with_suffix(".gif") in paths:
                _say(f"warning: cannot write MP4 {path}: {reason}; writing only the GIF")
                continue
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", VideoFallbackWarning)
                written = video.write_video(frames, path, args.fps)
            for c in caught:
                _say(f"warning: {c.message}")
            _say(f"wrote {written} ({len(frames)} frames at {args.fps:g} fps)")


def write_sheets(plan: Plan, args: argparse.Namespace, snaps: list[Path], times: np.ndarray, l0: float,
                 domain) -> None:
    """Write one contact sheet per kind, using the snapshot nearest each requested time, and say which."""
    if len(times) == 0:
        raise RenderError(f"no snapshots in {plan.run_dir / 'snapshots'}")
    idx = nearest_indices(times, plan.sheet_times)
    for want, i in zip(plan.sheet_times, idx):
        _say(f"sheet: t = {want:g} s -> {snaps[i].name} at t = {times[i]:.4f} s")
    chosen = [load_snapshot(snaps[i]) for i in idx]
    overs = None
    if args.average is not None:  # each snapshot loaded once, shared by the panels' windows
        windows = [centred_window(times, times[i], args.average) for i in idx]
        loaded = {j: load_snapshot(snaps[j]) for j in sorted({j for w in windows for j in w})}
        overs = [[loaded[j] for j in w] for w in windows]
    for w in plan.whats:
        out = plan.plots_dir / f"sheet_{w}.png"
        lay = render_contact_sheet(chosen, out, l0=l0, domain=domain, what=w, options=frame_options(args),
                                   overs=overs)
        _say(f"wrote {out} ({len(lay.panels)} panels, {lay.size[0]}x{lay.size[1]} px)")


def write_plots(plan: Plan, args: argparse.Namespace, manifest: dict) -> None:
    """Plot series.csv: levels (column length, tank level, with overlays) and an overview of every column."""
    series_path = plan.run_dir / "series.csv"
    if not series_path.is_file():
        raise RenderError(f"no series.csv in {plan.run_dir}")
    series = read_series(series_path)
    if "t" not in series:
        raise RenderError(f"{series_path} has no 't' column")
    overlays = [load_overlay(spec) for spec in args.overlay]
    label = str(manifest.get("scene") or plan.run_dir.resolve().name)
    if any(c in series for c in LEVEL_COLUMNS):
        out = plot_levels(series, plan.plots_dir / "levels.png", label=label, overlays=overlays,
                          title=f"{label}: column length and tank level")
        _say(f"wrote {out}")
    else:
        _say(f"note: {series_path.name} has no {'/'.join(LEVEL_COLUMNS)} columns; no levels plot"
             + (" (overlays unused)" if overlays else ""))
    out = plot_series_overview(series, plan.plots_dir / "series.png", title=label)
    _say(f"wrote {out}")


def _run(args: argparse.Namespace) -> int:
    """Carry out ``tmps render`` (see ``render_command``); raises RenderError or OSError/ValueError on failure."""
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise RenderError(f"run directory not found: {run_dir}")
    manifest = load_manifest(run_dir)
    if args.p_range is None:
        args.p_range = scene_p_range(manifest)
    snaps, times, bad = readable_snapshots(run_dir)
    for line in bad:
        _say(f"warning: {line}; skipping it")
    none_left = RenderError(f"no readable snapshot left in {run_dir / 'snapshots'}: all {len(bad)} are damaged")
    try:
        plan = make_plan(args, times)
    except RenderError:
        if bad and not snaps:
            raise none_left from None
        raise
    check_overwrites(planned_files(plan, args), run_dir, args.overwrite)
    if plan.frame_indices or plan.sheet_times:
        if not snaps:
            raise none_left if bad else RenderError(f"no snapshots in {run_dir / 'snapshots'}")
        first = load_snapshot(snaps[0])
        l0 = run_l0(manifest, first)
        domain = view_domain(manifest, first, l0)
        if plan.frame_indices:
            render_frames(plan, args, snaps, l0, domain)
            write_videos(plan, args)
        if plan.sheet_times:
            write_sheets(plan, args, snaps, times, l0, domain)
    if plan.plot:
        write_plots(plan, args, manifest)
    return 0


RUN_RENDER = ["--what", "both", "--video", "mp4", "--plot", "--sheet"]  # what ``tmps run`` renders at its end


def render_argv(run_dir, argv: Sequence[str]) -> tuple[int, argparse.Namespace]:
    """``tmps render RUN_DIR ARGV...`` from Python: (exit status, the parsed arguments)."""
    parser = argparse.ArgumentParser(prog=PROG)
    add_render_arguments(parser)
    args = parser.parse_args([str(run_dir), *argv])
    return render_command(args), args


def render_run(run_dir: Path, extra: Sequence[str] = ()) -> tuple[int, list[Path]]:
    """What ``tmps run`` renders when a run ends (``RUN_RENDER``): pressure and velocity
    frames at every snapshot, an MP4 of each, the levels and series plots and the two
    contact sheets, as ``tmps render RUN_DIR --what both --video mp4 --plot --sheet``
    would.  Returns (exit status, the files and folders written)."""
    import os

    jobs = str(max(1, min(2, os.cpu_count() or 1)))  # the run is over: both cores are free
    rc, args = render_argv(run_dir, [*RUN_RENDER, "--overwrite", "--jobs", jobs, *extra])
    plan = make_plan(args, readable_snapshots(Path(run_dir))[1])
    written = [plan.frames_dir] + [v for vs in plan.videos.values() for v in vs] + [plan.plots_dir]
    return rc, [w for w in written if w.exists()]


def render_command(args: argparse.Namespace) -> int:
    """Run ``tmps render`` with parsed ``args``; return 0 on success, 1 on an error (explained on stderr)."""
    try:
        return _run(args)
    except (RenderError, ValueError, KeyError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
