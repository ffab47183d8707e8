"""``snapshots/snap_NNNNNN.npz``: the particle state at output times.

Arrays: ``t`` (s), ``step``, ``pos`` (N, 2) m, ``vel`` (N, 2) m/s, ``p`` (N,) Pa,
``n`` (N,) number density n* (paper eq. 2; ``ParticleState.pnd``), ``kind``
(N,) int8 (``tmps.kinds.ParticleKind``: 0 fluid, 1 pressure wall, 2 dummy,
3 deactivated), ``surface`` (N,) bool, ``l0`` (m).
Written atomically, numbered in time order.
"""

from __future__ import annotations

from pathlib import Path

import zipfile

import numpy as np

from ..errors import RunFileError, damaged
from .files import atomic_savez

# what np.load raises on a file that is cut short, overwritten or not an npz
DAMAGED_NPZ = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zipfile.LargeZipFile)


# the particle-state arrays of a snapshot (ParticleState.host() returns exactly these)
STATE_ARRAYS = ("pos", "vel", "p", "n", "kind", "surface")

class SnapshotWriter:
    """Writes ``folder/snap_NNNNNN.npz``, numbered from ``index`` (0, or the count kept on resume)."""

    def __init__(self, folder: str | Path, l0: float):
        self.folder = Path(folder)
        self.l0 = float(l0)
        self.index = 0

    def write(self, t: float, step: int, state: dict) -> Path:
        """Write the arrays of ``state`` (``ParticleState.host()`` names) at time t (s); return the path."""
        path = self.folder / f"snap_{self.index:06d}.npz"
        atomic_savez(path, t=np.float64(t), step=np.int64(step), l0=np.float64(self.l0),
                     **{k: state[k] for k in STATE_ARRAYS})
        self.index += 1
        return path


def list_snapshots(run_dir: str | Path) -> list[Path]:
    """The snapshot files of a run directory, in time order."""
    return sorted((Path(run_dir) / "snapshots").glob("snap_*.npz"))


def load_snapshot(path: str | Path) -> dict[str, np.ndarray]:
    """All arrays of one snapshot file, loaded into memory; RunFileError names a damaged or missing one."""
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except DAMAGED_NPZ as e:
        raise damaged(path, "the snapshot", e) from None


def snapshot_time(path: str | Path) -> float:
    """The simulated time ``t`` (s) of one snapshot, reading only that array; RunFileError as ``load_snapshot``."""
    try:
        with np.load(path) as z:
            return float(z["t"])
    except DAMAGED_NPZ as e:
        raise damaged(path, "the snapshot", e) from None


__all__ = ["STATE_ARRAYS", "SnapshotWriter", "list_snapshots", "load_snapshot", "snapshot_time", "RunFileError"]
