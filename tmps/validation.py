"""Martin & Moyce (1952) 2D dam-break data (n^2 = 2) and error metrics against it.

Experiment: a water column of width ``a`` and height ``2a`` (n^2 = 2),
``a = 2.25 in = 0.05715 m``, collapsing along a horizontal floor; back wall at
x = 0.  Martin, J. C. & Moyce, W. J. (1952) Phil. Trans. R. Soc. A 244:312-324,
doi:10.1098/rsta.1952.0006.  The numbers (the paper's Tables 2 and 6, as
transcribed in the Ocellaris project's ``scripts/plot_dam_break.py``) are
shipped in ``tmps/data/``; the files' ``#`` header lines state the provenance.

Nondimensionalisation (as stated in the data files):

* surge front:   ``T = t*sqrt(2 g / a)`` (= n t sqrt(g/a)),  ``Z = x_front / a``,
  x_front measured from the back wall;
* column height: ``tau = t*sqrt(g / a)`` (no factor n),      ``H = h / (2 a)``,
  h = height of the liquid at the back wall x = 0.

Time shift.  The gate in the experiment took a finite time to lift, so the
measured curves lag an instantaneous-release simulation; a small time shift is
commonly applied when comparing.  Here the shift is always in **seconds**
(``time_shift_s``, the same physical delay for both curves, although T and tau
use different time scales) and it *delays the simulation*: experimental time
``t`` is compared with simulated time ``t - time_shift_s``.  Before its first
sample the simulated quantity is taken equal to its first sample (the column
at rest before release), so the simulated series should start at the release,
``t_sim[0] = 0``.  Always report the shift used (see ``best_time_shift``).
"""

from __future__ import annotations

import functools
import re
from importlib import resources

import numpy as np

__all__ = [
    "MARTIN_MOYCE_A",
    "SURGE_FRONT_FILE",
    "COLUMN_HEIGHT_FILE",
    "load_martin_moyce",
    "nondimensionalise_surge",
    "nondimensionalise_height",
    "surge_front_error",
    "column_height_error",
    "best_time_shift",
]

#: Column width a of the Martin & Moyce n^2 = 2 experiment, m (2.25 in).
MARTIN_MOYCE_A = 0.05715

SURGE_FRONT_FILE = "martin_moyce_1952_n2_2_surge_front.csv"
COLUMN_HEIGHT_FILE = "martin_moyce_1952_n2_2_column_height.csv"

# relative slack allowed when checking that the simulation covers the compared
# experimental times (absorbs round-off of a dimensional <-> nondimensional round trip)
_COVER_RTOL = 1e-9


# --------------------------------------------------------------------------
# data loading
# --------------------------------------------------------------------------
def _read_data_file(name: str) -> tuple[list[str], list[str], np.ndarray]:
    """Parse one shipped csv: ('#' comment lines, header column names, (rows, 2) float array)."""
    text = resources.files(__package__ or "tmps").joinpath("data").joinpath(name).read_text(encoding="utf-8")
    comments: list[str] = []
    header = None
    rows: list[list[float]] = []
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if header is None:
                comments.append(s.lstrip("#").strip())
            continue
        if header is None:
            header = [c.strip() for c in s.split(",")]
            continue
        rows.append([float(c) for c in s.split(",")])
    if header is None or len(header) != 2 or not rows or any(len(r) != 2 for r in rows):
        raise ValueError(f"{name}: expected a header line and 2-column numeric rows")
    return comments, header, np.array(rows, dtype=np.float64)


def _stated_a(comments: list[str], name: str) -> float:
    """The column width stated in the comments as '(0.05715 m)', m."""
    for c in comments:
        m = re.search(r"\(\s*([0-9]*\.?[0-9]+)\s*m\s*\)", c)
        if m:
            return float(m.group(1))
    raise ValueError(f"{name}: no column width '(<a> m)' stated in the comment lines")


