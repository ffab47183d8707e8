"""The smooth-field view: particle values interpolated to pixels, masked to where fluid is.

Display only: nothing here changes a snapshot or any file a run wrote.

1 mask: a pixel shows fluid where a coverage-aware fluid disc (``fields.cover_radii``)
  covers it, the same outline as the particles view (sharp to within one particle), or
  where the kernel sum is at least FILL_FRACTION of its value deep inside the fluid (so
  the pixel-sized gaps a disordered lattice leaves between discs close; at a free surface
  the sum falls to about half on the outer particle row, so the outline stays the discs').
2 value: Shepard interpolation f(x) = sum_j f_j W(|x - x_j|) / sum_j W(|x - x_j|) over the
  fluid particles j, with the Wendland C2 kernel of support radius R (``SUPPORT_L0`` l0):
  W(q) = (1 - q)^4 (1 + 4 q) for q = r / R < 1, else 0.  The weights are positive and sum
  to one, so f(x) is a mean of values within R of x: exact for a constant, and for a
  linear field off by at most |grad f| R (first order; inside a regular lattice much less,
  since the weighted mean position of the neighbours is close to x).
3 a time mean (``--average``): the mean, over the snapshots in a window, of each pixel's
  value in the snapshots where fluid covers it; a pixel shows fluid where it does in at
  least half of them.

Values are computed on the pixel centres inside the frame's particle area (``View.clip``)
by scattering each particle's kernel over the pixels within R (numpy, no Python loop per
particle): a 426 x 600 frame of 10k particles takes well under 0.1 s.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .raster import Rect, View, splat_discs

#: Kernel support radius in units of l0 (about 12 neighbours on a lattice at spacing l0).
SUPPORT_L0 = 2.5
#: A pixel with at least this fraction of the interior kernel sum shows fluid.
FILL_FRACTION = 0.6
#: Pixels per scatter batch (memory: about 24 bytes each).
_BATCH = 2_000_000


def wendland_c2(q: np.ndarray) -> np.ndarray:
    """Wendland C2 kernel shape (1 - q)^4 (1 + 4 q) for 0 <= q < 1, else 0 (q = r / R)."""
    q = np.asarray(q, dtype=np.float64)
    return np.where(q < 1.0, (1.0 - q) ** 4 * (1.0 + 4.0 * q), 0.0)


def clip_shape(clip: Rect) -> tuple[int, int]:
    """(rows, columns) of the pixel rectangle ``clip`` = (c0, r0, c1, r1)."""
    return max(clip[3] - clip[1], 0), max(clip[2] - clip[0], 0)


def support_px(l0: float, view: View) -> float:
    """Kernel support radius (px): SUPPORT_L0 l0, at least 1.5 px so every covered pixel
    has a particle within reach even when a particle is smaller than a pixel."""
    return max(SUPPORT_L0 * l0 * view.scale, 1.5)


def kernel_sums(cols: np.ndarray, rows: np.ndarray, values: np.ndarray, radius_px: float,
                clip: Rect) -> tuple[np.ndarray, np.ndarray]:
    """Scatter W(|pixel centre - particle| / radius_px) over the pixels of ``clip``.

    ``cols``, ``rows``: particle centres in float pixel coordinates (N,); ``values`` (N, k).
    Returns (wsum (h, w), fsum (h, w, k)): sum_j W_ij and sum_j W_ij f_j per pixel of the
    clip rectangle (row 0 = clip row r0).  Non-finite centres or values are skipped."""
    values = np.asarray(values, dtype=np.float64).reshape(len(cols), -1)
    ok = np.isfinite(cols) & np.isfinite(rows) & np.isfinite(values).all(axis=1)
    cols, rows, values = np.asarray(cols)[ok], np.asarray(rows)[ok], values[ok]
    c0, r0, c1, r1 = clip
    h, w = clip_shape(clip)
    k = values.shape[1]
    wsum = np.zeros(h * w)
    fsum = np.zeros((h * w, k))
    if h == 0 or w == 0 or len(cols) == 0:
        return wsum.reshape(h, w), fsum.reshape(h, w, k)
    ci = np.floor(cols).astype(np.int64)
    ri = np.floor(rows).astype(np.int64)
    fx, fy = cols - ci, rows - ri  # particle offset inside its pixel, 0..1
    reach = int(math.ceil(radius_px))
    inv = 1.0 / radius_px
    idx_parts: list[np.ndarray] = []  # pixel index, weight and particle of each (pixel, particle) pair
    w_parts: list[np.ndarray] = []
    src_parts: list[np.ndarray] = []
    n_held = 0

    def flush():
        if not idx_parts:
            return
        idx, wt, src = np.concatenate(idx_parts), np.concatenate(w_parts), np.concatenate(src_parts)
        wsum[:] += np.bincount(idx, weights=wt, minlength=h * w)
        for j in range(k):
            fsum[:, j] += np.bincount(idx, weights=wt * values[src, j], minlength=h * w)
        for parts in (idx_parts, w_parts, src_parts):
            parts.clear()

    everyone = np.arange(len(cols))
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            if max(abs(dx) - 1, 0) ** 2 + max(abs(dy) - 1, 0) ** 2 > radius_px ** 2:
                continue  # no pixel centre at this offset can be within reach
            pc, pr = ci + dx - c0, ri + dy - r0
            q = np.hypot(dx + 0.5 - fx, dy + 0.5 - fy) * inv
            m = (q < 1.0) & (pc >= 0) & (pc < w) & (pr >= 0) & (pr < h)
            if not m.any():
                continue
            idx_parts.append(pr[m] * w + pc[m])
            w_parts.append(wendland_c2(q[m]))
            src_parts.append(everyone[m])
            n_held += int(m.sum())
            if n_held > _BATCH:
                flush()
                n_held = 0
    flush()
    return wsum.reshape(h, w), fsum.reshape(h, w, k)


def shepard(cols: np.ndarray, rows: np.ndarray, values: np.ndarray, radius_px: float,
            clip: Rect) -> tuple[np.ndarray, np.ndarray]:
    """Shepard-normalised kernel interpolation of ``values`` (N, k) to the pixels of ``clip``:
    ((h, w, k) values, NaN where no particle is within ``radius_px``; (h, w) kernel sums)."""
    wsum, fsum = kernel_sums(cols, rows, values, radius_px, clip)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(wsum[..., None] > 0, fsum / wsum[..., None], np.nan), wsum


def interior_kernel_sum(radius_px: float, spacing_px: float) -> float:
    """sum_j W_ij deep inside a fluid of one particle per spacing_px^2 (a square lattice):
    the integral of W over its disc over the area per particle, pi R^2 / (7 spacing^2)
    (int_0^1 (1 - q)^4 (1 + 4 q) 2 pi q dq = pi / 7).  A staggered lattice is 15 % denser."""
    return math.pi * radius_px ** 2 / (7.0 * spacing_px ** 2)


def coverage_mask(cols: np.ndarray, rows: np.ndarray, radii_px: np.ndarray, clip: Rect,
                  bin_px: float = 0.25) -> np.ndarray:
    """(h, w) bool: pixels of ``clip`` whose centre lies in a disc of radius ``radii_px``
    (per particle) around a centre (``cols``, ``rows``, float pixel coordinates), or that
    hold a centre.  Radii are rounded up to a multiple of ``bin_px`` (one splat pass per
    multiple; never smaller, so no pixel a disc covers is lost)."""
    h, w = clip_shape(clip)
    c0, r0 = clip[0], clip[1]
    canvas = np.zeros((h, w, 3), np.uint8)
    radii_px = np.broadcast_to(np.asarray(radii_px, dtype=np.float64), np.shape(cols))
    levels = np.ceil(radii_px / bin_px - 1e-9) * bin_px
    for rad in np.unique(levels):
        m = levels == rad
        splat_discs(canvas, np.asarray(cols)[m] - c0, np.asarray(rows)[m] - r0, float(rad),
                    np.array((1, 1, 1), np.uint8), (0, 0, w, h))
    return canvas[..., 0] > 0


def grid_to_pixels(grid: np.ndarray, origin: tuple[float, float], window: float, view: View,
                   clip: Rect) -> np.ndarray:
    """Bilinear interpolation of a window grid (ny, nx; values at the window centres, row 0
    at the lowest y, NaN = empty) to the pixel centres of ``clip``: (h, w).  Empty windows
    are left out of the weights (so a pixel next to one takes its other neighbours' value);
    NaN where all four neighbours are empty or the pixel lies beyond the grid's centres by
    more than half a window."""
    h, w = clip_shape(clip)
    c0, r0 = clip[0], clip[1]
    cols = c0 + np.arange(w) + 0.5
    rows = r0 + np.arange(h) + 0.5
    x = view.xmin + (cols - view.ox) / view.scale
    y = view.ymax - (rows - view.oy) / view.scale
    ny, nx = grid.shape
    gx = (x - origin[0]) / window - 0.5  # window index coordinate of each pixel centre
    gy = (y - origin[1]) / window - 0.5
    ix0 = np.clip(np.floor(gx).astype(np.int64), -1, nx - 1)
    iy0 = np.clip(np.floor(gy).astype(np.int64), -1, ny - 1)
    tx, ty = gx - ix0, gy - iy0
    out_num = np.zeros((h, w))
    out_den = np.zeros((h, w))
    for ox, wx in ((0, 1.0 - tx), (1, tx)):
        ix = ix0 + ox
        okx = (ix >= 0) & (ix < nx)
        for oy, wy in ((0, 1.0 - ty), (1, ty)):
            iy = iy0 + oy
            oky = (iy >= 0) & (iy < ny)
            vals = grid[np.clip(iy, 0, ny - 1)][:, np.clip(ix, 0, nx - 1)]
            wt = np.outer(np.where(oky, wy, 0.0), np.where(okx, wx, 0.0))
            good = np.isfinite(vals) & (wt > 0)
            out_num += np.where(good, wt * np.nan_to_num(vals), 0.0)
            out_den += np.where(good, wt, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(out_den > 0, out_num / out_den, np.nan)


def time_mean(samples: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Mean of per-snapshot pixel fields: ``samples`` = [(values (h, w, k), mask (h, w)), ...].

    Returns (mean (h, w, k), mask (h, w)): each pixel's mean over the snapshots whose mask
    holds it, shown where at least half of them do.  One sample returns itself."""
    if not samples:
        raise ValueError("a time mean needs at least one snapshot")
    if len(samples) == 1:
        return samples[0]
    total = np.zeros_like(samples[0][0], dtype=np.float64)
    count = np.zeros(samples[0][1].shape, dtype=np.int64)
    for values, mask in samples:
        good = mask & np.isfinite(values).all(axis=-1)
        total += np.where(good[..., None], np.nan_to_num(values), 0.0)
        count += good
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count[..., None] > 0, total / np.maximum(count, 1)[..., None], np.nan)
    return mean, 2 * count >= len(samples)


def centred_window(times: np.ndarray, t: float, seconds: float) -> list[int]:
    """Indices of ``times`` (s) within ``seconds`` / 2 of ``t`` (a window centred on t; near
    the run's start or end it holds fewer snapshots), always including the nearest one."""
    times = np.asarray(times, dtype=np.float64)
    half = 0.5 * float(seconds) * (1 + 1e-9)
    idx = [int(i) for i in np.flatnonzero(np.abs(times - t) <= half)]
    nearest = int(np.argmin(np.abs(times - t)))
    return sorted(set(idx) | {nearest})
