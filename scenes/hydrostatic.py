"""Hydrostatic tank: water at rest in an open tank.

What is simulated: a 2D tank 100 mm wide filled 70 mm deep, at rest, under
gravity.  What to expect: the pressure settles to rho g (H - y) (about 687 Pa
at the floor) with particle noise, the water stays still (max speed well
under 0.01 sqrt(g H)), and no particle leaks.  On the staggered lattice the
pressure noise is smaller than on the square one (paper III.3).

Run (how long: docs/performance.md, "Run times"):
    tmps run scenes/hydrostatic.py
    tmps run scenes/hydrostatic.py --l0 1e-3 --set lattice=square
"""

import numpy as np

from tmps import geometry as geo
from tmps.params import Param, common
from tmps.scene import layout_for, make_scene

NAME = "hydrostatic"

# -- Parameters ---------------------------------------------------------------
PARAMETERS = {
    **common(t_end=1.0, l0=2.0e-3, snapshot_every=0.1, series_every=5.0e-3),
    "width": Param(0.100, "m", "tank inner width", (0.005, 5.0)),
    "depth": Param(0.070, "m", "water depth H", (0.002, 5.0)),
}
PRESETS = {
    "fine": {"l0": 1.0e-3},
    "paper": {"l0": 0.69e-3, "scheme": "paper2004"},  # the paper's model
}


def build(p):
    # -- Geometry -------------------------------------------------------------
    lay = layout_for(p)
    wall = lay.wall_thickness
    inner = geo.tank(lay, p.width, p.depth * 1.5, wall)
    lay.fluid.append(geo.Box(0.0, 0.0, p.width, p.depth))
    particles = lay.build()

    # -- Physics --------------------------------------------------------------
    # the water's surface is the top of what the lattice filled: the top row of
    # particle centres plus half a row pitch (69.3 mm for depth = 70 mm at
    # l0 = 2 mm on the staggered lattice: 40 rows of 1.732 mm), not ``depth``
    rho, g = p.rho, p.g
    fluid_y = particles.pos[particles.kind == geo.FLUID, 1]
    H = float(fluid_y.max() + 0.5 * geo.row_pitch(p.lattice, p.l0))

    def exact_pressure(pos):
        """rho g (H - y) (Pa), the hydrostatic solution, H the filled depth (m)."""
        return rho * g * (H - pos[:, 1])

    # -- Outputs --------------------------------------------------------------
    def observables(s):
        fluid = s["kind"] == geo.FLUID
        err = s["p"][fluid] - exact_pressure(s["pos"][fluid])
        return {"pressure_rms_error": float(np.sqrt(np.mean(err**2))),
                "fluid_top": float(np.max(s["pos"][fluid, 1]))}

    def error_metric(series, ref):
        """tmps bench's metric: the pressure RMS error against rho g (H - y), averaged
        over t >= 0.2 s (after the lattice settles), relative to rho g H."""
        late = series["t"] >= 0.2
        return {"error": float(np.mean(series["pressure_rms_error"][late]) / (rho * g * H))}

    return make_scene(NAME, vars(p), particles, domain=inner, observables=observables,
                      exact_pressure=exact_pressure, u_ref=np.sqrt(2 * g * H), error_metric=error_metric,
                      predictions={"floor_pressure_pa": rho * g * H}, info={"rho_g_H": rho * g * H, "filled_depth": H})
