"""The fields a frame draws from a snapshot, each computed once per snapshot and kept by the
object that draws it (not by the module):

- particles: the coverage-aware disc radii of the fluid (``cover_radii``; kept by a
  ``CoverCache``, which a pressure and a velocity renderer of one snapshot may share);
- smooth: the particles' values interpolated to pixels (``FrameFields.pixel_sample``; ``smooth``);
- PIV and vorticity: the window-mean velocity field and its vorticity (``FrameFields.vorticity_grid``,
  ``mean_vorticity``; ``piv``), which arrows, streamlines and vorticity frames share.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from . import smooth
from .data import FLUID, Domain
from .layout import FrameLayout
from .piv import PivField, grid_for_domain, mean_field, piv_from_snapshot, vorticity
from .scales import speed_of

COVER_FACTOR = 0.7  # of the third-nearest distance; l0 / sqrt(3) = 0.577 l0 covers the perfect lattice


def cover_radii(pos: np.ndarray, l0: float) -> np.ndarray:
    """Drawn radius (m) of each fluid particle so that a disordered lattice leaves no gaps:
    COVER_FACTOR (0.7) times the distance to the third-nearest particle of any kind (a wall
    particle counts: the gap between fluid and wall closes too), between the true
    radius l0 / 2 and 0.9 l0; the true radius for a particle whose nearest neighbour is
    beyond 1.5 l0 (a splash).  Discs of radius l0 / sqrt(3) just cover the perfect
    triangular lattice; a disordered one needs more where its particles spread apart, and
    the third-nearest distance measures that locally.  A surface particle has at least three
    neighbours at about l0, so the surface moves out by about 0.2 l0: sharp to within one
    particle.  Measured on the default pipe run (l0 = 1.38 mm, 426 x 600 px frames), the
    share of background pixels inside the tank water: 0.0-0.1 % at 0, 0.3, 0.4 and 1 s,
    against 9.4-13.9 % with true-size discs (0.9-1.1 % with the factor 0.62)."""
    from scipy.spatial import cKDTree

    out = np.full(len(pos), 0.5 * l0)
    ok = np.isfinite(pos).all(axis=1)  # a blown-up particle keeps the true size (it is not drawn)
    k = min(4, int(ok.sum()))
    if k < 2:
        return out
    d, _ = cKDTree(pos[ok]).query(pos[ok], k=k)
    r = np.clip(COVER_FACTOR * d[:, k - 1], 0.5 * l0, 0.9 * l0)
    out[ok] = np.where(d[:, 1] > 1.5 * l0, 0.5 * l0, r)
    return out


class CoverCache:
    """``cover_radii`` of the last snapshot asked for, so a snapshot's other frame kinds reuse it."""

    def __init__(self):
        self._last = None  # (key, pos, radii) of the last call

    def radii(self, pos: np.ndarray, l0: float) -> np.ndarray:
        """``cover_radii(pos, l0)``, computed once for the same ``pos`` array."""
        key = (id(pos), pos.shape, float(l0))
        if self._last is not None and self._last[0] == key and self._last[1] is pos:
            return self._last[2]  # the same snapshot's other frame kind (the cache holds pos, so its id is not reused)
        out = cover_radii(pos, l0)
        self._last = (key, pos, out)
        return out