def load_martin_moyce() -> dict[str, object]:
    """Load the Martin & Moyce (1952) n^2 = 2 data shipped with the package.

    The dict holds ``"T"``, ``"Z"``: (15,) float arrays of the surge front,
    T = t*sqrt(2g/a) and Z = x_front/a (dimensionless), increasing in T;
    ``"tau"``, ``"H"``: (17,) float arrays of the residual column height at
    the back wall, tau = t*sqrt(g/a) and H = h/(2a) (dimensionless),
    increasing in tau; ``"a"``: the column width stated in the files (m,
    0.05715); ``"n2"``: the height/width ratio squared (2.0);
    ``"surge_columns"``, ``"height_columns"``: the header names as in the
    files; ``"surge_comments"``, ``"height_comments"``: the '#' provenance
    lines.  Fresh arrays are returned on every call (safe to modify).
    """
    (s_com, s_head, s), (h_com, h_head, h), a = _parsed()
    return {
        "T": s[:, 0].copy(),
        "Z": s[:, 1].copy(),
        "tau": h[:, 0].copy(),
        "H": h[:, 1].copy(),
        "a": a,
        "n2": 2.0,
        "surge_columns": list(s_head),
        "height_columns": list(h_head),
        "surge_comments": list(s_com),
        "height_comments": list(h_com),
    }


@functools.lru_cache(maxsize=1)
def _parsed():
    """Parse both files once; arrays are made read-only (callers get copies)."""
    surge = _read_data_file(SURGE_FRONT_FILE)
    height = _read_data_file(COLUMN_HEIGHT_FILE)
    a_s, a_h = _stated_a(surge[0], SURGE_FRONT_FILE), _stated_a(height[0], COLUMN_HEIGHT_FILE)
    if a_s != a_h:
        raise ValueError(f"data files disagree on a: {a_s} m vs {a_h} m")
    for _, _, arr in (surge, height):
        arr.setflags(write=False)
    return surge, height, a_s


def _exp_surge() -> tuple[np.ndarray, np.ndarray]:
    s = _parsed()[0][2]
    return s[:, 0], s[:, 1]


def _exp_height() -> tuple[np.ndarray, np.ndarray]:
    h = _parsed()[1][2]
    return h[:, 0], h[:, 1]


# --------------------------------------------------------------------------
# nondimensionalisation
# --------------------------------------------------------------------------
def nondimensionalise_surge(t, x_front, a: float, g: float) -> tuple[np.ndarray, np.ndarray]:
    """Surge-front scaling of Martin & Moyce for an n^2 = 2 column.

    Returns the float arrays (T, Z), T = t*sqrt(2 g / a) and Z = x_front / a
    (dimensionless), of t (array-like, s since the release) and x_front
    (array-like, m: the leading edge measured from the back wall, not from the
    domain origin if those differ); a is the initial column width (m), g the
    magnitude of gravity (m/s^2).
    """
    t = np.asarray(t, dtype=np.float64)
    x_front = np.asarray(x_front, dtype=np.float64)
    return t * np.sqrt(2.0 * g / a), x_front / a


