"""Host-side observables computed from a state dict (numpy arrays, SI units).

The state dict has the snapshot names: ``pos`` (N,2) m, ``vel`` (N,2) m/s,
``p`` (N,) Pa, ``n``, ``kind``, ``surface``.
"""

from __future__ import annotations

import numpy as np

from .geometry import FLUID


def connected_top(y: np.ndarray, y_start: float, gap: float) -> float:
    """Top of the body that reaches up from ``y_start`` without a vertical gap.

    ``y`` are particle heights (m) in a vertical strip.  Walking up from the
    lowest height at or above ``y_start``, the body ends at the first jump
    between consecutive heights larger than ``gap`` (m): particles above it
    (a detached droplet, a splash) do not count.  Returns the top particle's
    height, or nan if the strip holds no particle at or above ``y_start``.
    """
    ys = np.sort(y[y >= y_start])
    if ys.size == 0:
        return float("nan")
    jumps = np.nonzero(np.diff(ys) > gap)[0]
    return float(ys[jumps[0]] if jumps.size else ys[-1])


def strip_surface(state: dict, x0: float, x1: float, y_start: float, gap: float, half_pitch: float) -> float:
    """Free-surface height (m) in the strip x0 < x < x1: the connected top
    (``connected_top``) plus half a lattice row pitch, since a row of particle
    centres at y stands for water up to y + pitch/2."""
    pos, fluid = state["pos"], state["kind"] == FLUID
    sel = fluid & (pos[:, 0] > x0) & (pos[:, 0] < x1)
    top = connected_top(pos[sel, 1], y_start, gap)
    return top + half_pitch if np.isfinite(top) else float("nan")


def strip_surfaces(state: dict, strips, y_start: float, gap: float, half_pitch: float) -> list[float]:
    """``strip_surface`` for many strips [(x0, x1), ...] at once (``SortedFluid.strip_surfaces``)."""
    return SortedFluid(state).strip_surfaces(strips, y_start, gap, half_pitch)


class SortedFluid:
    """The fluid particles of a state dict sorted by x once, for the strip and window queries of a
    series row: each query takes a slice of the sorted order instead of a mask over every particle
    (the pipe's observables at l0 = 2 mm: 0.54 -> 0.36 ms).  A query selects the same particles as the mask
    form (x0 < x < x1: ``searchsorted`` right of x0, left of x1) and sums them in index order, so
    every value is the mask form's to the bit (tests/test_observables.py)."""

    def __init__(self, state: dict):
        self.state = state
        idx = np.flatnonzero(state["kind"] == FLUID)
        self.idx = idx[np.argsort(state["pos"][idx, 0], kind="stable")]  # fluid indices by x
        self.x = state["pos"][self.idx, 0]

    def _slice(self, x0: float, x1: float) -> slice:
        return slice(np.searchsorted(self.x, x0, side="right"), np.searchsorted(self.x, x1, side="left"))

    def strip(self, x0: float, x1: float) -> np.ndarray:
        """Indices (into the state) of the fluid particles with x0 < x < x1, in index order."""
        return np.sort(self.idx[self._slice(x0, x1)])

    def strip_surface(self, x0: float, x1: float, y_start: float, gap: float, half_pitch: float) -> float:
        """``strip_surface`` of the state (m)."""
        top = connected_top(self.state["pos"][self.idx[self._slice(x0, x1)], 1], y_start, gap)
        return top + half_pitch if np.isfinite(top) else float("nan")

    def strip_surfaces(self, strips, y_start: float, gap: float, half_pitch: float) -> list[float]:
        """``strip_surface`` of each strip [(x0, x1), ...] (m)."""
        return [self.strip_surface(x0, x1, y_start, gap, half_pitch) for x0, x1 in strips]

    def probe_pressure(self, point, radius: float) -> float:
        """``probe_pressure`` of the state (Pa): the same weighted mean over the fluid within
        ``radius``, taken from the particles of a strip a little wider than the disc (so round-off
        in x cannot leave one out)."""
        idx = self.strip(point[0] - 1.01 * radius, point[0] + 1.01 * radius)
        return probe_pressure({k: self.state[k][idx] for k in ("pos", "kind", "p")}, point, radius)


