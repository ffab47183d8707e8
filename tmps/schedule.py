"""Output schedules in simulated time: one object per output (series,
snapshots, frames, the live window, checkpoints)."""

from __future__ import annotations

import math

EPS_T = 1e-12  # s, allowance when comparing simulated times


class Schedule:
    """Due every ``every`` s of simulated time from ``first`` on; ``every`` = 0: once,
    at ``first`` (and at the end of a run, for outputs that ask ``final_due``)."""

    def __init__(self, name: str, every: float, first: float = 0.0):
        self.name, self.every, self.next = name, float(every), float(first)
        self.written_at: float | None = None  # simulated time of the last write

    def due(self, t: float) -> bool:
        """True once per period: at the first call with t >= the next due time,
        which then moves past t."""
        if t >= self.next - EPS_T:
            while self.next <= t + EPS_T:
                self.next += self.every if self.every > 0 else math.inf
            return True
        return False

    def final_due(self, t: float) -> bool:
        """At the end of a run: true unless this output was already written at t."""
        return self.written_at != t
