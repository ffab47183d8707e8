"""PIV-style gridding of particle velocities: averages over a regular grid of square windows.

This mimics what a PIV system reports (one vector per interrogation window) so
that simulated and measured velocity fields can be compared window by window.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ..outputs.files import atomic_path
from .data import FLUID

#: The paper's experiment: 15 px interrogation windows on a 512 px camera image.
PIV_WINDOW_PX = 15
PIV_IMAGE_PX = 512


@dataclass(frozen=True)
class PivField:
    """A gridded velocity field; all arrays have shape (ny, nx), row 0 at the lowest y.

    ``x``, ``y``: window centres (m); ``u``, ``v``: mean velocity (m/s), NaN where
    a window holds no particle; ``count``: particles per window.
    """

    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    count: np.ndarray
    window: float

    @property
    def valid(self) -> np.ndarray:
        """Boolean (ny, nx) mask of windows that hold at least one particle."""
        return self.count > 0


def piv_grid(pos: np.ndarray, vel: np.ndarray, window: float, origin: tuple[float, float],
             shape: tuple[int, int]) -> PivField:
    """Average velocities over square windows; a pure function of its arguments.

    ``pos`` (N,2) m and ``vel`` (N,2) m/s are the particles to average (pass
    fluid particles only). Window (j, i) covers x in [ox + i*window, ox + (i+1)*window)
    and y in [oy + j*window, oy + (j+1)*window), for ``shape`` = (ny, nx) windows
    from ``origin`` = (ox, oy) m. Particles outside the grid, or with a
    non-finite position or velocity, are ignored.
    """
    if window <= 0:
        raise ValueError("window must be positive (m)")
    ny, nx = int(shape[0]), int(shape[1])
    pos = np.asarray(pos, dtype=np.float64).reshape(-1, 2)
    vel = np.asarray(vel, dtype=np.float64).reshape(-1, 2)
    finite = np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)
    pos, vel = pos[finite], vel[finite]
    ix = np.floor((pos[:, 0] - origin[0]) / window).astype(np.int64)
    iy = np.floor((pos[:, 1] - origin[1]) / window).astype(np.int64)
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    cell = iy[inside] * nx + ix[inside]
    count = np.bincount(cell, minlength=nx * ny)
    su = np.bincount(cell, weights=vel[inside, 0], minlength=nx * ny)
    sv = np.bincount(cell, weights=vel[inside, 1], minlength=nx * ny)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(count > 0, su / np.maximum(count, 1), np.nan)
        v = np.where(count > 0, sv / np.maximum(count, 1), np.nan)
    xc = origin[0] + (np.arange(nx) + 0.5) * window
    yc = origin[1] + (np.arange(ny) + 0.5) * window
    x, y = np.meshgrid(xc, yc)
    return PivField(x=x, y=y, u=u.reshape(ny, nx), v=v.reshape(ny, nx),
                    count=count.reshape(ny, nx), window=float(window))


def vorticity(field: PivField) -> np.ndarray:
    """omega = dv/dx - du/dy (1/s) on the window grid, shape (ny, nx): central differences
    between the neighbouring windows (one-sided at the grid's edge and where a neighbour is
    empty); NaN where a window, or both of its neighbours along an axis, hold no particle.
    Exact for a linear velocity field (solid-body rotation gives 2 Omega, a uniform flow 0)."""
    def d(a, axis):
        h = field.window
        fwd = (np.roll(a, -1, axis) - a) / h
        bwd = (a - np.roll(a, 1, axis)) / h
        n = a.shape[axis]
        idx = np.arange(n)
        last = (idx == n - 1).reshape([-1 if k == axis else 1 for k in range(a.ndim)])
        first = (idx == 0).reshape([-1 if k == axis else 1 for k in range(a.ndim)])
        fwd = np.where(last, np.nan, fwd)
        bwd = np.where(first, np.nan, bwd)
        both = np.isfinite(fwd) & np.isfinite(bwd)
        return np.where(both, 0.5 * (fwd + bwd), np.where(np.isfinite(fwd), fwd, bwd))

    return d(field.v, 1) - d(field.u, 0)


def default_window(domain) -> float:
    """Return the default window size (m): 15/512 of the field of view's longer side, as in the paper's PIV."""
    (x0, y0), (x1, y1) = domain
    return PIV_WINDOW_PX / PIV_IMAGE_PX * max(x1 - x0, y1 - y0)


def grid_for_domain(domain, window: float) -> tuple[tuple[float, float], tuple[int, int]]:
    """Return ``(origin, shape)`` of a window grid starting at the domain's lower-left corner and covering it."""
    (x0, y0), (x1, y1) = domain
    nx = max(1, int(np.ceil((x1 - x0) / window - 1e-9)))
    ny = max(1, int(np.ceil((y1 - y0) / window - 1e-9)))
    return (float(x0), float(y0)), (ny, nx)


