"""The cell-grid Verlet list equals a brute-force O(N^2) search."""

import numpy as np
import pytest
from helpers import lattice_block, scene_from_particles

from tmps.geometry import ParticleSet
from tmps.kinds import FLUID, WALL
from tmps.stepper import Solver


def brute_force(pos, active_rows, r):
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return [set(np.nonzero(d[i] < r)[0]) if active_rows[i] else set() for i in range(len(pos))]


def short_lists(nl):
    start, nbr = (f.to_numpy() for f in nl.within(nl.r_short - nl.skin))
    return [nbr[start[i]:start[i + 1]] for i in range(nl.n)]


def check_lists(particles, **values):
    solver = Solver(scene_from_particles(particles, **values))
    solver.initialise()
    got = [set(a.tolist()) for a in solver.nl.host_lists()]
    want = brute_force(particles.pos, np.isin(particles.kind, (FLUID, WALL)), solver.const.r_list)
    assert got == want
    # every list is free of duplicates
    assert all(len(a) == len(set(a.tolist())) for a in solver.nl.host_lists())
    check_short_lists(solver, particles.pos)


def check_short_lists(solver, pos):
    """The short list (the stages of reach re_pnd, re_visc, collision) holds the j within
    r_short, in the order of the full list, so those stages sum the same terms in the same order."""
    nl = solver.nl
    assert nl.r_short is not None and nl.r_short < nl.r_list
    for full, short in zip(nl.host_lists(), short_lists(nl)):
        assert np.array_equal(short, [j for j in full if j in set(short.tolist())])  # same order
    want = brute_force(pos, solver.state.kind.to_numpy() <= 1, nl.r_short)
    assert [set(a.tolist()) for a in short_lists(nl)] == want
    # within() hands the short list only to reaches it covers for a whole skin
    assert nl.within(nl.r_short - nl.skin)[1] is nl.nbr_s and nl.within(nl.r_short)[1] is nl.nbr
    check_close_lists(solver, pos)


def rows(nl, r):
    start, nbr = (f.to_numpy() for f in nl.within(r))
    return [nbr[start[i]:start[i + 1]] for i in range(nl.n)]


def check_close_lists(solver, pos):
    """The close list (the collision's, r_close = collision distance + skin) holds the j within
    r_close, in the order of the short list; within() hands it only to reaches it covers for a
    whole skin."""
    nl = solver.nl
    assert solver.num.collision.enabled and nl.r_close is not None and nl.r_close < nl.r_short
    close = rows(nl, nl.r_close - nl.skin)
    for short, cut in zip(short_lists(nl), close):
        assert np.array_equal(cut, [j for j in short if j in set(cut.tolist())])  # same order
    assert [set(a.tolist()) for a in close] == brute_force(pos, solver.state.kind.to_numpy() <= 1, nl.r_close)
    assert nl.within(nl.r_close - nl.skin)[1] is nl.nbr_c and nl.within(nl.r_close)[1] is nl.nbr_s


@pytest.mark.parametrize("lattice", ["staggered", "square"])
@pytest.mark.slow
def test_neighbour_lists_equal_brute_force_on_lattice(lattice):
    check_lists(lattice_block(lattice, 1e-3, 0.03, 0.02), l0=1e-3, lattice=lattice)


@pytest.mark.slow
def test_neighbour_lists_equal_brute_force_on_random_positions():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0.0, 0.02, size=(900, 2))
    kind = rng.choice([0, 0, 0, 1, 2], size=900).astype(np.int8)
    check_lists(ParticleSet(pos=pos, vel=np.zeros_like(pos), kind=kind), l0=1e-3)


