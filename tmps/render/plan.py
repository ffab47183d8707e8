"""What ``tmps render`` will write, decided before anything is drawn: the folders, the frames
(which snapshots), videos, sheets and plots (``make_plan``), and the check that nothing
outside the run directory is overwritten unasked (``check_overwrites``)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .arguments import RenderError
from .data import every_indices, nearest_indices
from .frame import frame_path
from .sheet import DEFAULT_SHEET_TIMES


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


def is_inside(path: Path, root: Path) -> bool:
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
    clash = [p for p in paths if Path(p).exists() and not is_inside(p, run_dir)]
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
    if plan.frame_indices and "velocity" in plan.whats and writes_piv(args):
        files += plan.piv_files(args.piv_format)
    if plan.plot:
        files += [plan.plots_dir / "levels.png", plan.plots_dir / "series.png"]
    return files


def writes_piv(args: argparse.Namespace) -> bool:
    """Tell whether gridded velocity files are written beside velocity frames (also when no arrows are drawn)."""
    return args.piv_format != "none"
