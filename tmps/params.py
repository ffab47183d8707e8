"""Typed, range-checked parameters, and the typed groups the solver reads.

A scene declares its parameters as ``Param`` objects (default, unit, range,
documentation).  Everything a user passes (``--set NAME=VALUE``, ``--l0``,
presets) goes through ``resolve`` before any kernel compiles, so a typo or an
out-of-range value is refused with a message naming the parameter and what it
accepts.

The flat, resolved mapping is then split into small frozen dataclasses
(``Physics``, ``Numerics``) that the stepper reads; nothing downstream reads
the flat mapping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from . import schemes


class ParameterError(ValueError):
    """A parameter is unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Param:
    """One parameter: default value, unit, allowed values and a one-line doc.

    ``kind`` is one of ``float``, ``int``, ``bool``, ``str`` or ``dt`` (a float
    or the string ``auto``).  ``bounds`` is an inclusive (lo, hi) range for
    numbers; ``choices`` the allowed strings.
    """

    default: Any
    unit: str = ""
    doc: str = ""
    bounds: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    kind: str = ""

    def __post_init__(self):
        if not self.kind:
            d = self.default
            k = ("bool" if isinstance(d, bool) else "int" if isinstance(d, int)
                 else "float" if isinstance(d, float) else "str")
            object.__setattr__(self, "kind", k)

    def accepts(self) -> str:
        """Human-readable description of the allowed values."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return "one of " + ", ".join(self.choices) if self.choices else "a string"
        what = {"int": "an integer", "float": "a number", "dt": "'auto' or a number"}[self.kind]
        if self.bounds:
            what += f" in [{self.bounds[0]:g}, {self.bounds[1]:g}]"
        if self.unit:
            what += f" ({self.unit})"
        return what

    def coerce(self, name: str, value: Any) -> Any:
        """Convert ``value`` (a Python value or a command-line string) and check it."""
        bad = ParameterError(f"parameter {name!r} = {value!r}: must be {self.accepts()}")
        if self.kind == "bool":
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "1", "yes", "on", "false", "0", "no", "off"):
                return value.lower() in ("true", "1", "yes", "on")
            raise bad
        if self.kind == "str":
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise bad
            return value
        if self.kind == "dt" and isinstance(value, str) and value.lower() == "auto":
            return "auto"
        try:
            if isinstance(value, bool):
                raise TypeError
            if self.kind == "int":
                if isinstance(value, float) and not value.is_integer():
                    raise TypeError
                v = int(value)
            else:
                v = float(value)
        except (TypeError, ValueError):
            raise bad from None
        if isinstance(v, float) and not math.isfinite(v):
            raise bad
        if self.bounds and not (self.bounds[0] <= v <= self.bounds[1]):
            raise bad
        return v


# Parameters every scene has.  Scenes override defaults with ``common(...)``.
COMMON: dict[str, Param] = {
    # -- the physical model: a named bundle of every switch below marked "(scheme switch)" (tmps/schemes.py)
    "scheme": Param(schemes.DEFAULT, "", "the physical model (tmps/schemes.py): " + "; ".join(
        f"{s.name} = {s.summary}" for s in schemes.SCHEMES.values()), choices=tuple(schemes.SCHEMES)),
    # -- particles and time
    "l0": Param(2.0e-3, "m", "particle diameter = initial spacing", (5.0e-5, 0.1)),
    "lattice": Param("staggered", "", "initial lattice: staggered (triangular, row pitch sqrt(3)/2 l0) or square",
                     choices=("staggered", "square")),
    "t_end": Param(1.0, "s", "simulated end time", (0.0, 1.0e4)),
    "dt": Param("auto", "s", "time step: a fixed value or 'auto' (CFL-adaptive)", (1.0e-8, 1.0), kind="dt"),
    "courant": Param(0.2, "", "Courant number for --dt auto: dt <= courant l0 / u_max", (0.01, 1.0)),
    "dt_max": Param(1.0e-3, "s", "upper bound of the adaptive time step", (1.0e-8, 1.0)),
    "courant_speed": Param("u_ref", "", "speed of the Courant limit for --dt auto: u_ref = max(u_max, the scene's "
                           "velocity scale u_ref); u_max = the state's own maximum fluid speed, dt growing by at most "
                           "dt_growth per step (tmps/timestep.py)", choices=("u_ref", "u_max")),
    "dt_growth": Param(1.02, "", "with courant_speed = u_max: the largest ratio of one dt to the one before",
                       (1.0, 2.0)),
    # -- physics
    "rho": Param(1000.0, "kg/m^3", "fluid density", (1.0, 1.0e5)),
    "nu": Param(1.0e-6, "m^2/s", "kinematic viscosity", (0.0, 10.0)),
    "g": Param(9.81, "m/s^2", "gravity (acts along -y)", (0.0, 1000.0)),
    # -- kernels and radii (multiples of l0); docs/method.md, "Choices and their reasons", says which defaults differ from the paper
    "weight": Param("classic", "", "weight function: classic = re/r - 1 (Koshizuka and Oka 1996), paper = 1 - r^2/re^2 (eq. 1)",
                    choices=("paper", "classic")),
    "gradient_weight": Param("classic", "", "weight function of the pressure gradient alone (eq. 4): classic = "
                             "re/r - 1, paper = 1 - r^2/re^2; the other stages keep weight",
                             choices=("paper", "classic", "wendland")),
    "gradient_stiffness": Param(0.0, "", "gradient = sum: share beta of the pair factor w / r^2 taken from the classic "
                                "weight re/r - 1 (each share normalised by its own n0): the sum form's pair potential "
                                "of strength p is then beta times as stiff as classic's (0 = the gradient_weight alone)",
                                (0.0, 1.0)),
    "stiffness_cap": Param(0.0, "Pa", "gradient_stiffness: the classic weight carries s = min(beta p, cap) of the "
                           "pressure and the gradient weight p - s (0 = no cap: s = beta p)", (0.0, 1.0e6)),
    "stiffness_walls": Param("none", "", "gradient_stiffness between fluid and wall particles: none = fluid pairs only; "
                             "all = wall pairs too (a wall's share min(beta p_j, cap) of its own pressure, a dummy's "
                             "that of p_i); normal = wall pairs, the share's pair force along the wall particle's own "
                             "normal (needs wall_normal = wall; a dummy's whole, as all)", choices=("none", "all", "normal")),
    "stiffness_wall_repel": Param(False, "", "stiffness_walls = all or normal: each wall pair's share clipped at 0 "
                                  "(a repulsion only: a wall particle's negative pressure stays on the gradient's weight)"),
    "stiffness_wall_cap": Param(0.0, "Pa", "stiffness_walls = all or normal: a wall pair's share is min(s, this cap) "
                                "(0 = stiffness_cap alone)", (0.0, 1.0e6)),
    "gradient_core": Param(0.0, "l0", "gradient = sum: core radius r_c of a singular repulsion added to the gradient "
                           "weight's pair factor for pairs closer than r_c, f + (n0/n0_c) [f_c(r) - f_c(r_c)]_+ with f_c "
                           "the classic weight's, times the pair's pressure clipped at 0, on fluid and wall pairs "
                           "(kernels/correction.py; 0 = off)", (0.0, 1.0)),
    "re_pnd": Param(2.1, "l0", "radius of number density and source term", (1.0, 6.0)),
    "re_grad": Param(4.0, "l0", "radius of the pressure gradient", (1.0, 6.0)),
    "re_lap": Param(4.0, "l0", "radius of the Laplacian in the pressure Poisson equation", (1.0, 6.0)),
    "re_visc": Param(2.1, "l0", "radius of the viscosity Laplacian", (1.0, 6.0)),
    # -- free-surface judgement (paper section III.4)
    "surface_rule": Param("and", "", "free-surface rule: and (density and quadrant, our reading), "
                          "density (classic n* < beta n0), quadrant (annulus test only)",
                          choices=("and", "density", "quadrant")),
    "beta": Param(0.97, "", "density threshold: surface if n* < beta n0", (0.5, 1.0)),
    "quad_inner": Param(2.1, "l0", "inner radius of the quadrant-test annulus", (0.0, 6.0)),
    "quad_outer": Param(4.0, "l0", "outer radius of the quadrant-test annulus", (1.0, 6.0)),
    "quad_min": Param(8, "", "surface if some quadrant of the annulus holds this many particles or fewer",
                      (0, 100)),
    "freeze_surface": Param(False, "", "keep the initial surface flags for the whole run (a diagnostic: "
                            "isolates the flicker of the Dirichlet set)"),
    # -- pressure Poisson equation and its stabilisers
    "source": Param("mixed", "", "PPE source term: pnd = paper eq. 7 (number density, relaxed by relax); "
                    "mixed = Tanaka and Masunaga 2010 (velocity divergence + mixed_gamma x number density)",
                    choices=("mixed", "pnd")),
    "mixed_gamma": Param(0.01, "", "weight of the number-density part of the mixed source", (0.0, 1.0)),
    "relax": Param(0.2, "", "source-term relaxation gamma (Koshizuka 1997 textbook; paper eq. 7 has 1)",
                   (0.0, 1.0)),
    "compressibility": Param(0.45e-9, "1/Pa", "artificial compressibility alpha on the PPE diagonal "
                             "(Ikeda et al. 2001; 0 = off)", (0.0, 1.0e-3)),
    "clamp_negative": Param(True, "", "set negative pressures to 0 after the solve (textbook MPS)"),
    "free_surface": Param("spp", "", "free-surface condition of the pressure equation: dirichlet = p = 0 on "
                          "the particles judged at the surface (the paper); spp = space potential particles "
                          "(Tsuruta, Khayyer and Gotoh 2015): every fluid particle is an unknown and one with "
                          "n < n0 at re_lap gets a virtual p = 0 neighbour of weight n0 - n",
                          choices=("dirichlet", "spp")),
    "wall_pressure": Param("solve", "", "wall pressure: solve = pressure-wall particles are unknowns (textbook MPS); "
                           "neumann = walls enter the fluid rows through the projection's Neumann condition and "
                           "take their pressure from the fluid (Adami et al. 2012; needs free_surface = spp)",
                           choices=("solve", "neumann")),
    "wall_normal": Param("fluid", "", "wall_pressure = neumann: the wall normal of the Neumann condition: fluid = one per "
                         "fluid particle, toward its wall neighbours; wall = each wall particle's own, away from its "
                         "solid neighbours (defined in channels two particles wide; kernels/pressure.py)",
                         choices=("fluid", "wall")),
    "gradient": Param("sum", "", "pressure gradient pair term: pmin = p_j - p_hat_i (Koshizuka and Oka 1996, "
                      "the paper's eq. 4); sum = p_i + p_j (antisymmetric: conserves momentum); corrected = "
                      "C_i (p_j - p_i) with the correction matrix C_i (Khayyer and Gotoh 2011: exact on a linear "
                      "field, no pair potential; kernels/correction.py)",
                      choices=("pmin", "sum", "corrected")),
    "gradient_dummies": Param("exclude", "", "gradient = corrected: dummies left out of both sums (exclude) or in "
                              "the matrix with p_j = p_i (mirror)", choices=("exclude", "mirror")),
    "gradient_lambda_min": Param(0.25, "", "gradient = corrected: eigenvalues of the normalised moment matrix "
                                 "below this are raised to it before the inverse (1 in the bulk, about 0.5 at a "
                                 "flat free surface)", (0.01, 1.0)),
    "gradient_centre": Param("particle", "", "gradient = corrected: the differences are taken from p_i at x_i "
                             "(particle), from p_hat_i = min(p_i, p_j) (min: Khayyer and Gotoh 2011's corrected "
                             "Koshizuka form) or from the neighbours' weighted mean (mean: the slope of their "
                             "weighted least-squares plane; p_i itself does not enter)",
                             choices=("particle", "min", "mean")),
    "gradient_lambda_sum": Param(0.0, "", "gradient = corrected: a particle whose normalised moment matrix has "
                                 "its smaller eigenvalue below this takes the sum form (0 = never)", (0.0, 1.0)),
    # -- particle shifting (kernels/shifting.py; delta+-SPH, Sun et al. 2017)
    "shifting": Param(0.0, "", "particle shifting coefficient C (0 = off): dr_i = -C re_s^2 sum_j [1 + R (W_ij / "
                      "W(l0))^n] grad W_ij V_j each step, Wendland C2 kernel of support shift_radius",
                      (0.0, 10.0)),
    "shift_radius": Param(3.0, "l0", "shifting: support of its Wendland C2 kernel", (1.5, 6.0)),
    "shift_r": Param(0.2, "", "shifting: R of the anti-clustering term", (0.0, 2.0)),
    "shift_n": Param(4, "", "shifting: exponent n of the anti-clustering term", (1, 8)),
    "shift_cap": Param(0.1, "l0", "shifting: largest shift of one step", (0.0, 1.0)),
    "shift_surface": Param(0.4, "", "shifting: no shift where the smallest eigenvalue of the normalised moment "
                           "matrix is below this (free surface)", (0.0, 1.0)),
    "shift_tangential": Param(0.75, "", "shifting: tangential shift only (normal projected out) where that "
                              "eigenvalue is below this", (0.0, 2.0)),
    "shift_velocity": Param(False, "", "shifting: also correct the velocity, u_i += (dr_i . grad) u_i"),
    "collision": Param(True, "", "collision model for particles closer than collision_distance "
                       "(Lee et al. 2011; textbook MPS)"),
    "collision_distance": Param(0.5, "l0", "collision model distance", (0.0, 1.0)),
    "collision_wall_distance": Param(0.0, "l0", "collision model distance of fluid-wall pairs "
                                     "(0 = collision_distance)", (0.0, 1.0)),
    "restitution": Param(0.2, "", "collision model coefficient of restitution", (0.0, 1.0)),
    "cg_tol": Param(1.0e-6, "", "CG relative residual tolerance ||b - Ax|| / ||b||", (1.0e-14, 0.1)),
    "precond": Param("ssor", "", "CG preconditioner: ssor (symmetric SOR, Eisenstat's trick; faster per solve "
                     "than jacobi, docs/method.md) or jacobi (diagonal)", choices=("ssor", "jacobi")),
    "omega": Param(0.0, "", "SSOR relaxation factor; 0 = auto: 1.0 (symmetric Gauss-Seidel) with the deflation, "
                   "1.4 without (fewer iterations each, measured: auto_omega in pressure_system.py)", (0.0, 1.99)),
    "deflation": Param(True, "", "deflate the SSOR CG with a coarse space of cell aggregates "
                       "(kernels/linsolve_deflated.py; the serial SSOR solve only: jacobi and the parallel path "
                       "run without it, as does a domain over about 4,500 coarse cells across)"),
    "deflation_cell": Param(0.0, "l0", "side of the deflation's coarse cells, at least re_lap; 0 = re_lap",
                            (0.0, 100.0)),
    "cg_path": Param("auto", "", "how the CG runs: serial = one serialized kernel (fastest on a few CPU cores), "
                     "parallel = parallel kernels with fixed-order reductions and the Jacobi preconditioner "
                     "(kernels/linsolve_parallel.py), auto = serial on the CPU, parallel on a GPU",
                     choices=("auto", "serial", "parallel")),
    "cg_max_iter": Param(2000, "", "CG iteration cap", (1, 100000)),
    "skin": Param(0.3, "l0", "Verlet skin of the neighbour list", (0.0, 2.0)),
    # -- outputs (simulated-time cadence)
    "series_every": Param(1.0e-3, "s", "series.csv row interval", (0.0, 1.0e3)),
    "snapshot_every": Param(0.05, "s", "snapshot interval (0 = only the first and last)", (0.0, 1.0e3)),
    # -- backend
    "precision": Param("f64", "", "particle-state precision (the pressure solve is always f64)",
                       choices=("f64", "f32")),
    "fast_math": Param(True, "", "compile with LLVM's fast-math (Taichi's default): float sums may be reordered "
                       "for the CPU's vector width; false compiles them in program order, a round-off twin of the "
                       "same run (tmps/backend.py)"),
    "threads": Param(1, "", "CPU threads: 1 = one thread pinned to one core (the fastest measured, "
                     "docs/performance.md; the CG is one serialized kernel anyway), "
                     "0 = Taichi's default, all cores", (0, 1024)),
}


# Parameters of scenes that model surface tension (paper III.2).
SURFACE_TENSION: dict[str, Param] = {
    "surface_tension": Param(True, "", "surface tension on (paper III.2) or off (no kernels, no fields)"),
    "sigma": Param(72.75e-3, "N/m", "surface tension coefficient (water: 72.75e-3)", (0.0, 100.0)),
    "re_st": Param(1.5, "l0", "surface-tension partner search radius (paper: one diameter = 1.0, too few partners "
                   "for the chord force; docs/method.md)", (0.5, 4.0)),
    "st_model": Param("chord", "", "surface-tension model: chord (the paper's, eqs. 8-14: toward the midpoint of the "
                      "two farthest outer partners) or csf (continuum surface force on the colour field, Brackbill "
                      "et al. 1992, Morris 2000: holds a drop of water together at water's viscosity with "
                      "capillary_factor 0.125)", choices=("chord", "csf")),
    "re_csf": Param(4.0, "l0", "csf: support of the colour field's Wendland C2 kernel (a smaller one lets a drop "
                    "of water break up: docs/method.md, \"Surface tension\")", (2.0, 6.0)),
    "re_csf_smooth": Param(4.0, "l0", "csf: radius over which the band's curvature is averaged (0 = none: the "
                           "drop of water heats up far faster; docs/method.md, \"Surface tension\")", (0.0, 6.0)),
    "csf_curvature": Param("corrected", "", "csf: the divergence of the normals, corrected (the kernel-gradient "
                           "correction, Bonet and Lok 1999) or morris (Morris 2000's scalar normalisation, biased "
                           "and calibrated away on lattice circles); how each reads 1/R: docs/method.md, "
                           "\"Choices and their reasons\" (st_model)", choices=("corrected", "morris")),
    "capillary_factor": Param(1.0, "", "--dt auto: dt <= this times the capillary limit sqrt(rho l0^3 / "
                              "(2 pi sigma)); csf needs 0.125 (docs/method.md, \"Choices and their reasons\", "
                              "st_model)", (0.01, 1.0)),
}


def with_surface_tension(spec: dict[str, Param], **overrides: Any) -> dict[str, Param]:
    """``spec`` plus the surface-tension parameters (defaults replaced by ``overrides``)."""
    out = dict(spec)
    for name in overrides:
        _refuse_switch(name)
    for name, p in SURFACE_TENSION.items():
        if name in overrides:
            p = Param(overrides[name], p.unit, p.doc, p.bounds, p.choices, p.kind)
            p.coerce(name, p.default)
        out[name] = p
    return out


def _refuse_switch(name: str) -> None:
    """A scene chooses a scheme by name (``scheme=``), never a switch (tmps/schemes.py)."""
    if name in schemes.SWITCHES:
        raise KeyError(f"{name} is a scheme switch: a scene chooses a scheme (scheme=NAME, tmps/schemes.py), "
                       "not a switch")


def common(**overrides: Any) -> dict[str, Param]:
    """The common parameters with scene-specific defaults replaced."""
    out = dict(COMMON)
    for name, default in overrides.items():
        if name not in out:
            raise KeyError(f"{name} is not a common parameter")
        _refuse_switch(name)
        p = out[name]
        out[name] = Param(default, p.unit, p.doc, p.bounds, p.choices, p.kind)
        out[name].coerce(name, default)  # a scene's default must itself be valid
    return out


def resolve(spec: Mapping[str, Param], *layers: Mapping[str, Any]) -> dict[str, Any]:
    """Defaults, then the scheme's switches (the scheme named by the last layer that names one,
    else the spec's default scheme), then each mapping in ``layers`` (preset, --set, flags), checked."""
    values = {name: p.default for name, p in spec.items()}
    if "scheme" in spec:
        name = values["scheme"]
        for layer in layers:
            if "scheme" in layer:
                name = spec["scheme"].coerce("scheme", layer["scheme"])
        for switch, value in schemes.get(name).switches.items():
            if switch in spec:  # surface-tension switches exist only in scenes with surface tension
                values[switch] = value
    for layer in layers:
        for name, value in layer.items():
            if name not in spec:
                close = [n for n in spec if n.startswith(name[:3])]
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise ParameterError(f"unknown parameter {name!r}{hint}; known: {', '.join(sorted(spec))}")
            values[name] = spec[name].coerce(name, value)
    return values


