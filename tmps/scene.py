"""Scenes: parameters + particles + physics + numerics + outputs, built on the host.

A scene script (``scenes/*.py``) is a short document exposing
    NAME        the scene's name (default output folder renders/NAME/)
    PARAMETERS  dict of ``Param`` (``params.common(...)`` plus its own)
    PRESETS     optional dict of named parameter sets
    build(p)    -> Scene, where ``p`` has every resolved parameter as an attribute
``load_scene`` resolves defaults < preset < overrides, checks every value, and
builds the Scene, all before any Taichi kernel compiles.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType, SimpleNamespace
from typing import Any, Callable, Mapping

import numpy as np

from .geometry import Box, Layout, ParticleSet
from .kinds import FLUID
from .params import Numerics, ParameterError, Physics, numerics_from, physics_from, resolve


from .geometry import GeometryError  # noqa: E402  (defined with the shapes; raised by scenes too)


class SceneScriptError(ValueError):
    """A scene script cannot be used: it does not import, or lacks PARAMETERS or build."""


@dataclass
class Scene:
    """Everything a run needs, on the host (numpy)."""

    name: str
    values: dict[str, Any]  # every resolved parameter, for the manifest
    particles: ParticleSet
    physics: Physics
    numerics: Numerics
    domain: Box  # particles leaving it are deactivated
    t_end: float  # s
    u_ref: float = 0.0  # m/s, velocity scale of the flow: floor of u_max in the Courant limit
    observables: Callable[[dict], dict] | None = None  # host state -> {column: value}
    probes: list = field(default_factory=list)  # observables.PressureProbe / LevelProbe: one column each
    exact_pressure: Callable[[np.ndarray], np.ndarray] | None = None  # pos (N,2) -> Pa
    predictions: dict[str, float] = field(default_factory=dict)  # the scene's analytic answers, SI, unit in the name
    # (series, reference series) -> {"error": relative error, ...}: what ``tmps bench`` reports for this scene
    error_metric: Callable[[dict, dict], dict] | None = None
    # series -> {figure: value}: a run's key figures, the columns of ``tmps study``'s table (tmps/study.py)
    summary: Callable[[dict], dict] | None = None
    # figure -> the name in ``predictions`` it is to be compared with (drawn in the study's plots)
    summary_predictions: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)  # derived geometry etc. for the manifest


def layout_for(p: SimpleNamespace) -> Layout:
    """A Layout whose wall layers support every interaction radius of ``p``.

    Pressure-wall particles reach the largest pressure radius; dummies add the
    number-density radius (so wall particles have full density) and cover any
    larger radius (viscosity, quadrant annulus) of the fluid next to the wall.
    """
    wall_depth = max(p.re_grad, p.re_lap)
    re_max = numerics_from(vars(p)).re_max
    dummy_depth = max(p.re_pnd, re_max - wall_depth)
    return Layout(l0=p.l0, lattice=p.lattice, wall_depth=wall_depth, dummy_depth=dummy_depth, re_max=re_max)


def make_scene(name: str, values: Mapping[str, Any], particles: ParticleSet, domain: Box, **kwargs) -> Scene:
    """Assemble a Scene from resolved values (the common part of every ``build``).

    Surface tension is on when the values have ``surface_tension`` true and
    ``sigma`` > 0 (``params.with_surface_tension``); otherwise sigma = 0 and the
    stage does not exist."""
    st = bool(values.get("surface_tension", False)) and values.get("sigma", 0.0) > 0
    sigma, re_st = (values["sigma"], values["re_st"]) if st else (0.0, 0.0)
    return Scene(
        name=name, values=dict(values), particles=particles,
        physics=physics_from(values, sigma=sigma), numerics=numerics_from(values, re_st=re_st),
        domain=domain, t_end=values["t_end"], **kwargs)


def load_module(path: str | Path) -> ModuleType:
    """Import a scene script by file path."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scene script {str(path)!r} does not exist")
    mod_name = f"tmps_scene_{path.stem}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None or spec.loader is None:
        raise SceneScriptError(f"scene script {str(path)!r} is not a Python file")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = mod
    try:
        spec.loader.exec_module(mod)
    except SyntaxError as e:
        raise SceneScriptError(f"scene script {str(path)!r} has a syntax error at line {e.lineno}: {e.msg}") from e
    except Exception as e:  # the script's own code failed on import
        raise SceneScriptError(f"scene script {str(path)!r} failed on import: {type(e).__name__}: {e}") from e
    for attr, what in (("PARAMETERS", "a PARAMETERS dict"), ("build", "a build(p) function")):
        if not hasattr(mod, attr):
            raise SceneScriptError(f"scene script {str(path)!r} defines no {attr}: a scene needs {what} "
                                   "(see scenes/README.md)")
    return mod