def probe_pressure(state: dict, point, radius: float) -> float:
    """Pressure (Pa) at ``point``: mean of fluid-particle pressures within
    ``radius`` (m), weighted by 1 - r^2/radius^2 (a smooth, positive kernel, so
    the value does not jump as particles cross the radius).  nan if no fluid
    particle is that close."""
    pos, fluid = state["pos"], state["kind"] == FLUID
    r2 = np.sum((pos - np.asarray(point)) ** 2, axis=1)
    sel = fluid & (r2 < radius**2)
    if not sel.any():
        return float("nan")
    w = 1.0 - r2[sel] / radius**2
    return float(np.sum(w * state["p"][sel]) / np.sum(w))


def kinetic_energy(state: dict, rho: float, area: float) -> float:
    """Kinetic energy per unit depth (J/m) of the fluid: sum 1/2 rho area |u|^2."""
    fluid = state["kind"] == FLUID
    return float(0.5 * rho * area * np.sum(state["vel"][fluid] ** 2))


def potential_energy(state: dict, rho: float, area: float, gravity) -> float:
    """Potential energy per unit depth (J/m) of the fluid in the gravity field (m/s^2):
    -sum rho area g . x (0 at the origin)."""
    fluid = state["kind"] == FLUID
    return float(-rho * area * np.sum(state["pos"][fluid] @ np.asarray(gravity, dtype=np.float64)))


class PressureProbe:
    """Pressure (Pa) at a fixed point, written to series.csv as ``name``.

    The value is ``probe_pressure``: the mean pressure of fluid particles within
    ``radius`` (m; no default, typically 2.1 l0, the number-density radius),
    weighted by 1 - r^2/radius^2."""

    def __init__(self, name: str, point, radius: float):
        self.name, self.point, self.radius = name, (float(point[0]), float(point[1])), float(radius)

    def __call__(self, state: dict) -> float:
        return probe_pressure(state, self.point, self.radius)


class LevelProbe:
    """Water level (m) along the vertical line x, written to series.csv as ``name``.

    The connected top of the fluid in the strip |x' - x| < half_width,
    from the floor y0 up (``strip_surface``; droplets above a gap of ``gap`` m
    do not count), plus half a row pitch.  nan where the line is dry."""

    def __init__(self, name: str, x: float, half_width: float, y0: float, gap: float, half_pitch: float):
        self.name = name
        self.x, self.half_width, self.y0, self.gap, self.half_pitch = x, half_width, y0, gap, half_pitch

    def __call__(self, state: dict) -> float:
        return strip_surface(state, self.x - self.half_width, self.x + self.half_width, self.y0, self.gap,
                             self.half_pitch)


def first_swings(t: np.ndarray, y: np.ndarray, rest: float) -> dict[str, float]:
    """The first swings of a series ``y(t)`` that starts below ``rest``, rises through it,
    overshoots and oscillates about it (a column in a pipe, a U-tube's level):

    ``first_peak``, ``first_peak_t``: the largest value before the first fall back through ``rest``;
    ``first_period``: twice the time between that fall and the next rise through ``rest`` (the
    series crosses ``rest`` at its fastest, so particle noise hardly moves these times);
    ``second_max``: the largest value after that rise, up to the next fall (or the end).

    Taken on ``y`` smoothed by a running median of 5 samples: a splash that leaves the column's
    top and rejoins it moves the measured top for a sample or two (examples/pipe_width_worksheet.py).
    A figure the series does not reach (it ends first, or a maximum is its last sample, still
    rising) is nan."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    nan = float("nan")
    out = {"first_peak": nan, "first_peak_t": nan, "first_period": nan, "second_max": nan}
    if y.size < 3:
        return out
    ys = np.median(np.lib.stride_tricks.sliding_window_view(np.pad(y, 2, mode="edge"), 5), axis=1)

    def first(cond, start):  # the first index >= start where cond holds, or None
        k = np.nonzero(cond[start:])[0]
        return start + int(k[0]) if k.size else None

    i_above = first(ys > rest, 0)
    if i_above is None:
        return out
    i_down = first(ys < rest, i_above)
    i_peak = i_above + int(np.argmax(ys[i_above:i_down]))
    if i_down is not None or i_peak < ys.size - 1:
        out["first_peak"], out["first_peak_t"] = float(ys[i_peak]), float(t[i_peak])
    if i_down is None:
        return out
    i_up = first(ys > rest, i_down)
    if i_up is None:
        return out
    out["first_period"] = 2.0 * float(t[i_up] - t[i_down])
    i_down2 = first(ys < rest, i_up)
    i_max = i_up + int(np.argmax(ys[i_up:i_down2]))
    if i_down2 is not None or i_max < ys.size - 1:
        out["second_max"] = float(ys[i_max])
    return out