def nondimensionalise_height(t, h, a: float, g: float) -> tuple[np.ndarray, np.ndarray]:
    """Residual-column-height scaling of Martin & Moyce for an n^2 = 2 column.

    Returns the float arrays (tau, H), tau = t*sqrt(g / a) and H = h / (2 a)
    (dimensionless), of t (array-like, s since the release) and h (array-like,
    m: the height of the liquid at the back wall x = 0 above the floor); a is
    the initial column width (m; the initial height is 2a), g the magnitude of
    gravity (m/s^2).
    """
    t = np.asarray(t, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    return t * np.sqrt(g / a), h / (2.0 * a)


# --------------------------------------------------------------------------
# error metrics
# --------------------------------------------------------------------------
def _sim_series(t_sim, y_sim, what: str) -> tuple[np.ndarray, np.ndarray]:
    """t_sim and y_sim as float arrays; ValueError unless 1-D, of equal length >= 2, finite, t_sim strictly increasing."""
    t_sim = np.asarray(t_sim, dtype=np.float64)
    y_sim = np.asarray(y_sim, dtype=np.float64)
    if t_sim.ndim != 1 or t_sim.shape != y_sim.shape or t_sim.size < 2:
        raise ValueError(f"t_sim and {what} must be 1-D of equal length >= 2, got {t_sim.shape}, {y_sim.shape}")
    if not (np.all(np.isfinite(t_sim)) and np.all(np.isfinite(y_sim))):
        raise ValueError(f"t_sim and {what} must be finite")
    if not np.all(np.diff(t_sim) > 0):
        raise ValueError("t_sim must be strictly increasing")
    return t_sim, y_sim


def _mean_relative_error(x_exp, y_exp, x_sim, y_sim, x_max: float, label: str) -> float:
    """mean |y_sim(x_exp) - y_exp| / y_exp over experimental points with x_exp <= x_max."""
    sel = x_exp <= x_max
    if not np.any(sel):
        raise ValueError(f"no experimental points with {label} <= {x_max}")
    xe, ye = x_exp[sel], y_exp[sel]
    if xe[-1] > x_sim[-1] * (1.0 + _COVER_RTOL) + _COVER_RTOL:
        raise ValueError(
            f"simulation ends at {label} = {x_sim[-1]:.4g}, before the experimental point at "
            f"{label} = {xe[-1]:.4g}: run longer or lower the {label} limit"
        )
    ys = np.interp(xe, x_sim, y_sim)
    return float(np.mean(np.abs(ys - ye) / ye))


def surge_front_error(t_sim, x_front_sim, a: float, g: float, T_max: float = 3.0,
                      time_shift_s: float = 0.0) -> float:
    """Mean relative error of a simulated surge front against Martin & Moyce (1952).

    ``mean_i |Z_sim(T_i) - Z_i| / Z_i`` over the experimental points with
    ``T_i <= T_max``, where ``Z_sim`` is the simulated curve, delayed by
    ``time_shift_s``, linearly interpolated (``np.interp``) at the experimental
    T_i; dimensionless (0.1 = 10 %).

    t_sim (M,) are the simulation times (s), strictly increasing from the
    release (0); x_front_sim (M,) the front position from the back wall (m);
    a the column width of the simulation (m; the comparison is in scaled
    units, so a need not equal 0.05715 m); g in m/s^2.  T_max
    (dimensionless) is the last experimental T compared: the default 3.0
    keeps the front before x = 4a (the usual tank length in MPS/SPH set-ups).
    time_shift_s (s) delays the simulation: ``t_sim + time_shift_s`` is
    compared with experimental time (see the module docstring).

    Raises ``ValueError`` if the (shifted) simulation ends before the last compared
    experimental point, or on malformed input.
    """
    t_sim, x_sim = _sim_series(t_sim, x_front_sim, "x_front_sim")
    T_sim, Z_sim = nondimensionalise_surge(t_sim + time_shift_s, x_sim, a, g)
    T_exp, Z_exp = _exp_surge()
    return _mean_relative_error(T_exp, Z_exp, T_sim, Z_sim, T_max, "T")


def column_height_error(t_sim, h_sim, a: float, g: float, tau_max: float = 3.0,
                        time_shift_s: float = 0.0) -> float:
    """Mean relative error of a simulated residual column height against Martin & Moyce (1952).

    ``mean_i |H_sim(tau_i) - H_i| / H_i`` over the experimental points with
    ``tau_i <= tau_max``, ``H_sim`` = simulated curve delayed by ``time_shift_s``
    and linearly interpolated at tau_i; dimensionless.

    t_sim (M,) are the simulation times (s), strictly increasing from the
    release (0); h_sim (M,) the liquid height at the back wall x = 0 (m); a
    the column width of the simulation (m); g in m/s^2.  tau_max
    (dimensionless) is the last experimental tau compared: the default 3.0
    (the compared points have H >= 0.33) avoids the late tail where H -> 0
    makes relative errors blow up; lower it if a wave reflected from the far
    wall returns to x = 0 earlier.  time_shift_s (s) delays the simulation, as
    in ``surge_front_error``.

    Raises ``ValueError`` if the (shifted) simulation ends before the last compared
    experimental point, or on malformed input.
    """
    t_sim, h_sim = _sim_series(t_sim, h_sim, "h_sim")
    tau_sim, H_sim = nondimensionalise_height(t_sim + time_shift_s, h_sim, a, g)
    tau_exp, H_exp = _exp_height()
    return _mean_relative_error(tau_exp, H_exp, tau_sim, H_sim, tau_max, "tau")


def best_time_shift(t_sim, x_front_sim, a: float, g: float, T_max: float = 3.0,
                    max_shift_s: float = 0.05, n_grid: int = 201,
                    xtol_s: float = 1e-7) -> tuple[float, float]:
    """Time shift in [0, max_shift_s] (s) minimising ``surge_front_error``.

    Returns (shift_s, error): the delay (s) and the surge-front error
    (dimensionless) at it.

    The experiment's gate took a finite time to lift, so an instantaneous-release
    simulation runs ahead of the measurements; a small delay of the simulation is
    commonly applied before comparing.  The caller must report the shift used.

    Shifts for which the delayed simulation would still end before the last
    compared experimental point are excluded (the search starts at the smallest
    shift that covers it; ``ValueError`` if that exceeds ``max_shift_s``).

    Method: evaluate the error on ``n_grid`` equally spaced shifts in
    ``[s_min, max_shift_s]``, then refine by golden-section search between the
    neighbours of the best grid point until the bracket is below ``xtol_s``.
    This finds the global minimum provided no deeper minimum is narrower than the
    grid spacing (0.25 ms for the defaults).

    t_sim, x_front_sim, a, g and T_max are as in ``surge_front_error`` (s, m,
    m, m/s^2, dimensionless); max_shift_s (s) bounds the searched delay
    (default 0.05 s, about 0.93 in T units for a = 0.05715 m); n_grid is the
    number of grid shifts (at least 3); xtol_s (s) the final bracket width of
    the refinement.  ``ValueError`` also for max_shift_s < 0 or n_grid < 3.
    """
    if not max_shift_s >= 0.0:
        raise ValueError("max_shift_s must be >= 0")
    if n_grid < 3:
        raise ValueError("n_grid must be >= 3")
    t_sim, x_sim = _sim_series(t_sim, x_front_sim, "x_front_sim")

    def err(s: float) -> float:
        return surge_front_error(t_sim, x_sim, a, g, T_max=T_max, time_shift_s=s)

    # Shifts too small for the delayed simulation to reach the last compared
    # experimental point are excluded: search [s_min, max_shift_s].
    T_exp, _ = _exp_surge()
    T_needed = T_exp[T_exp <= T_max]
    if T_needed.size == 0:
        raise ValueError(f"no experimental points with T <= {T_max}")
    s_min = max(0.0, float(T_needed[-1] / np.sqrt(2.0 * g / a) - t_sim[-1]))
    if s_min > max_shift_s:
        raise ValueError(
            f"simulation ends {s_min:.4g} s before the last compared experimental time; "
            f"no shift in [0, {max_shift_s}] s covers it: run longer or lower T_max"
        )
    if max_shift_s == s_min:
        return s_min, err(s_min)
    grid = np.linspace(s_min, max_shift_s, n_grid)
    errs = np.array([err(s) for s in grid])
    k = int(np.argmin(errs))
    best_s, best_e = float(grid[k]), float(errs[k])

    lo, hi = float(grid[max(k - 1, 0)]), float(grid[min(k + 1, n_grid - 1)])
    invphi = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - invphi * (hi - lo), lo + invphi * (hi - lo)
    ec, ed = err(c), err(d)
    while hi - lo > xtol_s:
        if ec <= ed:
            hi, d, ed = d, c, ec
            c = hi - invphi * (hi - lo)
            ec = err(c)
        else:
            lo, c, ec = c, d, ed
            d = lo + invphi * (hi - lo)
            ed = err(d)
    for s in (lo, hi, 0.5 * (lo + hi)):
        e = err(s)
        if e < best_e:
            best_s, best_e = s, e
    return best_s, best_e
