"""Colour scales: which colour map a frame kind uses, its colour bar title, and the round
top speeds of automatic speed ranges."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from .options import FrameOptions
from .raster import nice_number


def colorbar_title(what: str) -> str:
    """Return the colour bar title, with units, for frames of kind ``what``."""
    return {"pressure": "p [Pa]", "velocity": "|u| [m/s]", "vorticity": "vorticity [1/s]"}[what]


VORTICITY_CMAP = "RdBu_r"  # diverging, white at 0: counter-clockwise (positive) red, clockwise blue


def speed_of(snapshot: Mapping[str, np.ndarray]) -> np.ndarray:
    """Return particle speeds |vel| (m/s)."""
    vel = np.asarray(snapshot["vel"], dtype=np.float64)
    return np.hypot(vel[:, 0], vel[:, 1])


def auto_speed_max(speeds: np.ndarray) -> float:
    """Return a round speed (m/s) at or above the largest finite one of ``speeds`` (at least 1 mm/s)."""
    speeds = np.asarray(speeds, dtype=np.float64)
    speeds = speeds[np.isfinite(speeds)]
    top = float(speeds.max()) if speeds.size else 0.0
    return nice_number(max(top, 1e-3), up=True)



def frame_cmap(what: str, options: FrameOptions) -> str:
    """The colour map (matplotlib name) of frames of kind ``what``."""
    return {"pressure": options.pressure_cmap, "velocity": options.speed_cmap, "vorticity": VORTICITY_CMAP}[what]
