"""Dam break: a water column collapsing along a dry floor (Martin and Moyce 1952).

What is simulated: a 2D column of water, a wide and 2a high (default the
Martin and Moyce n^2 = 2 column, a = 57.15 mm), at rest against the left wall
of a tank; at t = 0 it is released.  The surge front runs along the floor and
the column height at the back wall falls.

What to expect: the surge front Z = x/a against T = t sqrt(2 g / a) and the
column height H = h/(2a) against t sqrt(g/a) follow the experiment
(tmps/validation.py compares them); the front reaches the far wall (default
tank length 5a) at about T = 3.6.  How long it takes: docs/performance.md, "Run times".

Run:
    tmps run scenes/dam_break.py
    tmps run scenes/dam_break.py --l0 1.5e-3

Observables (series.csv):
    surge_front    x (m) of the leading edge: walking along the floor band
                   (y < 3 l0) from the back wall, the last particle before a gap
                   wider than 2.5 l0, plus l0/2 (splashes ahead do not count)
    column_height  h (m) at the back wall: the connected top of the strip
                   x < 2 l0 plus half a row pitch
    probes         p_wall_low, p_wall_high (Pa) on the far wall at 0.2a and
                   0.6a; level_a_half, level_2a (m) water levels at x = a/2, 2a
"""

import math


from tmps import geometry as geo
from tmps import observables as obs
from tmps import validation
from tmps.params import Param, common
from tmps.scene import GeometryError, layout_for, make_scene

NAME = "dam_break"

# -- Parameters ---------------------------------------------------------------
PARAMETERS = {
    # snapshots every 5 ms: the surge front (about 2 m/s) moves 10 mm between animation frames
    **common(t_end=0.4, l0=3.0e-3, snapshot_every=0.005, series_every=2.0e-3),
    "column_width": Param(0.05715, "m", "column width a", (0.005, 5.0)),
    "column_height": Param(0.1143, "m", "column height (Martin and Moyce n^2 = 2: 2a)", (0.005, 10.0)),
    "tank_length": Param(0.28575, "m", "tank inner length (default 5a)", (0.01, 50.0)),
    "tank_height": Param(0.15, "m", "tank wall height", (0.01, 50.0)),
}
PRESETS = {
    "fine": {"l0": 1.5e-3},
}


def build(p):
    # -- Geometry -------------------------------------------------------------
    a, hc = p.column_width, p.column_height
    if a >= p.tank_length:
        raise GeometryError(f"column_width = {a} m must be smaller than tank_length = {p.tank_length} m")
    if hc >= p.tank_height:
        raise GeometryError(f"column_height = {hc} m must be below tank_height = {p.tank_height} m")
    if min(a, hc) < 4 * p.l0:
        raise GeometryError(f"the column must be at least 4 particles wide and high (l0 <= {min(a, hc) / 4:.3g} m)")
    lay = layout_for(p)
    geo.tank(lay, p.tank_length, p.tank_height, lay.wall_thickness)
    lay.fluid.append(geo.Box(0.0, 0.0, a, hc))
    particles = lay.build()
    domain = geo.Box(0.0, 0.0, p.tank_length, p.tank_height + hc)

    # -- Outputs --------------------------------------------------------------
    gap = 2.5 * p.l0
    half_pitch = geo.row_pitch(p.lattice, p.l0) / 2

    def observables(s):
        fluid = s["kind"] == geo.FLUID
        band = fluid & (s["pos"][:, 1] < 3 * p.l0)
        front = obs.connected_top(s["pos"][band, 0], 0.0, gap) + p.l0 / 2
        height = obs.strip_surface(s, 0.0, 2 * p.l0, 0.0, gap, half_pitch)
        return {"surge_front": front, "column_height": height}

    # probes: impact pressure on the far wall, levels at a/2 and at 2a from the back wall
    L = p.tank_length
    r_probe = 2.1 * p.l0
    probes = [obs.PressureProbe("p_wall_low", (L - r_probe / 2, 0.2 * a), r_probe),
              obs.PressureProbe("p_wall_high", (L - r_probe / 2, 0.6 * a), r_probe),
              obs.LevelProbe("level_a_half", 0.5 * a, p.l0, 0.0, gap, half_pitch),
              obs.LevelProbe("level_2a", 2.0 * a, p.l0, 0.0, gap, half_pitch)]

    def error_metric(series, ref):
        """tmps bench's metric: the mean relative surge-front error against Martin and
        Moyce (1952) up to T = 3, without a time shift (tmps.validation)."""
        return {"error": validation.surge_front_error(series["t"], series["surge_front"], a, p.g, T_max=3.0)}

    return make_scene(NAME, vars(p), particles, domain, observables=observables, probes=probes,
                      u_ref=math.sqrt(2 * p.g * hc), error_metric=error_metric, info={"a": a, "n2": hc / a})
