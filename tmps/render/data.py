"""Reading a run directory: manifest, snapshots, series.csv and experimental csv files.

Everything here is plain numpy / json; nothing renders. Units are SI throughout
(metres, seconds, pascals) as written by the solver.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..outputs.series import read_series  # noqa: F401  (re-exported for the render modules)
from ..outputs.snapshots import list_snapshots  # noqa: F401
from ..outputs.snapshots import load_snapshot as _load_snapshot
from ..outputs.snapshots import snapshot_time  # noqa: F401  (RunFileError on a damaged snapshot)

from ..kinds import DEACTIVATED, DUMMY, FLUID, WALL  # noqa: F401  (re-exported for the render modules)

Domain = tuple[tuple[float, float], tuple[float, float]]


def load_manifest(run_dir: Path) -> dict:
    """Return the parsed ``manifest.json`` of ``run_dir``, or ``{}`` when it is absent;
    ``tmps.errors.RunFileError`` where it is damaged."""
    path = Path(run_dir) / "manifest.json"
    if not path.is_file():
        return {}
    from ..manifest import read_manifest

    return read_manifest(path)


def snapshot_times(paths: Sequence[Path]) -> np.ndarray:
    """Return the simulated times (s) of ``paths`` as a float array, in the given order."""
    return np.array([snapshot_time(p) for p in paths], dtype=float)


def readable_snapshots(run_dir: Path) -> tuple[list[Path], np.ndarray, list[str]]:
    """The run's snapshot files whose time can be read, their times (s), and one line for each
    damaged one (``tmps.errors.RunFileError``'s message), which is left out."""
    from ..errors import RunFileError

    kept, times, bad = [], [], []
    for p in list_snapshots(run_dir):
        try:
            times.append(snapshot_time(p))
        except RunFileError as e:
            bad.append(str(e))
            continue
        kept.append(p)
    return kept, np.array(times, dtype=float), bad


def load_snapshot(path: Path) -> dict[str, np.ndarray]:
    """One snapshot as a dict of arrays (``outputs.snapshots.load_snapshot``) with
    ``t`` and ``l0`` as Python floats."""
    snap = _load_snapshot(path)
    for k in ("t", "l0"):
        if k in snap:
            snap[k] = float(snap[k])
    return snap


def run_l0(manifest: Mapping, snapshot: Mapping | None = None) -> float:
    """Return the particle spacing l0 (m): from the snapshot's ``l0`` if present, else ``manifest["params"]["l0"]``.

    Raises ``ValueError`` when neither holds it.
    """
    if snapshot is not None and snapshot.get("l0") is not None:
        return float(snapshot["l0"])
    try:
        return float(manifest["params"]["l0"])
    except (KeyError, TypeError) as exc:
        raise ValueError("particle spacing l0 not found in the snapshot nor in manifest params") from exc


def domain_from_manifest(manifest: Mapping) -> Domain | None:
    """Return the manifest's ``domain`` ``((xmin, ymin), (xmax, ymax))`` in m, or ``None`` when absent."""
    dom = manifest.get("domain") if manifest else None
    if dom is None:
        return None
    (x0, y0), (x1, y1) = dom
    return (float(x0), float(y0)), (float(x1), float(y1))


def domain_from_particles(pos: np.ndarray, kind: np.ndarray | None, l0: float) -> Domain:
    """Return the bounding box (m) of the fluid, wall and dummy particles, padded by one l0 on every side.

    Deactivated particles and non-finite positions are ignored. In a closed
    tank the walls bound the fluid, so the box is the same for every frame;
    where fluid can leave the walls' box, pass a fixed domain (the manifest's) instead.
    """
    pos = np.asarray(pos, dtype=float)
    keep = np.isfinite(pos).all(axis=1)
    if kind is not None:
        keep &= np.isin(np.asarray(kind), (FLUID, WALL, DUMMY))
    pts = pos[keep]
    if len(pts) == 0:
        return (0.0, 0.0), (l0, l0)
    lo = pts.min(axis=0) - l0
    hi = pts.max(axis=0) + l0
    return (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1]))


def union_domain(a: Domain | None, b: Domain | None) -> Domain | None:
    """Return the smallest box (m) holding both boxes ``a`` and ``b`` (either may be None)."""
    if a is None or b is None:
        return a or b
    return ((min(a[0][0], b[0][0]), min(a[0][1], b[0][1])), (max(a[1][0], b[1][0]), max(a[1][1], b[1][1])))


def view_domain(manifest: Mapping, snapshot: Mapping, l0: float) -> Domain:
    """Return the field of view (m) for a run: the manifest's domain grown to hold the snapshot's particles.

    The solver's ``domain`` may bound the fluid only; the walls and dummies
    around it are part of the picture, so the particles' box (padded by l0) is added.
    """
    return union_domain(domain_from_manifest(manifest),
                        domain_from_particles(snapshot["pos"], snapshot.get("kind"), l0))


def nearest_indices(times: np.ndarray, targets: Sequence[float]) -> list[int]:
    """Return, for each target time (s), the index of the nearest entry of ``times`` (s)."""
    times = np.asarray(times, dtype=float)
    if len(times) == 0:
        raise ValueError("no snapshots to choose from")
    return [int(np.argmin(np.abs(times - float(t)))) for t in targets]


def every_indices(times: np.ndarray, every: float) -> list[int]:
    """Return indices of snapshots spaced about ``every`` seconds apart (nearest to t0 + k*every), without repeats."""
    times = np.asarray(times, dtype=float)
    if len(times) == 0:
        return []
    if every <= 0:
        raise ValueError("--every must be positive")
    t0, t1 = times.min(), times.max()
    targets = t0 + every * np.arange(int(np.floor((t1 - t0) / every + 1e-9)) + 1)
    out: list[int] = []
    for i in nearest_indices(times, targets):
        if not out or out[-1] != i:
            out.append(i)
    return out


def is_series_csv(path: Path) -> bool:
    """Tell whether ``path`` looks like a solver ``series.csv``: its first non-comment line is a header of
    three or more columns, one of them ``t``."""
    with open(path, encoding="utf-8") as fh:
        for ln in fh:
            if ln.strip() and not ln.lstrip().startswith("#"):
                cells = [c.strip() for c in re.split(r"[,\s]+", ln.strip()) if c.strip()]
                return "t" in cells and len(cells) > 2
    return False


def read_xy_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a two-column csv (t in s, value in SI units) as ``(t, value)`` arrays.

    ``#`` comment lines and blank lines are skipped, as is a non-numeric header
    line; cells may be separated by commas or white space. Extra columns are ignored.
    """
    ts, vs = [], []
    with open(path, encoding="utf-8") as fh:
        for ln in fh:
            s = ln.split("#", 1)[0].strip()
            if not s:
                continue
            cells = [c for c in re.split(r"[,\s]+", s) if c]
            try:
                t, v = float(cells[0]), float(cells[1])
            except (ValueError, IndexError):
                continue  # header or malformed line
            ts.append(t)
            vs.append(v)
    if not ts:
        raise ValueError(f"{path}: no numeric (t, value) rows")
    return np.array(ts), np.array(vs)
