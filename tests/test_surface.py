"""Free-surface judgement on a still block (paper III.4)."""

import numpy as np
import pytest
from helpers import lattice_block, scene_from_particles

from tmps.kinds import DEACTIVATED, FLUID, WALL
from tmps.stepper import Solver

L0 = 1e-3


def flags(particles, rule, **values):
    solver = Solver(scene_from_particles(particles, l0=L0, surface_rule=rule, **values))
    solver.initialise()
    return solver.state.surface.to_numpy().astype(bool)


def depth_from_edge(pos):
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    return np.min(np.concatenate([pos - lo, hi - pos], axis=1), axis=1)


@pytest.mark.slow
def test_still_block_surface_is_its_outer_layers_only():
    """Both rules flag the outer layer of a perfect block and nothing deeper than 2.1 l0."""
    p = lattice_block("staggered", L0, 0.03, 0.03)
    depth = depth_from_edge(p.pos)
    for rule in ("density", "and"):
        f = flags(p, rule)
        assert f[depth < 0.5 * L0].all(), rule
        assert not f[depth > 2.1 * L0].any(), rule


@pytest.mark.slow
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


# -- the quadrant rule alone (surface_rule = quadrant) -------------------------------
# the quadrant rule once put axis neighbours only into (+,+), (+,-), (-,+) and let round-off decide the
# ring at r_out = 4 l0, flagging 216 of 525 staggered and all square interior particles (now fixed)


@pytest.mark.parametrize("lattice", ["staggered", "square"])
@pytest.mark.slow
def test_quadrant_rule_flags_the_outer_layer_of_a_still_block(lattice):
    p = lattice_block(lattice, L0, 0.03, 0.03)
    f = flags(p, "quadrant", lattice=lattice)
    assert f[depth_from_edge(p.pos) < 0.5 * L0].all()


@pytest.mark.parametrize("lattice", ["staggered", "square"])
@pytest.mark.slow
def test_quadrant_rule_flags_no_particle_deeper_than_the_annulus_reach(lattice):
    """A particle deeper than quad_outer = 4 l0 has a full annulus in every quadrant."""
    p = lattice_block(lattice, L0, 0.03, 0.03)
    f = flags(p, "quadrant", lattice=lattice)
    assert not f[depth_from_edge(p.pos) > 4.0 * L0].any()


def quadrant_would_flag(pos, i, r_in, r_out, quad_min):
    """The annulus test of surface.py for particle i, in numpy, over all particles."""
    x = pos - pos[i]
    r2 = np.sum(x**2, axis=1)
    m = (r2 >= r_in**2) & (r2 < r_out**2)
    q = [np.sum(m & (x[:, 0] >= 0) & (x[:, 1] >= 0)), np.sum(m & (x[:, 0] >= 0) & (x[:, 1] < 0)),
         np.sum(m & (x[:, 0] < 0) & (x[:, 1] < 0)), np.sum(m & (x[:, 0] < 0) & (x[:, 1] >= 0))]
    return min(q) <= quad_min


@pytest.mark.slow
def test_with_the_quadrant_rule_wall_particles_use_the_density_rule():
    """In a 30 x 20 mm tank (l0 = 1 mm): every wall particle's flag is n* < beta n0.
    The annulus test would flag most of them (the dummy layers end one
    number-density radius below the deepest wall particle), which is why the
    rule exempts them; the fluid's top row is flagged."""
    from test_solver import small_tank

    solver = Solver(small_tank(surface_rule="quadrant"))
    solver.initialise()
    z = solver.state.host()
    c, rule = solver.const, solver.num.surface
    wall, fluid = z["kind"] == WALL, z["kind"] == FLUID
    assert np.array_equal(z["surface"][wall], z["n"][wall] < rule.beta * c.n0_pnd)
    active = z["kind"] != DEACTIVATED
    pos = z["pos"][active]
    idx = np.nonzero(wall[active])[0]
    by_annulus = np.array([quadrant_would_flag(pos, i, c.r_quad_inner, c.r_quad_outer, rule.quad_min) for i in idx])
    assert by_annulus.sum() > 0.5 * len(idx) > z["surface"][wall].sum()  # measured 212 of 326 against 16
    y = z["pos"][:, 1]
    top = fluid & (y > y[fluid].max() - 0.5 * L0)
    assert top.sum() >= 25 and z["surface"][top].all()