class FrameFields:
    """The per-snapshot fields of one renderer's frames (one kind, one domain, one layout), with
    their caches: the vorticity of the last snapshot and of the last time mean, the pixel samples
    of the last few snapshots, and (shared or own) the fluid's cover radii."""

    def __init__(self, domain: Domain, l0: float, what: str, layout: FrameLayout, window: float,
                 cover: bool, disc_scale: float, arrows: str, cover_cache: CoverCache | None = None):
        self.domain, self.l0, self.what, self.layout, self.window = domain, l0, what, layout, window
        self.cover, self.disc_scale, self.arrows = cover, disc_scale, arrows
        self.covers = cover_cache if cover_cache is not None else CoverCache()
        self._vort = None  # (the snapshot's pos, omega, PivField) of the last snapshot
        self._mean = None  # (the snapshots' pos arrays, omega, mean PivField) of the last time mean
        self._pixels: dict[int, tuple] = {}  # id(pos) -> (pos, pixel values, mask): smooth samples, newest last

    def vorticity_grid(self, snapshot: Mapping[str, np.ndarray]):
        """(omega (ny, nx) in 1/s, the PivField) of the snapshot on this renderer's window grid
        (``piv.vorticity``), computed once per snapshot."""
        if self._vort is None or self._vort[0] is not snapshot["pos"]:  # holding pos keeps its identity unique
            f = piv_from_snapshot(snapshot, self.domain, self.window)
            self._vort = (snapshot["pos"], vorticity(f), f)
        return self._vort[1], self._vort[2]

    def mean_vorticity(self, snapshots) -> tuple[np.ndarray, PivField]:
        """(omega (ny, nx) 1/s, PivField) of one snapshot, or of a time mean: the mean of the
        snapshots' vorticity grids (each window over the snapshots where it holds fluid) and
        the count-weighted mean PIV field (``piv.mean_field``)."""
        if len(snapshots) == 1:
            return self.vorticity_grid(snapshots[0])
        key = [s["pos"] for s in snapshots]  # the last mean is kept: range, fluid and streamlines share it
        if self._mean is None or len(self._mean[0]) != len(key) or any(a is not b for a, b in zip(self._mean[0], key)):
            fields = [piv_from_snapshot(s, self.domain, self.window) for s in snapshots]
            grids = np.stack([vorticity(f) for f in fields])
            n = np.isfinite(grids).sum(axis=0)
            omega = np.where(n > 0, np.nansum(grids, axis=0) / np.maximum(n, 1), np.nan)
            self._mean = (key, omega, mean_field(fields))
        return self._mean[1], self._mean[2]

    def piv_field(self, snapshot: Mapping[str, np.ndarray], over=None) -> PivField:
        """The PIV field of ``snapshot``, or the mean field over the snapshots ``over`` (both kept
        by ``mean_vorticity``, so arrows, streamlines and vorticity bin the particles once)."""
        return self.mean_vorticity(over if over and len(over) > 1 else [snapshot])[1]

    def window_of(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
        """(iy, ix, ny, nx): the PIV window of each point (m) on this renderer's grid."""
        origin, (ny, nx) = grid_for_domain(self.domain, self.window)
        ix = np.floor((pos[:, 0] - origin[0]) / self.window).astype(np.int64)
        iy = np.floor((pos[:, 1] - origin[1]) / self.window).astype(np.int64)
        return iy, ix, ny, nx

    def fluid_values(self, snapshot, sel) -> np.ndarray:
        """The value each selected particle's disc shows: p (Pa), |u| (m/s) or its PIV window's vorticity (1/s)."""
        if self.what == "pressure":
            return np.asarray(snapshot["p"])[sel]
        if self.what == "vorticity":  # each particle shows the vorticity of its PIV window
            w = self.vorticity_grid(snapshot)[0]
            iy, ix, ny, nx = self.window_of(np.asarray(snapshot["pos"], dtype=np.float64)[sel])
            return np.nan_to_num(w[np.clip(iy, 0, ny - 1), np.clip(ix, 0, nx - 1)], nan=0.0)
        return speed_of(snapshot)[sel]

    def fluid_radii(self, snapshot: Mapping[str, np.ndarray]) -> np.ndarray:
        """Drawn radius (m) of every particle's fluid disc: ``cover_radii`` (or l0 / 2 with
        ``cover`` off), times ``disc_scale``."""
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        r = self.covers.radii(pos, self.l0) if self.cover and len(pos) > 4 else np.full(len(pos), 0.5 * self.l0)
        return r * self.disc_scale

    def pixel_sample(self, snapshot: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """One snapshot on the pixels of the particle area (``smooth``): (values (h, w, k),
        fluid mask (h, w)).  Values: Shepard-interpolated pressure (Pa, k = 1) or velocity
        (m/s, k = 2) of the fluid particles; none (k = 0) for vorticity, which comes from its
        window grid.  The mask: the fluid discs' outline, its gaps filled (``smooth.FILL_FRACTION``).
        A few are cached (time means reuse them)."""
        key = id(snapshot["pos"])
        hit = self._pixels.get(key)
        if hit is not None and hit[0] is snapshot["pos"]:
            return hit[1], hit[2]
        view, clip = self.layout.view, self.layout.view.clip
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        sel = np.asarray(snapshot["kind"]) == FLUID
        cols, rows = view.to_pixel(pos[sel])
        mask = smooth.coverage_mask(cols, rows, self.fluid_radii(snapshot)[sel] * view.scale, clip)
        if self.what == "pressure":
            values = np.asarray(snapshot["p"], dtype=np.float64)[sel][:, None]
        elif self.what == "velocity":
            values = np.asarray(snapshot["vel"], dtype=np.float64)[sel]
        else:
            values = np.zeros((int(sel.sum()), 0))
        radius_px = smooth.support_px(self.l0, view)
        pix, wsum = smooth.shepard(cols, rows, values, radius_px, clip)
        mask |= wsum >= smooth.FILL_FRACTION * smooth.interior_kernel_sum(radius_px, self.l0 * view.scale)
        pix = pix.astype(np.float32)
        if len(self._pixels) >= 24:
            self._pixels.pop(next(iter(self._pixels)))
        self._pixels[key] = (snapshot["pos"], pix, mask)
        return pix, mask

    def smooth_image(self, snapshots) -> tuple[np.ndarray, np.ndarray]:
        """(value (h, w), mask (h, w)) on the particle area's pixels: the smooth field of one
        snapshot or the time mean over ``snapshots`` (``smooth.time_mean``): pressure (Pa),
        speed of the interpolated velocity (m/s), or vorticity (1/s, the window grid
        interpolated bilinearly)."""
        values, mask = smooth.time_mean([self.pixel_sample(s) for s in snapshots])
        if self.what == "pressure":
            return values[..., 0], mask
        if self.what == "velocity":
            return np.hypot(values[..., 0], values[..., 1]), mask
        omega = self.mean_vorticity(list(snapshots))[0]
        origin, _ = grid_for_domain(self.domain, self.window)
        return smooth.grid_to_pixels(omega, origin, self.window, self.layout.view, self.layout.view.clip), mask

    def arrow_vectors(self, snapshot: Mapping[str, np.ndarray], over=None) -> tuple[np.ndarray, np.ndarray]:
        """Return arrow anchor points (M,2) m and velocities (M,2) m/s: window means ('piv') or one
        particle per window; for a time mean (``over``) always the mean window field."""
        if self.arrows == "piv" or (over and len(over) > 1):
            f = self.piv_field(snapshot, over)
            ok = f.valid
            return np.stack([f.x[ok], f.y[ok]], axis=1), np.stack([f.u[ok], f.v[ok]], axis=1)
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        vel = np.asarray(snapshot["vel"], dtype=np.float64)
        keep = (np.asarray(snapshot["kind"]) == FLUID) & np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)
        pos, vel = pos[keep], vel[keep]
        iy, ix, _, nx = self.window_of(pos)
        _, first = np.unique(iy * (nx + 2) + ix, return_index=True)
        return pos[first], vel[first]
