"""The one place that calls ``ti.init``: architecture, precision, threads.

Every other module asks this one for the real type (``real()``) and never
initialises Taichi itself.  Taichi allows one ``ti.init`` per process (a second
call invalidates every field), so ``init`` is idempotent for the same settings
(a call that leaves ``threads`` unset accepts the thread count in force) and
refuses different ones.

    arch       ``cpu`` (default), ``cuda``, ``vulkan``, ``metal`` or ``gpu`` (any
               GPU); also read from the ``TMPS_ARCH`` environment variable.
               Taichi silently falls back to the CPU when a GPU backend is
               missing; we refuse instead, naming the arch.
    precision  ``f64`` (default) or ``f32`` for the particle state.  The
               pressure solve is always f64: in f32 the true CG residual was
               measured to stall at 1e-5 to 3e-4 while the recursive residual
               claimed 1e-9.
    threads    CPU thread count (``cpu_max_num_threads``); None lets Taichi use
               all cores.  One thread also pins the process to one core
               (``pin_to_one_core``).
    fast_math  LLVM's fast-math (Taichi's default, on): it may reassociate float
               sums, vectorised for the host's SIMD width, so each CPU kind rounds
               a run differently.  Off compiles the sums in program order: a
               round-off twin of the same run, as another CPU's vector width is
               (``benchmarks/scheme_targets.py`` runs both).  ``TMPS_FAST_MATH=0``
               (or ``1``) in the environment overrides the argument for every
               ``init`` of the process and of the runs it starts: the switch that
               runs the whole test suite as that twin (README, "Tests"); a run's
               ``manifest.json`` "backend" records what was compiled, its "params"
               what was asked.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path
from dataclasses import dataclass

ARCHS = ("cpu", "cuda", "vulkan", "metal", "gpu")
PRECISIONS = ("f64", "f32")


class BackendError(RuntimeError):
    """The requested Taichi backend cannot be used."""


@dataclass(frozen=True)
class Backend:
    """The Taichi settings in force: arch, precision of the particle state, CPU threads (None: all cores)."""

    arch: str
    precision: str
    threads: int | None
    fast_math: bool = True


_current: Backend | None = None


def resolve_arch(arch: str | None) -> str:
    """The arch to use: the argument, else ``$TMPS_ARCH``, else ``cpu``."""
    arch = (arch or os.environ.get("TMPS_ARCH") or "cpu").lower()
    if arch not in ARCHS:
        raise BackendError(f"arch {arch!r} is not one of {', '.join(ARCHS)}")
    return arch


FAST_MATH_ENV = "TMPS_FAST_MATH"


def resolve_fast_math(fast_math: bool) -> bool:
    """The fast-math setting to use: ``$TMPS_FAST_MATH`` (0/1, false/true, off/on) where set, else the argument."""
    env = os.environ.get(FAST_MATH_ENV, "").strip().lower()
    if not env:
        return bool(fast_math)
    if env in ("0", "false", "off", "no"):
        return False
    if env in ("1", "true", "on", "yes"):
        return True
    raise BackendError(f"{FAST_MATH_ENV}={env!r} is not one of 0, 1, false, true, off, on")


def init(arch: str | None = None, precision: str = "f64", threads: int | None = None,
         profiler: bool = False, fast_math: bool = True) -> Backend:
    """Initialise Taichi once for this process and return the settings in force; ``profiler``
    turns on Taichi's kernel profiler (``benchmarks/kernel_profile.py``)."""
    global _current
    arch = resolve_arch(arch)
    fast_math = resolve_fast_math(fast_math)
    if precision not in PRECISIONS:
        raise BackendError(f"precision {precision!r} is not one of {', '.join(PRECISIONS)}")
    if threads is not None and not (1 <= int(threads) <= 1024):
        raise BackendError(f"threads = {threads} must be an integer in [1, 1024]")
    wanted = Backend(arch, precision, None if threads is None else int(threads), bool(fast_math))
    if _current is not None:
        if wanted == _current or (wanted.threads is None and wanted.arch == _current.arch
                                  and wanted.precision == _current.precision
                                  and wanted.fast_math == _current.fast_math):
            return _current
        raise BackendError(
            f"Taichi is already initialised as {_current}; {wanted} needs a new process "
            "(one ti.init per process)")

    import taichi as ti

    kwargs = dict(
        # ``gpu``: the first of these that works.  Taichi's own ti.gpu also probes OpenGL, whose
        # probe crashed the process (segfault) on a headless machine without a GPU
        arch=[ti.cuda, ti.vulkan, ti.metal] if arch == "gpu" else getattr(ti, arch),
        default_fp=ti.f64 if precision == "f64" else ti.f32,
        default_ip=ti.i32,
        offline_cache=True,
        log_level=ti.WARN,
        random_seed=0,
        kernel_profiler=bool(profiler),
        fast_math=bool(fast_math),
    )
    clear_stale_cache_lock()
    if arch == "cpu" and threads is not None:
        kwargs["cpu_max_num_threads"] = int(threads)
        if int(threads) == 1:
            pin_to_one_core()
    ti.init(**kwargs)
    got = ti.lang.impl.current_cfg().arch
    if arch != "cpu" and got in (ti.x64, ti.arm64):
        raise BackendError(
            f"arch {arch!r} was requested but is not available on this machine "
            "(Taichi fell back to the CPU); use --arch cpu")
    _current = wanted
    return _current


