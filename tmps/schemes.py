"""Named schemes: one frozen bundle of every physics switch.

A scheme is the physical model of a run: which weight function, pressure
gradient, free-surface and wall condition, source term, stabilisers and
surface-tension model the stages use.  Scenes choose a scheme by name
(``scheme``, default ``tmps``; a preset may name another); they never set a
switch.  ``--scheme NAME`` (or ``--set scheme=NAME``, ``tmps.run(...,
scheme=NAME)``) picks one for a run.  ``--set SWITCH=VALUE`` still overrides a
single switch, as an experiment: ``tmps params`` lists the switches apart, and
the manifest records the scheme, every resolved switch and which ones differ
from the scheme (``describe``).

A scene may still set physical parameters (geometry, nu, sigma, g) and
numerical ones that are not switches (l0, radii, Courant number, solver
tolerance).

The schemes (each one's ``doc`` says what it conserves, what it was checked on
and where it is known to fail; docs/method.md has the stage x scheme table):

    tmps       the default of every scene: today the classic bundle below.
    paper2004  Tanaka, Mukai and Taruya (2004) as published: p = 0 on the
               particles judged at the free surface, the p_hat = min gradient
               (Koshizuka and Oka 1996), the chord surface tension (eqs. 8-14).
               Kept so the paper's figures can be reproduced.
    classic    the project's earlier global default (space potential particles,
               the momentum-conserving sum gradient, re/r - 1 in every stage,
               csf surface tension at an eighth of the capillary step): the
               earlier hydrostatic, dam-break, draining-tank and droplet model.
    smooth     ``classic`` with the smooth weight 1 - r^2/re^2 in every stage:
               the U-tube and slosh model.
    soft       regularised with a bounded pair factor in the gradient: the slow-flow
               model of the U-tube and the slosh.
    regularised  the sum gradient on the smooth weight plus a regulariser of particle
               order that does not scale with the pressure, walls by the Neumann
               condition: the base of soft.
    soft_walls soft with the regulariser at the walls, a singular core and the fluid
               pairs' collision at 0.75 l0: the best candidate for tmps so far, not
               yet the default (its ``doc`` says where it fails).

``classic`` and ``smooth`` reproduce the earlier per-scene models bit for bit
(``benchmarks/same_outputs.py`` runs its cases under them), so a later change
can be checked against them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

# Every parameter a scheme sets, in the order ``tmps params`` lists them.  A run's value of each
# comes from its scheme unless ``--set`` overrides it (an experiment, recorded in the manifest).
SWITCHES = ("weight", "gradient_weight", "gradient", "gradient_stiffness", "stiffness_cap", "stiffness_walls",
            "stiffness_wall_cap", "stiffness_wall_repel", "gradient_core", "free_surface", "wall_pressure", "wall_normal", "source", "surface_rule", "collision",
            "collision_distance", "collision_wall_distance", "clamp_negative", "freeze_surface", "st_model",
            "csf_curvature", "capillary_factor")
# Candidates measured for the tmps scheme that no scheme uses (benchmarks/results/scheme/FINDINGS_candidates.md):
# ordinary parameters, off by default, that ``tmps params`` lists apart as experimental
EXPERIMENTAL = ("gradient_dummies", "gradient_lambda_min", "gradient_centre", "gradient_lambda_sum", "shifting",
                "shift_radius", "shift_r", "shift_n", "shift_cap", "shift_surface", "shift_tangential",
                "shift_velocity")

# the project's earlier global default, the base the other bundles are written against
_CLASSIC = {
    "weight": "classic", "gradient_weight": "classic", "gradient": "sum", "gradient_stiffness": 0.0,
    "stiffness_cap": 0.0, "stiffness_walls": "none", "stiffness_wall_cap": 0.0, "stiffness_wall_repel": False, "gradient_core": 0.0, "free_surface": "spp", "wall_normal": "fluid",
    "wall_pressure": "solve", "source": "mixed", "surface_rule": "and", "collision": True, "collision_distance": 0.5,
    "collision_wall_distance": 0.0,
    "clamp_negative": True, "freeze_surface": False,
    "st_model": "csf", "csf_curvature": "corrected", "capillary_factor": 0.125,
}


@dataclass(frozen=True)
class Scheme:
    """One physical model: a name, every switch's value, and its documentation."""

    name: str
    summary: str  # one line, for ``tmps params`` and error messages
    switches: Mapping[str, Any]
    doc: str = field(default="", repr=False)  # conserves / checked on / known to fail

    def __post_init__(self):
        missing = [s for s in SWITCHES if s not in self.switches]
        extra = [s for s in self.switches if s not in SWITCHES]
        if missing or extra:
            raise ValueError(f"scheme {self.name!r}: switches missing {missing}, unknown {extra}")
        object.__setattr__(self, "switches", MappingProxyType(dict(self.switches)))


