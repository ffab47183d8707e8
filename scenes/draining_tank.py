"""Draining tank (Torricelli): water leaves a tank through a slot in its side wall.

What is simulated: a 2D tank `width` wide filled `depth` deep, with an
opening of height `outlet` in its right wall starting `outlet_bottom` above
the floor (``geometry.tank_with_outlet``).  The jet falls outside the tank
and leaves the domain (its particles are deactivated there).

What to expect:
- the jet leaves at about Torricelli's speed v = sqrt(2 g h), h the level
  above the slot's centre (``series``: ``jet_speed`` against ``torricelli_speed``);
- the level falls as the quasi-steady balance width dh/dt = -C_d outlet
  sqrt(2 g h) says, with a discharge coefficient C_d below 1: the jet
  contracts after the opening.  The scene reports C_d from its own outflow
  (``discharge_coefficient`` = Q / (outlet sqrt(2 g h)), Q from the water
  that has left) rather than fitting it; for a sharp-edged 2D slot
  free-streamline theory gives pi / (pi + 2) = 0.611 (Kirchhoff), and a
  wall as thick as this one (a short channel) lets more through.
- ``predictions``: the initial Torricelli speed, and the time the level
  takes to fall to half its height over the slot with C_d = 1 and with
  Kirchhoff's 0.611.

Measured at the defaults: jet 0.854 of sqrt(2 g h), C_d = 0.576, the level
within 0.30 mm of the quasi-steady solution with it.

Run (how long: docs/performance.md, "Run times"):
    tmps run scenes/draining_tank.py
    tmps run scenes/draining_tank.py --set outlet=0.006
"""

import math

import numpy as np

from tmps import geometry as geo
from tmps import observables as obs
from tmps.params import Param, common
from tmps.scene import GeometryError, layout_for, make_scene

NAME = "draining_tank"

# -- Parameters ---------------------------------------------------------------
PARAMETERS = {
    **common(t_end=0.5, l0=1.0e-3, snapshot_every=0.01, series_every=2.0e-3),
    "width": Param(0.060, "m", "tank inner width", (0.01, 5.0)),
    "depth": Param(0.080, "m", "water depth at t = 0", (0.01, 5.0)),
    "outlet": Param(0.008, "m", "height of the slot in the right wall", (0.001, 1.0)),
    "outlet_bottom": Param(0.004, "m", "height of the slot's lower edge above the floor", (0.0, 1.0)),
}
PRESETS = {
    "ci": {"l0": 2.0e-3, "outlet": 0.012, "t_end": 0.25},
}


def build(p):
    # -- Geometry -------------------------------------------------------------
    if p.outlet / p.l0 < 3 - 1e-9:
        raise GeometryError(f"outlet = {p.outlet} m holds fewer than 3 particles at l0 = {p.l0} m")
    y0, y1 = p.outlet_bottom, p.outlet_bottom + p.outlet
    if not y1 < p.depth:
        raise GeometryError(f"the slot (top at {y1} m) must lie below the water depth {p.depth} m")
    lay = layout_for(p)
    T = lay.wall_thickness
    height = 1.3 * p.depth
    geo.tank_with_outlet(lay, p.width, height, T, y0, y1, side="right")
    lay.fluid.append(geo.Box(0.0, 0.0, p.width, p.depth))
    particles = lay.build()
    x_out = p.width + T  # the wall's outer face
    domain = geo.Box(0.0, -T, x_out + 0.5 * p.depth, height)

    # -- Physics: Torricelli and the quasi-steady level -------------------------
    g, yc = p.g, 0.5 * (y0 + y1)
    h0 = p.depth - yc  # level above the slot's centre (m)
    area = geo.cell_area(p.lattice, p.l0)

    def half_time(cd: float) -> float:
        """t (s) for h to fall from h0 to h0 / 2: sqrt(h) = sqrt(h0) - cd outlet sqrt(2 g) t / (2 width)."""
        return (1 - math.sqrt(0.5)) * math.sqrt(h0) * 2 * p.width / (cd * p.outlet * math.sqrt(2 * g))

    predictions = {"torricelli_speed_0_m_s": math.sqrt(2 * g * h0), "kirchhoff_cd": math.pi / (math.pi + 2),
                   "half_time_cd1_s": half_time(1.0), "half_time_kirchhoff_s": half_time(math.pi / (math.pi + 2))}
    n_fluid0 = int(np.count_nonzero(particles.kind == geo.FLUID))

    # -- Outputs --------------------------------------------------------------
    h = geo.row_pitch(p.lattice, p.l0)
    gap = 2.5 * p.l0
    strips = [(a, a + 2 * p.l0) for a in np.arange(4 * p.l0, 0.6 * p.width, 2 * p.l0)]

    def observables(s):
        fluid = s["kind"] == geo.FLUID
        pos, vel = s["pos"][fluid], s["vel"][fluid]
        level = float(np.nanmedian(obs.strip_surfaces(s, strips, 0.0, gap, h / 2)))
        head = max(level - yc, 0.0)
        in_slot = (pos[:, 0] > p.width) & (pos[:, 0] < x_out) & (pos[:, 1] > y0) & (pos[:, 1] < y1)
        # water that has left the tank: fluid beyond its inner wall face, and fluid that left the domain
        gone = (n_fluid0 - len(pos)) + int(np.count_nonzero(pos[:, 0] > p.width))
        return {"level": level, "torricelli_speed": math.sqrt(2 * g * head),
                "jet_speed": float(np.mean(vel[in_slot, 0])) if in_slot.any() else float("nan"),
                "volume_out": gone * area}

    return make_scene(NAME, vars(p), particles, domain, observables=observables,
                      u_ref=math.sqrt(2 * g * h0), predictions=predictions,
                      info={"slot_centre": yc, "head_0": h0, "outer_face": x_out})


def discharge_coefficient(series: dict, outlet: float, g: float, t_from: float) -> float:
    """C_d = Q / (outlet sqrt(2 g h)) from t_from on, Q the slope of the volume that has left
    (a linear fit of volume_out against the integral of outlet sqrt(2 g h) dt)."""
    t, vol, v_t = series["t"], series["volume_out"], series["torricelli_speed"]
    m = t >= t_from
    ideal = np.concatenate([[0.0], np.cumsum(0.5 * (v_t[1:] + v_t[:-1]) * np.diff(t))]) * outlet
    return float(np.polyfit(ideal[m], vol[m], 1)[0])


def quasi_steady_level(t, t0: float, level0: float, cd: float, width: float, outlet: float, g: float,
                       slot_centre: float) -> np.ndarray:
    """The level (m) at times t >= t0 from width dh/dt = -cd outlet sqrt(2 g h), h = level -
    slot_centre, starting from level0 at t0: sqrt(h) = sqrt(h0) - cd outlet sqrt(2 g) (t - t0) / (2 width)."""
    r = np.sqrt(max(level0 - slot_centre, 0.0)) - cd * outlet * math.sqrt(2 * g) * (np.asarray(t) - t0) / (2 * width)
    return slot_centre + np.maximum(r, 0.0) ** 2
