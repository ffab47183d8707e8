"""The frames of ``render_frames`` rendered in one process or a pool of them.

Each process holds one ``FrameWorker``: a renderer per frame kind (sharing one
``CoverCache``) and the last few loaded snapshots.  A process of a ``spawn`` pool is reached
only through its initializer and the function it maps, both module functions, so the
worker of this process is the one module-level name here (``_worker``); the parent renders
with its own ``FrameWorker`` when it renders alone.  The files are the same either way.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable, Sequence

from .data import load_snapshot
from .fields import CoverCache
from .frame import FrameRenderer
from .piv import piv_from_snapshot, write_piv_field


class FrameWorker:
    """One process's renderers (one per kind, built once) and its kept snapshots."""

    def __init__(self, domain, l0: float, options: dict):
        covers = CoverCache()
        self.domain = domain
        self.renderers = {w: FrameRenderer(domain, l0, w, o, covers) for w, o in options.items()}
        self.snaps: dict[str, dict] = {}

    def load_kept(self, path: Path) -> dict:
        """``load_snapshot``, keeping the last few loaded: consecutive time means share most of their
        snapshots, and the renderers cache pixel fields by the snapshot's arrays."""
        kept = self.snaps
        key = str(path)
        if key not in kept:
            if len(kept) >= 24:
                kept.pop(next(iter(kept)))
            kept[key] = load_snapshot(path)
        return kept[key]

    def render_one(self, job) -> float:
        """Render one snapshot's frames (and its gridded velocity file); returns its t (s)."""
        path, outs, piv_file, window = job
        snap = self.load_kept(path) if window else load_snapshot(path)
        over = [self.load_kept(p) for p in window] if window else None
        for w, out in outs.items():
            self.renderers[w].save(snap, out, over)
        if piv_file is not None:
            field_ = piv_from_snapshot(snap, self.domain, self.renderers["velocity"].window)
            write_piv_field(field_, piv_file, t=snap.get("t"))
        return float(snap.get("t", float("nan")))


_worker: FrameWorker | None = None  # this process's worker, in a pool's process (module docstring)


def _unpin() -> None:
    """A renderer started from a run pinned to one core (``backend.pin_to_one_core``) inherits
    that pin; it is lifted here so the workers spread over the cores."""
    import os

    if hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, range(os.cpu_count() or 1))
        except OSError:
            pass


def _init_worker(domain, l0: float, options: dict) -> None:
    """Build this pool process's ``FrameWorker`` (unpinned, ``_unpin``)."""
    global _worker
    _unpin()
    _worker = FrameWorker(domain, l0, options)


def _render_one(job) -> float:
    """``FrameWorker.render_one`` of this pool process's worker."""
    return _worker.render_one(job)


def _spawn_can_import_main() -> bool:
    """True when processes started by ``spawn`` can re-import this program's ``__main__``
    (``python -m``, a console script or a script file; not a notebook or stdin)."""
    import os

    main = sys.modules.get("__main__")
    if getattr(main, "__spec__", None) is not None:
        return True
    f = getattr(main, "__file__", None)
    return bool(f) and os.path.isfile(f)


def render_jobs(jobs: Sequence, config: tuple, n_proc: int, say: Callable[[str], None]) -> list[float]:
    """Render ``jobs`` ((snapshot, {kind: png}, piv file or None, mean window or None)) with the
    renderers of ``config`` (domain, l0, {kind: FrameOptions}) in ``n_proc`` processes (1: here,
    with progress lines); returns each job's t (s)."""
    if n_proc == 1:
        _unpin()
        worker = FrameWorker(*config)
        times = []
        step = max(1, len(jobs) // 10)
        for k, job in enumerate(jobs):
            times.append(worker.render_one(job))
            if (k + 1) % step == 0 or k + 1 == len(jobs):
                say(f"frame {k + 1}/{len(jobs)} (t = {times[-1]:.4f} s)")
        return times
    import multiprocessing as mp  # each process renders every n-th snapshot; the files are the same

    with mp.get_context("spawn").Pool(n_proc, initializer=_init_worker, initargs=config) as pool:
        times = pool.map(_render_one, jobs, chunksize=max(1, len(jobs) // (4 * n_proc)))
    say(f"rendered {len(jobs)} snapshots in {n_proc} processes")
    return times