def parse_assignments(items: list[str]) -> dict[str, str]:
    """``['a=1', 'b=x']`` -> ``{'a': '1', 'b': 'x'}``; refuses items without '='."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


@dataclass(frozen=True)
class Physics:
    """Fluid properties and body forces, SI units."""

    rho: float  # kg/m^3
    nu: float  # m^2/s
    gravity: tuple[float, float]  # m/s^2
    sigma: float = 0.0  # N/m; 0 = no surface-tension stage at all


# -- Numerics: small frozen groups, one per concern ---------------------------
# Each group's fields are filled from the flat parameters named in its FROM
# mapping (field -> parameter); user-facing radii stay in units of l0.

@dataclass(frozen=True)
class Radii:
    """Particle spacing, lattice, weight function and interaction radii (radii in l0)."""

    l0: float  # m
    lattice: str
    weight: str
    gradient_weight: str  # the pressure gradient's own weight function
    re_pnd: float  # l0
    re_grad: float  # l0
    re_lap: float  # l0
    re_visc: float  # l0
    skin: float  # l0, Verlet skin of the neighbour list
    re_st: float  # l0, surface-tension partner radius; 0 = no surface tension

    FROM = {"l0": "l0", "lattice": "lattice", "weight": "weight", "gradient_weight": "gradient_weight",
            "re_pnd": "re_pnd", "re_grad": "re_grad",
            "re_lap": "re_lap", "re_visc": "re_visc", "skin": "skin", "re_st": "re_st"}


@dataclass(frozen=True)
class Tension:
    """The surface-tension model (scenes with sigma > 0; ``tmps.surface_tension``); radii in l0."""

    model: str  # chord or csf
    re_csf: float  # l0
    re_csf_smooth: float  # l0
    csf_curvature: str  # corrected or morris
    capillary_factor: float  # of the capillary time-step limit

    FROM = {"model": "st_model", "re_csf": "re_csf", "re_csf_smooth": "re_csf_smooth",
            "csf_curvature": "csf_curvature", "capillary_factor": "capillary_factor"}


@dataclass(frozen=True)
class SurfaceRule:
    """Free-surface judgement (paper III.4); radii in l0."""

    rule: str
    beta: float
    quad_inner: float  # l0
    quad_outer: float  # l0
    quad_min: int
    freeze: bool  # keep the initial flags (diagnostic)

    FROM = {"rule": "surface_rule", "beta": "beta", "quad_inner": "quad_inner", "quad_outer": "quad_outer",
            "quad_min": "quad_min", "freeze": "freeze_surface"}


@dataclass(frozen=True)
class PressureEquation:
    """Source term and stabilisers of the pressure equation (paper eq. 7)."""

    source: str
    mixed_gamma: float
    relax: float
    compressibility: float  # 1/Pa
    clamp_negative: bool
    free_surface: str  # dirichlet or spp
    gradient: str  # pmin, sum or corrected
    wall_pressure: str = "solve"  # solve or neumann
    gradient_dummies: str = "exclude"  # corrected gradient: exclude or mirror
    gradient_lambda_min: float = 0.25  # corrected gradient: eigenvalue clip of the moment matrix
    gradient_centre: str = "particle"  # corrected gradient: particle or mean
    gradient_lambda_sum: float = 0.0  # corrected gradient: below this eigenvalue the sum form
    wall_normal: str = "fluid"  # neumann walls: fluid (one normal per fluid particle) or wall (each wall's own)
    gradient_stiffness: float = 0.0  # sum gradient: share of the classic weight's pair factor
    stiffness_cap: float = 0.0  # Pa, cap of that share's pressure; 0 = none
    stiffness_walls: str = "none"  # sum gradient: the stiffness share on fluid-wall pairs: none, all or normal
    stiffness_wall_cap: float = 0.0  # Pa, cap of a wall pair's share; 0 = stiffness_cap
    stiffness_wall_repel: bool = False  # a wall pair's share clipped at 0
    gradient_core: float = 0.0  # l0, sum gradient: radius of the singular core repulsion; 0 = off

    FROM = {"source": "source", "mixed_gamma": "mixed_gamma", "relax": "relax",
            "compressibility": "compressibility", "clamp_negative": "clamp_negative",
            "free_surface": "free_surface", "gradient": "gradient", "wall_pressure": "wall_pressure",
            "gradient_dummies": "gradient_dummies", "gradient_lambda_min": "gradient_lambda_min",
            "gradient_centre": "gradient_centre", "gradient_lambda_sum": "gradient_lambda_sum",
            "gradient_stiffness": "gradient_stiffness", "stiffness_cap": "stiffness_cap", "wall_normal": "wall_normal",
            "gradient_core": "gradient_core", "stiffness_walls": "stiffness_walls",
            "stiffness_wall_cap": "stiffness_wall_cap", "stiffness_wall_repel": "stiffness_wall_repel"}


@dataclass(frozen=True)
class Shifting:
    """Particle shifting after the correction (``kernels/shifting.py``); radii and lengths in l0."""

    coefficient: float  # 0 = off
    radius: float  # l0
    r: float
    n: int
    cap: float  # l0
    surface: float  # eigenvalue below which no shift
    tangential: float  # eigenvalue below which tangential only
    velocity: bool

    FROM = {"coefficient": "shifting", "radius": "shift_radius", "r": "shift_r", "n": "shift_n",
            "cap": "shift_cap", "surface": "shift_surface", "tangential": "shift_tangential",
            "velocity": "shift_velocity"}

    @property
    def enabled(self) -> bool:
        return self.coefficient > 0.0


@dataclass(frozen=True)
class LinearSolver:
    """The preconditioned CG of the pressure solve."""

    precond: str
    omega: float  # 0 = auto (PressureSystem.omega)
    cg_tol: float
    cg_max_iter: int
    cg_path: str = "auto"  # auto, serial or parallel
    deflation: bool = True  # coarse space of cell aggregates (SSOR, serial path)
    deflation_cell: float = 0.0  # l0, side of the coarse cells; 0 = re_lap

    FROM = {"precond": "precond", "omega": "omega", "cg_tol": "cg_tol", "cg_max_iter": "cg_max_iter",
            "cg_path": "cg_path", "deflation": "deflation", "deflation_cell": "deflation_cell"}


@dataclass(frozen=True)
class Collision:
    """The collision model (a stabiliser)."""

    enabled: bool
    distance: float  # l0
    restitution: float
    wall_distance: float = 0.0  # l0, of fluid-wall pairs; 0 = distance

    FROM = {"enabled": "collision", "distance": "collision_distance", "restitution": "restitution",
            "wall_distance": "collision_wall_distance"}

    @property
    def wall(self) -> float:
        """l0, the fluid-wall pairs' distance: ``wall_distance``, or ``distance`` where it is 0."""
        return self.wall_distance or self.distance

    @property
    def reach(self) -> float:
        """l0, the farthest pair the model acts on (the list radius it needs)."""
        return max(self.distance, self.wall)


