"""U-tube manometer (and communicating vessels): a column released from a level difference swings between the legs.

What is simulated: a U-shaped channel of width w (two vertical legs whose
centrelines are `span` apart, joined at the bottom by a horizontal section
of the same width), cut out of a solid block with the new geometry
(``Box`` unions subtracted from a block).  Water fills it to a rest level
`level` above the channel floor, the left leg `offset` higher and the right
leg `offset` lower, at rest, at t = 0.

What to expect: the column swings back and forth, the level difference
changing sign every half period, with the textbook period of a liquid column
of length L in a U-tube,
    T = 2 pi sqrt(L / (2 g))             (rigid column, no friction)
with L the length of the liquid along the channel's centreline (both legs
from the bottom section's centreline to the rest level, plus `span`): the
scene's prediction ``u_tube_period_s``, 0.581 s at the defaults.  The swing
decays; the laminar Stokes-layer estimate of the decay rate,
gamma = sqrt(nu omega / 2) / w (two walls, each with a shear layer of
thickness sqrt(2 nu / omega)), is ``stokes_decay_rate_1_s`` (0.19 1/s at the
defaults); the particle model damps harder (docs/validation.md, "Classroom experiments").

Communicating vessels (``--preset vessels``: the right leg 36 mm wide):
the levels equalise at the height that conserves the volume above the
bottom section, ``final_level_m``.

Run (how long: docs/performance.md, "Run times"):
    tmps run scenes/u_tube.py
    tmps run scenes/u_tube.py --set offset=0.02 --set width=0.016
"""

import math

import numpy as np

from tmps import geometry as geo
from tmps import observables as obs
from tmps.params import Param, common
from tmps.scene import GeometryError, layout_for, make_scene

NAME = "u_tube"

# -- Parameters ---------------------------------------------------------------
PARAMETERS = {
    # the soft scheme (tmps/schemes.py: the sum gradient on a bounded pair factor, a 20 Pa
    # regulariser, Neumann walls): at 1 mm the column swings at 0.984 times the textbook period
    # and decays at 0.56 1/s, where the smooth weight damped at 1.86 1/s and the classic re/r - 1
    # stops it after half a swing (benchmarks/results/scheme/targets_soft.md); the vessels presets
    # keep the smooth scheme, which settles them within 0.4 mm of volume conservation
    **common(t_end=1.5, l0=1.0e-3, snapshot_every=0.01, series_every=2.0e-3, scheme="soft"),
    "width": Param(0.012, "m", "channel width w (the left leg and the bottom section)", (0.002, 1.0)),
    "width_right": Param(0.0, "m", "width of the right leg; 0 = width (a U-tube); wider: communicating vessels",
                         (0.0, 1.0)),
    "span": Param(0.060, "m", "distance between the two legs' centrelines", (0.005, 5.0)),
    "leg_height": Param(0.120, "m", "height of the legs above the channel floor", (0.01, 5.0)),
    "level": Param(0.060, "m", "rest level above the channel floor", (0.005, 5.0)),
    "offset": Param(0.015, "m", "the left leg starts this much above the rest level, the right this much below",
                    (0.0, 1.0)),
}
PRESETS = {
    "ci": {"l0": 2.0e-3, "width": 0.016, "t_end": 0.8},
    # communicating vessels: a narrow and a wide leg settle to the level volume conservation gives
    "vessels": {"width_right": 0.036, "span": 0.08, "t_end": 3.0, "scheme": "smooth"},
    "vessels_ci": {"l0": 2.0e-3, "width": 0.016, "width_right": 0.040, "span": 0.09, "t_end": 2.0,
                   "scheme": "smooth"},
}


