"""How far apart two pictures of the same snapshot are: a live view saved from the window and
``tmps render``'s frame (the live view's claim: walls within 2 px, median fluid colour difference at most
12/255).  Used by the tests and ``benchmarks/live_check.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

WALL_GREY, DUMMY_GREY, WHITE = 128, 205, 255  # FrameOptions' default wall, dummy and background colours


def _grey(im: np.ndarray, level: int) -> np.ndarray:
    return np.all(np.abs(im - level) <= 3, axis=-1)


def picture_difference(view: np.ndarray, frame: np.ndarray, area) -> tuple[float, float]:
    """(wall_px, fluid_diff) of two (H, W, 3) uint8 pictures inside ``area`` (c0, r0, c1, r1) px,
    the particle area: ``wall_px`` the farthest any wall pixel of one lies from a wall pixel of
    the other (px), ``fluid_diff`` the median over the frame's fluid pixels (neither wall,
    dummy nor background) of the mean absolute colour difference (0 to 255)."""
    from scipy.ndimage import distance_transform_edt

    if view.shape != frame.shape:
        raise ValueError(f"the pictures differ in size: {view.shape} and {frame.shape}")
    c0, r0, c1, r1 = area
    view, frame = view[r0:r1, c0:c1, :3].astype(int), frame[r0:r1, c0:c1, :3].astype(int)
    wv, wf = _grey(view, WALL_GREY), _grey(frame, WALL_GREY)
    if not wv.any() or not wf.any():
        raise ValueError("no wall pixels in one of the pictures")
    wall_px = max(float(distance_transform_edt(~wf)[wv].max()), float(distance_transform_edt(~wv)[wf].max()))
    fluid = ~(wf | _grey(frame, DUMMY_GREY) | _grey(frame, WHITE))
    if not fluid.any():
        raise ValueError("no fluid pixels in the frame")
    return wall_px, float(np.median(np.abs(view - frame).mean(axis=-1)[fluid]))


def particle_area(run: Path, what: str, size: tuple[int, int]) -> tuple[int, int, int, int]:
    """(c0, r0, c1, r1) px of the particle area of ``run``'s frames of kind ``what`` at ``size``."""
    from ..outputs.snapshots import list_snapshots
    from .data import load_manifest, load_snapshot, run_l0, view_domain
    from .frame import FrameRenderer
    from .options import FrameOptions

    manifest = load_manifest(Path(run))
    first = load_snapshot(list_snapshots(run)[0])
    l0 = run_l0(manifest, first)
    return FrameRenderer(view_domain(manifest, first, l0), l0, what, FrameOptions(size=size)).view.clip