def piv_from_snapshot(snapshot: Mapping[str, np.ndarray], domain, window: float) -> PivField:
    """Grid the fluid particles (kind 0) of a snapshot over ``domain`` with square windows of ``window`` m."""
    kind = np.asarray(snapshot["kind"])
    fluid = kind == FLUID
    origin, shape = grid_for_domain(domain, window)
    return piv_grid(np.asarray(snapshot["pos"])[fluid], np.asarray(snapshot["vel"])[fluid],
                    window, origin, shape)


def write_piv_field(field: PivField, path: Path, t: float | None = None) -> Path:
    """Write ``field`` atomically to ``path``: ``.npz`` (arrays x, y, u, v, count, window, t) or else csv.

    The csv is plain (readable by numpy.genfromtxt(names=True) or any
    spreadsheet): a header ``x,y,u,v,count`` then one row per window, rows of
    constant y from the bottom; empty windows have u, v = nan and count 0. The
    time ``t`` (s) is stored only in the npz form.
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        if path.suffix == ".npz":
            _write_piv_npz(field, tmp, t)
        else:
            _write_piv_csv(field, tmp)
    return path


def _write_piv_npz(field: PivField, path: Path, t: float | None) -> None:
    """Write ``field`` as an uncompressed npz at ``path``."""
    with open(path, "wb") as fh:
        np.savez(fh, x=field.x, y=field.y, u=field.u, v=field.v, count=field.count,
                 window=field.window, t=np.nan if t is None else float(t))


def _write_piv_csv(field: PivField, path: Path) -> None:
    """Write ``field`` as csv at ``path`` (see ``write_piv_field``)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["x", "y", "u", "v", "count"])
        for x, y, u, v, c in zip(field.x.ravel(), field.y.ravel(), field.u.ravel(),
                                 field.v.ravel(), field.count.ravel()):
            w.writerow([repr(float(x)), repr(float(y)), repr(float(u)), repr(float(v)), int(c)])


def mean_field(fields) -> PivField:
    """The time mean of PIV fields on one grid: per window, the particle-count-weighted mean
    velocity over the fields (so a window holds the mean of every particle that passed
    through it); ``count`` is the total over the fields."""
    fields = list(fields)
    if len(fields) == 1:
        return fields[0]
    count = sum(f.count for f in fields)
    su = sum(np.where(f.valid, f.u * f.count, 0.0) for f in fields)
    sv = sum(np.where(f.valid, f.v * f.count, 0.0) for f in fields)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(count > 0, su / np.maximum(count, 1), np.nan)
        v = np.where(count > 0, sv / np.maximum(count, 1), np.nan)
    f0 = fields[0]
    return PivField(x=f0.x, y=f0.y, u=u, v=v, count=count, window=f0.window)


def streamlines(field: PivField, density: float = 1.0) -> list[np.ndarray]:
    """Streamlines of the window-mean velocity, each an (M, 2) array of points (m).

    matplotlib's ``streamplot`` on the window centres: bilinear interpolation between
    windows (exact for a linear velocity field), adaptive second-order Runge-Kutta along
    the flow direction, a line stops at an empty window (they are masked) or at the grid's
    edge, and ``density`` 1 spaces the lines about 1/30 of the grid apart.  No display is
    used (an Agg figure that is never drawn); the lines depend only on the field."""
    ny, nx = field.u.shape
    if nx < 2 or ny < 2 or not field.valid.any():
        return []
    from matplotlib.figure import Figure  # deferred: only frames with streamlines pay for it

    ax = Figure().add_subplot()
    u = np.ma.masked_invalid(np.where(field.valid, field.u, np.nan))
    v = np.ma.masked_invalid(np.where(field.valid, field.v, np.nan))
    with np.errstate(invalid="ignore", divide="ignore"):  # arrowsize 0: no arrow heads (0 / 0 in their shape)
        sp = ax.streamplot(field.x[0, :], field.y[:, 0], u, v, density=density, arrowsize=0)
    return [np.asarray(seg, dtype=np.float64) for seg in sp.lines.get_segments() if len(seg) > 1]