@dataclass(frozen=True)
class TimeStep:
    """A fixed time step or the CFL-adaptive one (``tmps.timestep``)."""

    dt: float | str  # s, or "auto"
    courant: float
    dt_max: float  # s
    courant_speed: str = "u_ref"  # u_ref or u_max
    dt_growth: float = 1.02  # largest dt_{n+1} / dt_n with courant_speed = u_max

    FROM = {"dt": "dt", "courant": "courant", "dt_max": "dt_max", "courant_speed": "courant_speed",
            "dt_growth": "dt_growth"}


@dataclass(frozen=True)
class OutputCadence:
    """Simulated-time cadences of the series and the snapshots (s)."""

    series_every: float
    snapshot_every: float

    FROM = {"series_every": "series_every", "snapshot_every": "snapshot_every"}


@dataclass(frozen=True)
class BackendSettings:
    """Taichi settings that need their own process (``tmps.backend``)."""

    precision: str
    threads: int  # 0 = Taichi's default
    fast_math: bool = True  # LLVM fast-math (tmps/backend.py)

    FROM = {"precision": "precision", "threads": "threads", "fast_math": "fast_math"}


def _group(cls, values: Mapping[str, Any]):
    return cls(**{f: values[name] for f, name in cls.FROM.items()})


@dataclass(frozen=True)
class Numerics:
    """Discretisation and solver settings, one frozen group per concern."""

    radii: Radii
    surface: SurfaceRule
    pressure: PressureEquation
    solver: LinearSolver
    collision: Collision
    time: TimeStep
    outputs: OutputCadence
    backend: BackendSettings
    tension: Tension
    shifting: Shifting

    @property
    def l0(self) -> float:
        """Particle spacing (m)."""
        return self.radii.l0

    @property
    def re_max(self) -> float:
        """Largest interaction radius, in l0: sizes the wall layers and the neighbour list."""
        r = self.radii
        return max(r.re_pnd, r.re_grad, r.re_lap, r.re_visc, self.surface.quad_outer,
                   self.shifting.radius if self.shifting.enabled else 0.0)


