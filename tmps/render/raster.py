"""Pixel-level building blocks: colour look-up tables, the data-to-pixel view, disc splatting.

Pixel convention: pixel (row r, column c) covers the square [c, c+1) x [r, r+1)
in image coordinates, so its centre is (c + 0.5, r + 0.5). Image rows grow
downwards; data y grows upwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

RGB = tuple[int, int, int]
#: A pixel rectangle (c0, r0, c1, r1), half-open: columns c0..c1-1, rows r0..r1-1.
Rect = tuple[int, int, int, int]


@lru_cache(maxsize=16)
def colormap_lut(name: str, n: int = 256) -> np.ndarray:
    """Return an (n, 3) uint8 RGB table sampling matplotlib colour map ``name`` evenly from 0 to 1.

    Raises ValueError for an unknown name.
    """
    import matplotlib  # deferred: costs ~0.1 s to import

    try:
        cmap = matplotlib.colormaps[name]
    except (KeyError, ValueError):
        raise ValueError(f"unknown colour map {name!r} (use a matplotlib name such as jet, viridis, YlOrRd)") from None
    lut = np.round(cmap(np.linspace(0.0, 1.0, n))[:, :3] * 255.0).astype(np.uint8)
    lut.setflags(write=False)
    return lut


def map_colors(values: np.ndarray, vmin: float, vmax: float, lut: np.ndarray) -> np.ndarray:
    """Map values to RGB through ``lut``: vmin -> first entry, vmax -> last, out-of-range values clamp, NaN -> first."""
    values = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=vmin)
    span = vmax - vmin if vmax != vmin else 1.0
    frac = np.clip((values - vmin) / span, 0.0, 1.0)
    idx = np.rint(frac * (len(lut) - 1)).astype(np.intp)
    return lut[idx]


def nice_number(x: float, up: bool = True) -> float:
    """Round ``x`` > 0 to 1, 2, 2.5 or 5 times a power of ten: the smallest not below ``x`` (up) or the largest not above it."""
    if not np.isfinite(x) or x <= 0:
        raise ValueError(f"nice_number needs a positive finite value, got {x}")
    exp = math.floor(math.log10(x))
    steps = (1.0, 2.0, 2.5, 5.0, 10.0)
    base = 10.0 ** exp
    if up:
        for s in steps:
            if s * base >= x * (1 - 1e-12):
                return s * base
        return 10.0 * base
    for s in reversed(steps):
        if s * base <= x * (1 + 1e-12):
            return s * base
    return base


@dataclass(frozen=True)
class View:
    """An equal-aspect map from data coordinates (m) to image pixel coordinates.

    ``scale`` is pixels per metre; data point (xmin, ymax) lands at pixel
    coordinates (ox, oy). ``clip`` is the pixel rectangle particles may be drawn in.
    """

    xmin: float
    ymax: float
    scale: float
    ox: float
    oy: float
    clip: Rect

    def to_pixel(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (columns, rows) as float pixel coordinates of data points ``pos`` (N,2) m."""
        pos = np.asarray(pos, dtype=np.float64)
        cols = self.ox + (pos[..., 0] - self.xmin) * self.scale
        rows = self.oy + (self.ymax - pos[..., 1]) * self.scale
        return cols, rows

    def pixel_index(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return integer (row, column) indices of the pixels containing data points ``pos`` (N,2) m."""
        cols, rows = self.to_pixel(pos)
        return np.floor(rows).astype(int), np.floor(cols).astype(int)


def fit_view(domain, area: Rect) -> View:
    """Return the View that fits ``domain`` ((xmin, ymin), (xmax, ymax)) in m into pixel rectangle ``area``, centred, equal aspect."""
    (x0, y0), (x1, y1) = domain
    dx, dy = max(x1 - x0, 1e-12), max(y1 - y0, 1e-12)
    c0, r0, c1, r1 = area
    scale = min((c1 - c0) / dx, (r1 - r0) / dy)
    ox = c0 + 0.5 * ((c1 - c0) - dx * scale)
    oy = r0 + 0.5 * ((r1 - r0) - dy * scale)
    return View(xmin=x0, ymax=y1, scale=scale, ox=ox, oy=oy, clip=area)


def splat_discs(canvas: np.ndarray, cols: np.ndarray, rows: np.ndarray, radius_px: float,
                color: np.ndarray, clip: Rect) -> None:
    """Paint filled discs into ``canvas`` (H, W, 3) uint8 in place.

    A pixel is painted when its centre lies within ``radius_px`` of a disc
    centre (``cols``, ``rows`` in float pixel coordinates); the pixel holding
    the centre is always painted, and painted last, so every particle shows its
    own colour there even where discs overlap. ``color`` is one RGB triple or
    (N, 3). Pixels outside ``clip`` are left untouched; non-finite centres are skipped.
    """
    cols = np.asarray(cols, dtype=np.float64)
    rows = np.asarray(rows, dtype=np.float64)
    color = np.asarray(color, dtype=np.uint8)
    per_particle = color.ndim == 2
    finite = np.isfinite(cols) & np.isfinite(rows)
    if not finite.all():  # a blown-up particle (NaN position) is simply not drawn
        cols, rows = cols[finite], rows[finite]
        color = color[finite] if per_particle else color
    if cols.size == 0:
        return
    height, width = canvas.shape[:2]
    c0, r0, c1, r1 = max(clip[0], 0), max(clip[1], 0), min(clip[2], width), min(clip[3], height)
    ci = np.floor(cols).astype(np.int64)
    ri = np.floor(rows).astype(np.int64)
    fx = cols - ci - 0.5
    fy = rows - ri - 0.5
    flat = canvas.reshape(-1, 3)
    r2 = float(radius_px) ** 2
    reach = int(math.ceil(radius_px + 0.5))
    offsets = [(dx, dy) for dy in range(-reach, reach + 1) for dx in range(-reach, reach + 1)
               if (dx, dy) != (0, 0)
               and max(abs(dx) - 0.5, 0.0) ** 2 + max(abs(dy) - 0.5, 0.0) ** 2 <= r2]
    offsets.append((0, 0))
    for dx, dy in offsets:
        pc = ci + dx
        pr = ri + dy
        mask = (pc >= c0) & (pc < c1) & (pr >= r0) & (pr < r1)
        if (dx, dy) != (0, 0):
            mask &= (dx - fx) ** 2 + (dy - fy) ** 2 <= r2
        if not mask.any():
            continue
        idx = pr[mask] * width + pc[mask]
        flat[idx] = color[mask] if per_particle else color
