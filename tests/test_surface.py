"""Free-surface judgement on a still block (paper III.4)."""

import numpy as np
from helpers import lattice_block, scene_from_particles

from tmps.stepper import Solver

L0 = 1e-3


def flags(particles, rule):
    solver = Solver(scene_from_particles(particles, l0=L0, surface_rule=rule))
    solver.initialise()
    return solver.state.surface.to_numpy().astype(bool)


def depth_from_edge(pos):
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    return np.min(np.concatenate([pos - lo, hi - pos], axis=1), axis=1)


def test_still_block_surface_is_its_outer_layers_only():
    """Both rules flag the outer layer of a perfect block and nothing deeper than 2.1 l0."""
    p = lattice_block("staggered", L0, 0.03, 0.03)
    depth = depth_from_edge(p.pos)
    for rule in ("density", "and"):
        f = flags(p, rule)
        assert f[depth < 0.5 * L0].all(), rule
        assert not f[depth > 2.1 * L0].any(), rule


def test_paper_rule_misjudges_fewer_interior_particles_than_classic_rule():
    """Jitter the block by 0.05 l0: the classic rule n* < 0.97 n0 flags interior
    particles (the misjudgement the paper fixes); the paper's rule, which needs a
    sparse annulus quadrant as well, flags fewer (measured: 30 against 175 of
    1152 interior particles; the annulus quadrants hold only ~10.5 particles on
    this lattice, so the threshold 8 is itself sensitive to jitter)."""
    p = lattice_block("staggered", L0, 0.04, 0.04)
    rng = np.random.default_rng(3)
    p.pos = p.pos + rng.normal(scale=0.05 * L0, size=p.pos.shape)
    interior = depth_from_edge(p.pos) > 4.0 * L0
    classic, paper = flags(p, "density"), flags(p, "and")
    assert classic[interior].sum() > 0
    assert paper[interior].sum() < classic[interior].sum()
    # both still find the outer layer
    edge = depth_from_edge(p.pos) < 0.3 * L0
    assert paper[edge].mean() > 0.9 and classic[edge].mean() > 0.9
