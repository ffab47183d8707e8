"""``checkpoint/state.npz``: everything needed to continue a run bit for bit.

The solver's part comes from ``Solver.dump_state`` (particle state, pressure
warm start, neighbour list); the run's part is the clock (t, step, dt), each
schedule's next due time, the frame count and the wall time so far.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from .errors import RunFileError, RunFileMissing
from .outputs.files import atomic_savez


class CheckpointError(RunFileError):
    """A checkpoint is missing, damaged or from another scene."""


class MissingCheckpoint(CheckpointError, RunFileMissing):
    """The run folder has no checkpoint."""


def save(path: Path, solver, clock, schedules, *, frames: int, wall_s: float) -> None:
    data = dict(solver.dump_state(), t=clock.t, step=clock.step, dt=clock.dt, frames=frames, wall_s=wall_s,
                **{"next_" + s.name: s.next for s in schedules})
    atomic_savez(path, compress=False, **data)


def load(path: Path) -> dict:
    """The checkpoint's arrays; CheckpointError names what is wrong."""
    if not path.exists():
        raise MissingCheckpoint(f"no checkpoint to resume from: {path} is missing "
                                "(a run writes one every --checkpoint-every s and when it stops)")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise CheckpointError(f"the checkpoint {path} cannot be read ({type(e).__name__}: {e}); "
                              "it is damaged: start the run again without --resume") from None


def restore(data: dict, solver, clock, schedules) -> tuple[int, float]:
    """Put the checkpoint into the solver, the clock and the schedules; returns (frames, wall_s)."""
    try:
        solver.restore_state(data)
        clock.t, clock.step, clock.dt = float(data["t"]), int(data["step"]), float(data["dt"])
        for s in schedules:
            s.next = float(data["next_" + s.name])
        return int(data["frames"]), float(data["wall_s"])
    except KeyError as e:
        raise CheckpointError(f"the checkpoint lacks {e}: it was written by another version of tmps; "
                              "start the run again without --resume") from None