def build(p):
    # -- Geometry -------------------------------------------------------------
    w, span = p.width, p.span
    w_r = p.width_right if p.width_right > 0 else w
    if span < (w + w_r) / 2 + 4 * p.l0:
        raise GeometryError(f"span = {span} m must exceed the width w = {w} m by 4 l0: the legs would touch")
    if not (w < p.level - p.offset and p.level + p.offset < p.leg_height - 2 * p.l0):
        raise GeometryError(f"level -+ offset = {p.level - p.offset:g} .. {p.level + p.offset:g} m must lie "
                            f"between the bottom section (w = {w} m) and the top of the legs ({p.leg_height} m)")
    if w < 4 * p.l0:
        raise GeometryError(f"width = {w} m holds fewer than 4 particles across at l0 = {p.l0} m")
    lay = layout_for(p)
    T = lay.wall_thickness
    x_left, x_right = 0.0, span  # leg centrelines
    left = geo.Box(x_left - w / 2, 0.0, x_left + w / 2, p.leg_height)
    right = geo.Box(x_right - w_r / 2, 0.0, x_right + w_r / 2, p.leg_height)
    bottom = geo.Box(x_left - w / 2, 0.0, x_right + w_r / 2, w)
    channel = left | right | bottom
    block = geo.Box(x_left - w / 2 - T, -T, x_right + w_r / 2 + T, p.leg_height)
    lay.solid.append(block - channel)
    lay.open.append(channel)
    # the legs filled to level + offset (left) and level - offset (right); the bottom full
    lay.fluid += [bottom, geo.Box(left.x0, w, left.x1, p.level + p.offset),
                  geo.Box(right.x0, w, right.x1, p.level - p.offset)]
    particles = lay.build()
    domain = geo.Box(block.x0, block.y0, block.x1, p.leg_height + 0.5 * p.level)

    # -- Physics: the rigid-column period and the laminar decay ----------------
    h = geo.row_pitch(p.lattice, p.l0)
    L = 2 * (p.level - w / 2) + span  # liquid length along the centreline (m)
    omega = math.sqrt(2 * p.g / L)
    predictions = {"u_tube_column_length_m": L, "u_tube_period_s": 2 * math.pi / omega,
                   "stokes_decay_rate_1_s": math.sqrt(p.nu * omega / 2) / w}
    # volume conservation: the water above the bottom section (its particles times the area
    # each stands for, so the lattice's own filling counts) spreads over both legs at one level
    fluid_y = particles.pos[particles.kind == geo.FLUID, 1]
    above = float(np.count_nonzero(fluid_y > w)) * geo.cell_area(p.lattice, p.l0)
    predictions["final_level_m"] = w + above / (w + w_r)
    if w_r != w:  # the U-tube formulas hold for equal legs only
        predictions.pop("u_tube_period_s")
        predictions.pop("u_tube_column_length_m")

    # -- Outputs --------------------------------------------------------------
    gap = 2.5 * p.l0

    def observables(s):
        yl, yr = obs.strip_surfaces(s, [(left.x0, left.x1), (right.x0 + w_r / 4, right.x1 - w_r / 4)], w, gap,
                                    h / 2)
        return {"level_left": yl, "level_right": yr, "level_difference": yl - yr}

    def error_metric(series, ref):
        """tmps bench's metric: the measured period (zero crossings of the level difference)
        against the rigid-column period; for unequal legs, the final level's error (relative
        to the offset) over the last tenth of the run."""
        if "u_tube_period_s" in predictions:
            T_meas = crossing_period(series["t"], series["level_difference"])
            return {"error": abs(T_meas / predictions["u_tube_period_s"] - 1.0)}
        late = series["t"] >= 0.9 * series["t"][-1]
        mean = 0.5 * (series["level_left"][late] + series["level_right"][late]).mean()
        return {"error": abs(mean - predictions["final_level_m"]) / p.offset}

    return make_scene(NAME, vars(p), particles, domain, observables=observables,
                      u_ref=math.sqrt(2 * p.g * 2 * p.offset) if p.offset > 0 else math.sqrt(p.g * p.l0),
                      predictions=predictions, error_metric=error_metric,
                      info={"column_length": L, "leg_centrelines": (x_left, x_right)})


def crossing_period(t, d) -> float:
    """Mean period (s) from the zero crossings of d(t) (linear interpolation between
    samples): twice the mean time between successive crossings; nan with fewer than 2."""
    t, d = np.asarray(t, float), np.asarray(d, float)
    ok = np.isfinite(d)
    t, d = t[ok], d[ok]
    s = np.nonzero(np.sign(d[1:]) != np.sign(d[:-1]))[0]
    tc = t[s] - d[s] * (t[s + 1] - t[s]) / (d[s + 1] - d[s])
    return float(2 * np.mean(np.diff(tc))) if len(tc) >= 2 else float("nan")


def decay_rate(t, d) -> float:
    """Decay rate (1/s) of |d| at its successive extrema (log-linear fit); nan with fewer than 2."""
    t, d = np.asarray(t, float), np.asarray(d, float)
    s = np.nonzero(np.sign(d[1:]) != np.sign(d[:-1]))[0]
    edges = np.concatenate([[0], s + 1, [len(d)]])
    peaks_t, peaks_a = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a < 2:
            continue
        k = a + int(np.argmax(np.abs(d[a:b])))
        peaks_t.append(t[k])
        peaks_a.append(abs(d[k]))
    if len(peaks_t) < 2:
        return float("nan")
    return float(-np.polyfit(peaks_t, np.log(peaks_a), 1)[0])