CLASSIC = Scheme(
    "classic", "spp surface, sum gradient, re/r - 1 everywhere, csf tension (the earlier global default)",
    _CLASSIC, doc="""
    Conserves: momentum (the sum gradient's pair forces are equal and opposite); a still
    tank stays still (docs/validation.md, "Hydrostatic tank", the still-tank table).
    Checked on: the still tank, the dam break against Martin and Moyce, the draining tank
    against Torricelli (docs/validation.md, each case's section), the droplet's Laplace
    pressure (docs/method.md, "Choices and their reasons", st_model).
    Known to fail: slow flows freeze, since the sum gradient with the singular weight is a
    pair potential of strength p, a yield stress of about 0.1 p (the U-tube stops 5 mm off
    level at 2 and 1 mm; the slosh stops after 0.6 s); csf needs dt at 1/8 of the
    capillary limit (benchmarks/results/free_surface/FINDINGS_slow_flows.md,
    FINDINGS_csf_drop.md).""")

SMOOTH = Scheme(
    "smooth", "classic with the smooth weight 1 - r^2/re^2 in every stage (the earlier slow-flow model)",
    {**_CLASSIC, "weight": "paper", "gradient_weight": "paper"}, doc="""
    Conserves: momentum, as classic.
    Checked on: the U-tube and the slosh: both swing at their textbook periods
    (docs/validation.md, "Classroom experiments").
    Known to fail: still water convects; the slosh's amplitude decays about twenty times
    faster than water's own damping in that tank (docs/method.md, "Schemes: the physical
    model by name").""")

PAPER2004 = Scheme(
    "paper2004", "Tanaka, Mukai and Taruya (2004): p = 0 surface, p_hat = min gradient, chord tension",
    {**_CLASSIC, "free_surface": "dirichlet", "gradient": "pmin", "st_model": "chord", "capillary_factor": 1.0},
    doc="""
    The paper's model.  Weights: re/r - 1 (Koshizuka and Oka 1996) in every stage, our
    reading (the paper's eq. 1 prints 1 - r^2/re^2; docs/method.md says why).
    Conserves: neither momentum nor energy: within re_grad of a p = 0 particle the p_hat
    gradient's pair forces have no reaction.
    Checked on: the pipe's column (peaks and period against the paper's Fig. 9), the
    square drop's rounding at 100 times water's viscosity.
    Known to fail: heats still water (docs/validation.md, "Hydrostatic tank", the still-tank
    table); a noisy column pressure (docs/validation.md, "The paper's case"); a drop of water
    at water's viscosity heats up and breaks apart within a few hundredths of a second
    (docs/method.md, "Choices and their reasons", st_model); its Laplace-pressure refinement
    moves with the round-off, so its test's margin comes from twins of both compilations
    (tests/test_surface_tension.py).""")

