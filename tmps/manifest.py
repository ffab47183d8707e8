"""``manifest.json``: what a run folder holds, written atomically at the start,
at the end and whenever the status changes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from . import __version__, backend, schemes
from .errors import RunFileError, damaged
from .outputs.files import atomic_write_json


def read_manifest(path: str | Path) -> dict:
    """``manifest.json`` as a dict; RunFileError (RunFileMissing where absent) names what is wrong."""
    path = Path(path)
    try:
        man = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:  # missing, unreadable, cut short, not JSON or not UTF-8
        raise damaged(path, "the manifest", e) from None
    if not isinstance(man, dict):
        raise RunFileError(f"the manifest {path} is damaged (a JSON {type(man).__name__}, not an object)")
    return man


def write_manifest(path: Path, scene, solver, *, status: str, reason: str, steps: int, t: float, wall_s: float,
                   timed_from_step: int, frames: int, warnings: dict) -> None:
    """Parameters, versions, counts, constants, steps, wall time (s), stage times (s) and status."""
    import taichi as ti

    d = scene.domain
    man = {
        "scene": scene.name, "status": status, "reason": reason,
        "scheme": schemes.describe(scene.values), "params": scene.values, "info": scene.info, "predictions": scene.predictions,
        "counts": scene.particles.counts(),
        "domain": [[d.x0, d.y0], [d.x1, d.y1]],
        "versions": {"tmps": __version__, "taichi": ".".join(map(str, ti.__version__)),
                     "numpy": np.__version__, "python": sys.version.split()[0]},
        "backend": vars(backend.current()), "constants": vars(solver.const),
        "steps": steps, "t": t, "wall_s": wall_s,
        "stage_seconds": dict(solver.timer.total), "timed_from_step": timed_from_step,
        "neighbour_builds": solver.nl.builds,
        "frames": frames, "warnings": dict(warnings),
    }
    atomic_write_json(path, man)
