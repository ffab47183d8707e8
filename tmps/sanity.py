"""Settings a run cannot mean anything with (refused), and settings that are legal but suspect (warned).

``check_resolution`` refuses, before any kernel compiles, a fluid that is too
few particles across for the largest interaction radius: a particle in the
middle of a body of fluid fewer than ``2 re_max + 1`` particles across has no
full neighbourhood anywhere, so its number density, its Laplacian and its
free-surface judgement all see a surface; or too few in all, fewer than a full
neighbourhood's disc of that diameter holds.  The message says the count, the
least that works and the spacing that would give it.

``suspect_settings`` lists, one line each, settings the run accepts but that
most likely do not do what was meant: a snapshot interval longer than the run,
a Courant number above 0.5, csf surface tension at more than a quarter of its
capillary step.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import GeometryError
from .kinds import FLUID

COURANT_SUSPECT = 0.5  # above: a particle may cross more than half a spacing in one step
CAPILLARY_SUSPECT = 0.25  # csf above this share of the capillary step: a drop of water throws particles


def least_across(re_max: float) -> int:
    """The fewest particles across a body of fluid for the largest radius ``re_max`` (l0): 2 re_max + 1."""
    return int(math.ceil(2.0 * re_max + 1.0 - 1e-9))


def least_in_all(re_max: float, lattice: str) -> int:
    """The particles of a disc ``least_across(re_max)`` spacings wide on ``lattice`` (area per particle
    sqrt(3)/2 l0^2 staggered, l0^2 square): the least fluid a run means anything with."""
    cell = math.sqrt(3.0) / 2.0 if lattice == "staggered" else 1.0
    return int(math.ceil(math.pi * (least_across(re_max) / 2.0) ** 2 / cell))


def fluid_across(pos: np.ndarray, l0: float) -> tuple[float, int]:
    """(columns, rows) of a fluid's bounding box: its width in spacings plus one, its distinct rows."""
    columns = float((pos[:, 0].max() - pos[:, 0].min()) / l0 + 1.0)
    rows = len(np.unique(np.round(pos[:, 1] / l0, 6)))
    return columns, rows


def check_resolution(scene) -> None:
    """GeometryError where the fluid is too few particles across or in all (module docstring)."""
    num = scene.numerics
    l0, re_max = num.l0, num.re_max
    fluid = scene.particles.pos[scene.particles.kind == FLUID]
    if len(fluid) == 0:
        return  # check_scene refuses that on its own
    lattice = scene.values.get("lattice", "staggered")
    need, need_all = least_across(re_max), least_in_all(re_max, lattice)
    columns, rows = fluid_across(fluid, l0)
    across = min(columns, rows)
    if across >= need and len(fluid) >= need_all:
        return
    width = (fluid[:, 0].max() - fluid[:, 0].min()) + l0  # m, the fluid's extent
    height = (fluid[:, 1].max() - fluid[:, 1].min()) + l0
    l0_fit = min(width, height) / need
    raise GeometryError(
        f"the fluid is {across:.0f} particles across ({columns:.0f} wide, {rows} rows) and {len(fluid)} in all "
        f"at l0 = {l0:g} m; a run needs at least {need} across (2 re_max + 1, re_max = {re_max:g} l0) and "
        f"{need_all} in all: choose l0 <= {_round_down(l0_fit):g} m or a larger fluid region")


def _round_down(x: float) -> float:
    """``x`` rounded down to two significant digits."""
    if x <= 0:
        return x
    e = math.floor(math.log10(x)) - 1
    return math.floor(x / 10 ** e) * 10 ** e


def suspect_settings(scene) -> list[str]:
    """One line per legal but suspect setting of ``scene`` (module docstring); empty when none."""
    v, out = scene.values, []
    snap = v.get("snapshot_every", 0.0)
    if scene.t_end > 0 and snap > scene.t_end:
        out.append(f"snapshot_every = {snap:g} s is longer than the run (t_end = {scene.t_end:g} s): only the "
                   "first and the last snapshot are written")
    auto = v.get("dt") == "auto"
    courant = v.get("courant", 0.0)
    if auto and courant > COURANT_SUSPECT:
        out.append(f"courant = {courant:g} is above {COURANT_SUSPECT:g}: a particle may move more than half a "
                   f"spacing in one step (the default is {_default('courant')})")
    tn = scene.numerics.tension
    if auto and scene.physics.sigma > 0 and tn.model == "csf" and tn.capillary_factor > CAPILLARY_SUSPECT:
        out.append(f"capillary_factor = {tn.capillary_factor:g} with csf surface tension is above "
                   f"{CAPILLARY_SUSPECT:g} of the capillary step: a drop of water throws particles there "
                   "(measured; the default scheme takes 0.125)")
    return out


def _default(name: str):
    from .params import COMMON

    return COMMON[name].default
