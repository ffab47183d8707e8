"""The ``tmps render RUN_DIR`` command: frames, videos, contact sheets and plots of a finished (or running) run.

``add_render_arguments`` (``arguments``) fills an argparse parser; ``render_command`` runs it
and returns an exit status (0 done, 1 error, with the reason on stderr).  The command's parts
live in their own modules: the arguments and the frame look they ask for (``arguments``),
what will be written (``plan``), the frames' processes (``workers``); this module carries the
plan out (frames, videos, sheets, plots).  Their names stay importable from here.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import damaged
from ..outputs.files import atomic_path
from ..outputs.snapshots import DAMAGED_NPZ
from .arguments import DEFAULT_P_RANGE, PROG, RenderError, add_render_arguments, frame_options, scene_p_range
from .data import (FLUID, load_manifest, load_snapshot, nearest_indices, read_series, readable_snapshots, run_l0,
                   snapshot_times, view_domain)
from .frame import FrameRenderer, auto_speed_max
from .plan import Plan, check_overwrites, is_inside, make_plan, planned_files, writes_piv
from .plots import LEVEL_COLUMNS, load_overlay, plot_levels, plot_series_overview
from .sheet import render_contact_sheet
from .smooth import centred_window
from .workers import _spawn_can_import_main, render_jobs
from . import video
from .video import VideoFallbackWarning

__all__ = ["DEFAULT_P_RANGE", "PROG", "RUN_RENDER", "Plan", "RenderError", "add_render_arguments", "check_overwrites",
           "frame_options", "make_plan", "planned_files", "render_argv", "render_command", "render_frames",
           "render_run", "scene_p_range", "write_frame_index", "write_plots", "write_sheets", "write_videos"]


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
    write_piv = "velocity" in plan.whats and writes_piv(args)
    piv_files = plan.piv_files(args.piv_format) if write_piv else []
    times_all = snapshot_times(snaps) if args.average is not None else None
    jobs = [(path, {w: files[w][k] for w in plan.whats}, piv_files[k] if write_piv else None,
             _mean_window(snaps, times_all, plan.frame_indices[k], args.average))
            for k, path in enumerate(chosen)]
    n_proc = max(1, min(args.jobs, len(jobs)))
    if n_proc > 1 and not _spawn_can_import_main():
        n_proc = 1  # a notebook or a script on stdin: spawned workers could not re-import __main__
    config = (domain, l0, {w: r.options for w, r in renderers.items()})
    times = render_jobs(jobs, config, n_proc, _say)
    index_rows = [(k, path.name, t) for k, (path, t) in enumerate(zip(chosen, times))]
    if is_inside(plan.frames_dir, plan.run_dir):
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