STALE_LOCK_S = 120.0  # s; Taichi holds its cache lock only while it reads or writes the cache's index


def cache_dir() -> Path:
    """Taichi's offline-cache folder (``$TI_OFFLINE_CACHE_FILE_PATH``, else Taichi's default)."""
    base = os.environ.get("TI_OFFLINE_CACHE_FILE_PATH") or os.path.join(os.path.expanduser("~"), ".cache", "taichi")
    return Path(base) / "ticache"


def clear_stale_cache_lock(now: float | None = None) -> bool:
    """Remove Taichi's offline-cache lock file where it is older than ``STALE_LOCK_S``, with one
    warning line; return whether one was removed.

    Why: Taichi 1.7 takes ``ticache/ticache.lock`` (created exclusively) around each read and
    write of the cache's index and deletes it afterwards.  A process killed in between (a kill
    at a timeout, a machine that lost power) leaves the file behind, and every later process
    then fails to take the lock, prints "Lock ... failed", and compiles every kernel from
    scratch: measured here, a one-step dam-break process took 9.1-9.5 s with a lock left over
    from a killed run and 5.4 s once it was gone (the other runs on the machine at the time
    slowed both).  A live holder keeps the file for milliseconds, so one older than two
    minutes has no holder."""
    lock = cache_dir() / "ticache.lock"
    try:
        age = (time.time() if now is None else now) - lock.stat().st_mtime
    except OSError:
        return False
    if age < STALE_LOCK_S:
        return False
    try:
        lock.unlink()
    except OSError as e:
        warnings.warn(f"Taichi's cache lock {lock} is {age:.0f} s old and could not be removed ({e.strerror}); "
                      "every kernel will be compiled afresh until it is deleted", RuntimeWarning, stacklevel=2)
        return False
    warnings.warn(f"removed Taichi's cache lock {lock}, left {age:.0f} s ago by a process that did not finish; "
                  "without it every kernel would be compiled afresh", RuntimeWarning, stacklevel=2)
    return True


def pin_to_one_core() -> int | None:
    """Pin this process (before ``ti.init``, so Taichi's worker thread inherits it) to one
    core: the one in ``$TMPS_CORE`` if set (``tmps bench --jobs N`` gives each run its
    own), else the core it is running on.  Returns the core, or None where affinity
    cannot be set (not Linux) or only one core is allowed anyway.

    Why: with ``cpu_max_num_threads = 1`` a kernel launch still hands its loop to a
    worker thread, and the hand-off costs several times more when that thread may sit
    on another core than when it is pinned to this one (measured: docs/performance.md,
    "Threads")."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) <= 1:
        return None
    want = os.environ.get("TMPS_CORE")
    if want is not None and want.strip().lstrip("-").isdigit():
        core = allowed[int(want) % len(allowed)]
    else:
        core = _current_core()
        if core not in allowed:
            core = allowed[0]
    os.sched_setaffinity(0, {core})
    return core


def _current_core() -> int:
    """The core this process runs on now (Linux /proc/self/stat, field 39), else -1."""
    try:
        with open("/proc/self/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[36])
    except (OSError, ValueError, IndexError):
        return -1


def current() -> Backend:
    """The settings in force; initialises the default backend if none is."""
    return _current if _current is not None else init()


def real():
    """The Taichi real type of the particle state (f64 or f32)."""
    import taichi as ti

    return ti.f64 if current().precision == "f64" else ti.f32