def resolve_values(mod: ModuleType, preset: str | None = None,
                   overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    presets = getattr(mod, "PRESETS", {})
    layers = []
    if preset is not None:
        if preset not in presets:
            known = ", ".join(presets) or "none"
            raise ParameterError(f"preset {preset!r} is not defined by this scene (presets: {known})")
        layers.append(presets[preset])
    layers.append(overrides or {})
    return resolve(mod.PARAMETERS, *layers)


def load_scene(path_or_module, preset: str | None = None,
               overrides: Mapping[str, Any] | None = None) -> Scene:
    """Resolve, check and build a scene (no Taichi involved)."""
    mod = path_or_module if isinstance(path_or_module, ModuleType) else load_module(path_or_module)
    values = resolve_values(mod, preset, overrides)
    scene = mod.build(SimpleNamespace(**values))
    check_scene(scene)
    return scene


def check_scene(scene: Scene) -> None:
    """Checks that hold for every scene (before any Taichi work)."""
    num = scene.numerics
    if scene.physics.sigma > 0 and not 0.0 < num.radii.re_st <= num.re_max:
        raise ParameterError(f"parameter 're_st' = {num.radii.re_st}: must be in (0, re_max = {num.re_max:g}] l0, "
                             "the largest interaction radius (the neighbour list covers no more)")
    reach = num.re_max + num.radii.skin  # l0, the neighbour list's radius
    tn = num.tension
    if scene.physics.sigma > 0 and tn.model == "csf":
        for name, value in (("re_csf", tn.re_csf), ("re_csf_smooth", tn.re_csf_smooth)):
            if value > reach:
                raise ParameterError(f"parameter '{name}' = {value:g}: must be at most re_max + skin = {reach:g} l0 "
                                     "(the neighbour list covers no more)")
    sv = num.solver
    if 0.0 < sv.deflation_cell < num.radii.re_lap:
        raise ParameterError(f"parameter 'deflation_cell' = {sv.deflation_cell:g}: must be 0 (= re_lap) or at least "
                             f"re_lap = {num.radii.re_lap:g} l0 (a row of the matrix may then touch only 2 x 2 cells)")
    pe = num.pressure
    if pe.wall_pressure == "neumann" and pe.free_surface != "spp":
        raise ParameterError(f"parameter 'wall_pressure' = 'neumann' needs free_surface = 'spp', got "
                             f"'{pe.free_surface}' (with the Dirichlet surface the pipe blows up at step 3)")
    if pe.stiffness_walls == "normal" and not (pe.wall_pressure == "neumann" and pe.wall_normal == "wall"):
        raise ParameterError("parameter 'stiffness_walls' = 'normal' needs the wall particles' own normals: "
                             "wall_pressure = 'neumann' and wall_normal = 'wall'")
    counts = scene.particles.counts()
    if counts["fluid"] == 0:
        raise GeometryError("the scene has no fluid particles (check the fluid region and l0)")
    pos = scene.particles.pos
    fluid = pos[scene.particles.kind == FLUID]
    d = scene.domain
    if np.any(fluid[:, 0] < d.x0) or np.any(fluid[:, 0] > d.x1) or np.any(fluid[:, 1] < d.y0) \
            or np.any(fluid[:, 1] > d.y1):
        raise GeometryError("fluid particles start outside the scene's domain")
    from .sanity import check_resolution

    check_resolution(scene)