REGULARISED = Scheme(
    "regularised", "a candidate for tmps: sum gradient, smooth weight plus a 20 Pa regulariser, Neumann walls, spp, csf",
    {**_CLASSIC, "gradient_weight": "paper", "gradient_stiffness": 1.0, "stiffness_cap": 20.0,
     "wall_pressure": "neumann", "wall_normal": "wall"},
    doc="""
    The pressure gradient is the sum form with the smooth weight 1 - r^2/re^2 (no yield
    stress of order p, so slow flows swing) plus a regulariser of particle order that does not
    scale with p: the share s = min(p, 20 Pa) of the pressure acts through the classic weight
    re/r - 1 between fluid particles (a pair potential of at most 20 Pa, about rho g l0 at
    2 mm), the rest p - s through the smooth one, so the gradient stays consistent on the
    lattice and every pair force stays equal and opposite (kernels/correction.py).  The other
    stages keep re/r - 1 (with the smooth weight there too, a drop of water heats up: kinetic
    energy 12 % of its surface energy at R = 10 l0, and the Laplace pressure is 17 % high at
    30 l0).  Walls enter through the Neumann condition, each wall particle with its own normal
    (kernels/pressure.py), so the first step carries the whole weight.  Space potential
    particles at the free surface; csf surface tension at an eighth of the capillary step.
    Conserves: momentum (every pair force is antisymmetric; the walls' are external).
    Checked on: the scheme targets table (benchmarks/results/scheme/targets_*.md, made by
    benchmarks/scheme_targets.py): the still tank, the U-tube, the slosh, the pipe, the drop,
    the dam break, the draining tank and the vessels.
    Known to fail (targets_regularised.md and the test suite run on it, where each figure
    is): the slosh decays too fast and swings fast; the U-tube damps harder than soft; the
    vessels settle above the level that conserves the volume; the still tank's start-up
    stirs it and leaves its water higher in potential energy than the lattice it started
    from; the Neumann walls let particles through the far corner of the dam break at
    l0 = 4 mm; the elliptic drop of water (R = 10 l0) gains amplitude; at the paper's
    spacing the pipe throws particles out of its top.  So it is not the default.""")

SOFT = Scheme(
    "soft", "regularised with the bounded Wendland pair factor in the gradient (the slow-flow model)",
    {**REGULARISED.switches, "gradient_weight": "wendland"},
    doc="""
    ``regularised`` with the pressure gradient's weight w = q^2 (1 - q)^3 (its pair factor
    w / r^2 = (1 - q)^3 / re^2 is SPH's Wendland C2 gradient; kernels/weight.py).  Why: the
    sum gradient's pair potential of strength p is, with a singular pair factor (1/r^2 for
    the smooth weight, re/r^3 for the classic one), a stiff elastic lattice; a slow flow
    shears that lattice and loses its energy to it.  Evidence: the slosh's decay is the same
    0.65-1.0 1/s with nu = 0, nu = 1e-5, half the step or half the spacing, and falls to
    0.36 1/s with the bounded pair factor alone; the classic weight's stiffer lattice decays
    at 1.6 1/s (benchmarks/results/scheme/FINDINGS_candidates.md, third pass).
    Conserves: momentum, as regularised.
    Checked on: the U-tube at 1 mm (every scheme target met) and the slosh
    (benchmarks/results/scheme/targets_soft.md; docs/validation.md, "Classroom experiments").
    Known to fail: the still tank convects, slowly and growing after the first second and a
    half; with a regulariser cap of 30 Pa in place of 20 the still tank holds but the
    draining tank collapses, the vessels settle off level and the pipe's column pressure is
    noisy (benchmarks/results/scheme/FINDINGS_candidates.md).  So it is the model of the
    slow-flow scenes (u_tube, slosh), not the default.""")