def moved_block(seed):
    """A 20 x 20 mm staggered block whose particles then move by 0.4 l0 (rms), more than skin/2:
    (its particles, the solver after the rebuild that move triggered, the moved positions)."""
    p = lattice_block("staggered", 1e-3, 0.02, 0.02)
    solver = Solver(scene_from_particles(p, l0=1e-3))
    solver.initialise()
    moved = p.pos + np.random.default_rng(seed).normal(scale=0.4e-3, size=p.pos.shape)
    solver.state.pos.from_numpy(moved)
    assert solver.nl.update(solver.state.pos, solver.state.kind)
    return p, solver, moved


@pytest.mark.slow
def test_neighbour_list_rebuilds_after_skin_is_used_up():
    """Moving particles by more than skin/2 triggers a rebuild that equals brute force."""
    p, solver, moved = moved_block(2)
    got = [set(a.tolist()) for a in solver.nl.host_lists()]
    assert got == brute_force(moved, np.isin(p.kind, (FLUID, WALL)), solver.const.r_list)


@pytest.mark.slow
def test_short_list_is_rebuilt_with_the_full_one_and_restored_from_a_checkpoint():
    """After a rebuild the short and close lists are cut again; a restored list gives the same ones."""
    p, solver, moved = moved_block(3)
    check_short_lists(solver, moved)
    saved = solver.nl.dump()
    before = short_lists(solver.nl)
    other = Solver(scene_from_particles(p, l0=1e-3))
    other.nl.restore(saved)
    assert all(np.array_equal(a, b) for a, b in zip(short_lists(other.nl), before))
    r = solver.nl.r_close - solver.nl.skin  # and the close list
    assert all(np.array_equal(a, b) for a, b in zip(rows(other.nl, r), rows(solver.nl, r)))


def drifting_block(seed):
    """A staggered 20 x 20 mm block whose fluid particles drift at 0.2 m/s in random directions."""
    p = lattice_block("staggered", 1e-3, 0.02, 0.02)
    solver = Solver(scene_from_particles(p, l0=1e-3))
    angle = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, size=len(p.pos))
    vel = 0.2 * np.stack([np.cos(angle), np.sin(angle)], axis=1) * (p.kind == FLUID)[:, None]
    return p, solver, vel


def walk(solver, p, vel, dt, steps, lead):
    """Move the particles steps times by dt vel, refreshing the list as the stepper does; after each
    refresh check the list holds every pair within re_max of the current positions (a superset).
    Returns the number of builds."""
    nl, kind = solver.nl, solver.state.kind
    solver.state.vel.from_numpy(vel)
    pos = p.pos.copy()
    solver.state.pos.from_numpy(pos)
    nl.build(solver.state.pos, kind, *((solver.state.vel, dt) if lead else ()))
    re_max = nl.r_list - nl.skin
    for _ in range(steps):
        pos = pos + dt * vel
        solver.state.pos.from_numpy(pos)
        nl.update(solver.state.pos, kind, *((solver.state.vel, dt) if lead else ()))
        want = brute_force(pos, np.isin(p.kind, (FLUID, WALL)), re_max)
        got = [set(a.tolist()) for a in nl.host_lists()]
        assert all(w <= g for w, g in zip(want, got))
    return nl.builds


@pytest.mark.slow
def test_a_led_list_holds_every_pair_within_reach_and_is_built_less_often():
    """The lead (a build at x + 2 dt u, shortened to 0.45 skin) keeps the Verlet guarantee, checked
    against brute force after every step, and a drift of 0.2 skin per step that needs a build every
    3 steps with the reference at x needs one every 5 with the lead."""
    p, solver, vel = drifting_block(4)
    dt = 0.2 * solver.nl.skin / 0.2  # the particles move 0.2 skin a step
    plain = walk(solver, p, vel, dt, 12, lead=False)
    solver.nl.builds = 0
    led = walk(solver, p, vel, dt, 12, lead=True)
    assert plain == 1 + 12 // 3  # the build at start, then every third step (0.6 skin >= skin/2)
    assert led == 1 + 12 // 5  # the reference 0.4 skin ahead: the list lasts 0.9 skin, 5 steps
