"""The run's terminal side: the progress line and the stop signals."""

from __future__ import annotations

import math
import signal
import sys
import threading
import time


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
