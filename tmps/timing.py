"""Stage timers: one tuple of stage names feeds the step, the run loop's
outputs, the manifest and ``tmps bench``.

Timers never nest (a stage entered while another is open is an error), so the
stage times of a run add up to at most its wall time.  A stage may be
entered several times per step (the neighbour list is refreshed up to three
times); its time accumulates.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

# in the order a step runs them, then the run loop's outputs
STAGES = (
    "neighbours",  # 1, 2c, 3a  neighbour list (Verlet, rebuilt when needed)
    "explicit",  # 2, 2b       viscosity and gravity; prediction u*, x*
    "surface_tension",  # 2a   surface-tension acceleration
    "collision",  # 2d         collision model on u*, x*
    "number_density",  # 3     n* at x*
    "surface",  # 4            free-surface judgement
    "pressure_build",  # 5a-c  source, assembly, Dirichlet set
    "pressure_solve",  # 5d    PCG and the stored pressure
    "correction",  # 6         pressure gradient -> u^{n+1}, x^{n+1}
    "boundary",  # 7           deactivation outside the domain, health figures
    "output",  # series, snapshots, VTK, checkpoints
    "frames",  # frames rendered during the run, the live window
)


class StageTimer:
    """Wall time per stage (s), accumulated; ``ti.sync`` at a stage's end makes GPU timings honest
    (a CPU launch returns when its kernel has run, so there it is skipped: 16 calls a step)."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.total = {name: 0.0 for name in STAGES}
        self._open = None
        self._sync = None  # ti.sync, or a no-op on the CPU (_sync_for_timing); looked up at the first timed stage

    @contextmanager
    def __call__(self, name: str):
        if name not in self.total:
            raise KeyError(f"unknown stage {name!r}; the stages are {', '.join(STAGES)}")
        if self._open is not None:
            raise RuntimeError(f"stage {name!r} entered inside stage {self._open!r}: timers must not nest")
        if not self.enabled:
            yield
            return
        if self._sync is None:
            self._sync = _sync_for_timing()
        self._open = name
        t0 = time.perf_counter()
        try:
            yield
            self._sync()
        finally:
            self.total[name] += time.perf_counter() - t0
            self._open = None

    def reset(self) -> None:
        for name in self.total:
            self.total[name] = 0.0


def _sync_for_timing():
    """``ti.sync`` on GPU backends, where launches are asynchronous; a no-op on the CPU, where a
    launch returns after its kernel has run (measured: a 450 ms kernel, then 0.1 ms of sync)."""
    import taichi as ti

    from . import backend

    return (lambda: None) if backend.current().arch == "cpu" else ti.sync