SOFT_WALLS = Scheme(
    "soft_walls", "soft with a repulsive 2 Pa regulariser at the walls, a 0.5 l0 core and the fluid pairs' "
    "collision at 0.75 l0 (the candidate for tmps)",
    {**SOFT.switches, "stiffness_walls": "all", "stiffness_wall_cap": 2.0, "stiffness_wall_repel": True,
     "gradient_core": 0.5, "collision_distance": 0.75, "collision_wall_distance": 0.5},
    doc="""
    ``soft`` plus three pieces, each for one scene that soft fails (benchmarks/results/scheme/
    FINDINGS_candidates.md, fourth to sixth passes):
    - the still tank: the regulariser's share on the fluid-wall pairs too (``stiffness_walls =
      all``), capped at 2 Pa there and clipped at 0 (``stiffness_wall_repel``).  With the share
      between fluid particles alone, a particle next to a wall is pushed toward it by the
      share's incomplete lattice sum, and the still tank convects, growing after 1.5 s; with it,
      the share's sum is complete at a wall as in the bulk.  The cap keeps the wall particles'
      corrugation (a stiff pair potential that a slow flow rubs on) small; the clip keeps a
      Neumann wall particle's negative pressure off the steep classic factor, where it drew fluid
      onto the draining tank's outlet walls.
    - the draining tank: a singular core below 0.5 l0 on the bounded pair factor
      (``gradient_core``), so that two particles driven together in the outlet slot are repelled
      without bound; and the collision model at 0.75 l0 between fluid particles, which raises the
      discharge coefficient (0.54 -> 0.59), while the fluid-wall pairs keep 0.5 l0: at 0.75 l0
      those damp the U-tube and the slosh.
    Conserves: momentum between fluid particles (every pair force antisymmetric; the walls' are
    external).
    Checked on: benchmarks/results/scheme/targets_soft_walls.md (two twins of each cheap case, the
    pipe's refinement at 2, 1.38, 1.0 and 0.69 mm): every still-tank target, the U-tube at 1 mm, the draining tank's
    C_d, the dam break, the drop of water.
    Known to fail (the same table, where each figure is): the slosh decays at 0.37 1/s and swings
    3 % fast (soft: 0.365 1/s); the U-tube damps more than soft (0.67 against 0.56 1/s at
    1 mm); the pipe's column pressure noise is 19 Pa at 2 mm (target 15), and its column's first
    swing grows with refinement (first peak 82.4 -> 86.6 mm from 1.0 to 0.69 mm, toward the
    frictionless U-tube's 88 mm), where paper2004's settles within 2.4 %; the Laplace pressure
    is 7.5 % high at R = 30 l0 (classic 7.2 %); the draining tank's jet is at 0.899-0.901 of
    Torricelli's speed (target 0.9).  So it is not yet the default: on the slosh, the U-tube, the
    pipe's convergence and the Laplace pressure it is behind the scene's earlier model.""")

# the default: the classic bundle, until a candidate (``soft_walls`` is the best so far) is at least as good as
# each scene's earlier model on every row of the scheme targets table (benchmarks/results/scheme/)
TMPS = Scheme("tmps", "the default of every scene: " + CLASSIC.summary, _CLASSIC, doc=CLASSIC.doc)

SCHEMES: dict[str, Scheme] = {s.name: s for s in (TMPS, PAPER2004, CLASSIC, SMOOTH, REGULARISED, SOFT, SOFT_WALLS)}
DEFAULT = "tmps"


def get(name: str) -> Scheme:
    """The scheme called ``name``; a ValueError names the known ones."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"scheme {name!r} is not one of {', '.join(SCHEMES)}") from None


def describe(values: Mapping[str, Any]) -> dict[str, Any]:
    """The manifest's record of a run's model: its scheme, every resolved switch, and the
    switches a ``--set`` moved away from the scheme (``overridden``: name -> [scheme's, run's])."""
    scheme = get(values.get("scheme", DEFAULT))
    resolved = {s: values[s] for s in SWITCHES if s in values}
    moved = {s: [scheme.switches[s], v] for s, v in resolved.items() if v != scheme.switches[s]}
    return {"name": scheme.name, "switches": resolved, "overridden": moved}
