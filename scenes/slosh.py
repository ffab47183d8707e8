"""Sloshing: water 40 mm deep in a 100 mm tank, its surface tilted at t = 0.

Expect the surface to slosh at the first mode, omega^2 = g k tanh(k H), k = pi/W
(linear theory; the scene's prediction: a period of 0.39 s at the defaults).
How long it takes: docs/performance.md, "Run times".
    tmps run scenes/slosh.py
"""
import numpy as np

from tmps import geometry as geo
from tmps import observables as obs
from tmps.params import Param, common
from tmps.scene import layout_for, make_scene

NAME = "slosh"

# -- Parameters
PARAMETERS = {
    # the soft scheme (the sum gradient on a bounded pair factor, tmps/schemes.py): the surface
    # keeps sloshing at the first mode, its amplitude decaying at 0.36 1/s, where the smooth
    # weight's stiffer particle lattice damped it at 1.0 1/s and the classic re/r - 1 held the
    # tilt like a soft solid (benchmarks/results/scheme/targets_soft.md)
    **common(t_end=1.0, l0=2e-3, scheme="soft"),
    "width": Param(0.10, "m", "tank inner width", (0.01, 5.0)),
    "depth": Param(0.04, "m", "mean water depth", (0.005, 5.0)),
    "tilt": Param(0.005, "m", "surface height difference between the walls at t = 0", (0.0, 0.1)),
}


def build(p):
    # -- Geometry: a tank, fluid below a tilted line
    lay = layout_for(p)  # wall layers deep enough for every interaction radius
    inner = geo.tank(lay, p.width, 2 * p.depth, lay.wall_thickness)
    lay.fluid.append(geo.Box(0.0, 0.0, p.width, p.depth + p.tilt))
    parts = lay.build()
    surface = p.depth + p.tilt * (0.5 - parts.pos[:, 0] / p.width)
    keep = (parts.kind != geo.FLUID) | (parts.pos[:, 1] < surface)
    parts = geo.ParticleSet(parts.pos[keep], parts.vel[keep], parts.kind[keep])
    # -- Outputs: the water level at both walls, declared as probes
    h2 = geo.row_pitch(p.lattice, p.l0) / 2
    probes = [obs.LevelProbe("level_left", 2 * p.l0, p.l0, 0.0, 2.5 * p.l0, h2),
              obs.LevelProbe("level_right", p.width - 2 * p.l0, p.l0, 0.0, 2.5 * p.l0, h2)]
    # -- Physics: the first sloshing mode of linear theory
    k = np.pi / p.width
    omega = np.sqrt(p.g * k * np.tanh(k * p.depth))

    def error_metric(series, ref):
        """tmps bench's metric: RMS difference of the left level to the reference run, relative to the tilt."""
        m = ref["t"] <= series["t"][-1] + 1e-12
        diff = np.interp(ref["t"][m], series["t"], series["level_left"]) - ref["level_left"][m]
        return {"error": float(np.sqrt(np.nanmean(diff**2)) / p.tilt)}

    return make_scene(NAME, vars(p), parts, inner, probes=probes, u_ref=np.sqrt(2 * p.g * p.tilt),
                      predictions={"slosh_period_s": float(2 * np.pi / omega)}, error_metric=error_metric)
