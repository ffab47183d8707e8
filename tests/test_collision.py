"""The collision kernel (tmps/kernels/collision.py) on hand-built pairs.

Each case is a pair of particles far from every other pair, with a
neighbour list written by hand (CSR: each particle lists its partner only),
so the expected velocity change follows from the docstring's formula alone:
    du_i = -(1 + e)/2 v_n e_ij   if r_ij < r_col and v_n = (u_i - u_j) . e_ij > 0.
"""

import numpy as np
import pytest
import taichi as ti

from tmps.kernels.collision import collision_velocity
from tmps.kinds import FLUID, WALL

L0 = 1e-3
R_COL = 0.5 * L0
E = 0.2  # restitution (the default)


def collide(pos, vel, kind, restitution=E, r_col=R_COL, r_col_wall=R_COL):
    """dvel from collision_velocity for particles paired (0, 1), (2, 3), ..."""
    n = len(pos)
    f_pos, f_vel, f_dvel = (ti.Vector.field(2, ti.f64, n) for _ in range(3))
    f_kind, start, nbr = ti.field(ti.i32, n), ti.field(ti.i32, n + 1), ti.field(ti.i32, n)
    f_pos.from_numpy(np.asarray(pos, dtype=np.float64))
    f_vel.from_numpy(np.asarray(vel, dtype=np.float64))
    f_kind.from_numpy(np.asarray(kind, dtype=np.int32))
    start.from_numpy(np.arange(n + 1, dtype=np.int32))
    nbr.from_numpy(np.arange(n, dtype=np.int32) ^ 1)  # 0 <-> 1, 2 <-> 3, ...
    collision_velocity(f_pos, f_vel, f_kind, start, nbr, r_col, r_col_wall, restitution, f_dvel)
    return f_dvel.to_numpy()


def pair(centre, angle, dist, u_i, u_j):
    """Positions of a pair at distance ``dist`` (m) along ``angle`` (i at centre) and their velocities."""
    e = np.array([np.cos(angle), np.sin(angle)])
    return [centre, centre + dist * e], [u_i, u_j], e


@pytest.mark.parametrize("restitution", [0.0, 0.2, 1.0])
def test_approaching_pair_closer_than_r_col_gets_the_inelastic_collision_change(restitution):
    rng = np.random.default_rng(11)
    pos, vel, es = [], [], []
    for k in range(8):  # random directions, distances below r_col, velocities with a tangential part
        angle = rng.uniform(0, 2 * np.pi)
        e = np.array([np.cos(angle), np.sin(angle)])
        t = np.array([-e[1], e[0]])
        u_i = rng.uniform(0.1, 1.0) * e + rng.uniform(-1, 1) * t + rng.uniform(-1, 1, 2)
        u_j = u_i - rng.uniform(0.05, 2.0) * e + rng.uniform(-1, 1) * t  # (u_i - u_j) . e > 0
        p, v, _ = pair(np.array([0.1 * k, 0.0]), angle, rng.uniform(0.05, 0.95) * R_COL, u_i, u_j)
        pos += p
        vel += v
        es.append(e)
    vel, pos = np.array(vel), np.array(pos)
    du = collide(pos, vel, [FLUID] * len(pos), restitution)
    for k in range(len(es)):
        i, j = 2 * k, 2 * k + 1
        # e_ij from the stored positions, as the kernel computes it (the pair is 1e-5 m
        # apart at 0.1 m from the origin: the analytic direction differs by ~1e-11)
        e = (pos[j] - pos[i]) / np.linalg.norm(pos[j] - pos[i])
        assert e @ es[k] > 1 - 1e-9
        v_n = (vel[i] - vel[j]) @ e
        assert v_n > 0
        np.testing.assert_allclose(du[i], -0.5 * (1 + restitution) * v_n * e, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(du[i] + du[j], 0.0, atol=1e-15)  # equal masses: momentum conserved
        u_i, u_j = vel[i] + du[i], vel[j] + du[j]
        assert (u_i - u_j) @ e == pytest.approx(-restitution * v_n, rel=1e-12, abs=1e-15)  # v_n -> -e v_n
        t = np.array([-e[1], e[0]])
        assert (u_i - u_j) @ t == pytest.approx((vel[i] - vel[j]) @ t, rel=1e-12, abs=1e-15)  # no friction


def test_separating_and_distant_pairs_get_nothing():
    e = np.array([1.0, 0.0])
    pos, vel = [], []
    cases = [
        (0.3 * R_COL, -e, e),  # close, separating (j lies at +e from i): v_n = -2 < 0
        (0.3 * R_COL, 0.3 * np.array([0.0, 1.0]), np.zeros(2)),  # close, moving tangentially: v_n = 0
        (1.01 * R_COL, e, -e),  # approaching (v_n = +2) but just beyond r_col
        (2.0 * R_COL, 5 * e, -5 * e),  # fast, far
    ]
    for k, (d, u_i, u_j) in enumerate(cases):
        p, v, _ = pair(np.array([0.1 * k, 0.0]), 0.0, d, u_i, u_j)
        pos += p
        vel += v
    du = collide(pos, vel, [FLUID] * len(pos))
    assert np.all(du == 0.0)


def test_a_wall_particle_counts_as_a_particle_at_rest():
    """Fluid i approaching wall j (u_j = 0): du_i = -(1 + e)/2 (u_i . e) e; the wall does not move."""
    angle = 0.7
    u_i = np.array([np.cos(angle), np.sin(angle)]) * 0.8 + np.array([0.3, -0.1])
    p, v, _ = pair(np.zeros(2), angle, 0.4 * R_COL, u_i, np.zeros(2))
    e = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    du = collide(p, v, [FLUID, WALL])
    v_n = u_i @ e
    np.testing.assert_allclose(du[0], -0.5 * (1 + E) * v_n * e, rtol=1e-13)
    assert np.all(du[1] == 0.0)
    # the same fluid particle against a fluid particle at rest gets the same change
    np.testing.assert_allclose(collide(p, v, [FLUID, FLUID])[0], du[0], rtol=1e-15)


def test_fluid_wall_pairs_take_their_own_collision_distance():
    """collision_wall_distance: a pair at 0.6 l0 approaching at 1 m/s collides with the distances 0.5 and
    0.75 l0 set apart, fluid-wall pairs at one, fluid pairs at the other, and not where its kind's
    distance is the shorter."""
    e = np.array([1.0, 0.0])
    p, v, _ = pair(np.zeros(2), 0.0, 0.6 * L0, e, np.zeros(2))
    expected = -0.5 * (1 + E) * 1.0 * e
    short, long_ = 0.5 * L0, 0.75 * L0
    np.testing.assert_allclose(collide(p, v, [FLUID, WALL], r_col=short, r_col_wall=long_)[0], expected, rtol=1e-14)
    assert np.all(collide(p, v, [FLUID, FLUID], r_col=short, r_col_wall=long_) == 0.0)
    np.testing.assert_allclose(collide(p, v, [FLUID, FLUID], r_col=long_, r_col_wall=short)[0], expected, rtol=1e-14)
    assert np.all(collide(p, v, [FLUID, WALL], r_col=long_, r_col_wall=short) == 0.0)