GROUPS = {"radii": Radii, "surface": SurfaceRule, "pressure": PressureEquation, "solver": LinearSolver,
          "collision": Collision, "time": TimeStep, "outputs": OutputCadence, "backend": BackendSettings,
          "tension": Tension, "shifting": Shifting}


# common parameters added after some callers built their flat mappings: their defaults fill a mapping
# that lacks them
NEWER_COMMON = ("wall_normal", "gradient_stiffness", "stiffness_cap", "gradient_core", "stiffness_walls", "stiffness_wall_cap", "stiffness_wall_repel", "collision_wall_distance", "gradient_dummies", "gradient_lambda_min", "gradient_centre", "gradient_lambda_sum", "shifting", "shift_radius", "shift_r", "shift_n",
                "shift_cap", "shift_surface", "shift_tangential", "shift_velocity")


def physics_from(values: Mapping[str, Any], sigma: float = 0.0) -> Physics:
    return Physics(rho=values["rho"], nu=values["nu"], gravity=(0.0, -values["g"]), sigma=sigma)


def numerics_from(values: Mapping[str, Any], re_st: float = 0.0) -> Numerics:
    """The groups from resolved flat values; ``re_st`` (l0) is 0 without surface tension."""
    values = {**{name: p.default for name, p in SURFACE_TENSION.items()},
              **{name: COMMON[name].default for name in NEWER_COMMON}, **values, "re_st": re_st}
    return Numerics(**{name: _group(cls, values) for name, cls in GROUPS.items()})
