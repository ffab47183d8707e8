"""The time-step policy (tmps/timestep.py): choose_dt, last_steps and Clock.

Pure host code: every expected value is computed here from the formula in
the module docstring, in a case built so that the limit under test is the
smallest one by at least a factor of 2.
"""

import math

import numpy as np
import pytest
from helpers import lattice_block

from tmps.geometry import Box
from tmps.params import COMMON, resolve, with_surface_tension
from tmps.scene import make_scene
from tmps.timestep import Clock, choose_dt, last_steps

L0 = 1e-3


def scene(u_ref=0.0, **values):
    """A small block scene with the given parameters (surface-tension parameters included)."""
    vals = resolve(with_surface_tension(COMMON, surface_tension=False),
                   {"l0": L0, "dt_max": 1.0, "nu": 0.0, **values})
    p = lattice_block("staggered", L0, 0.005, 0.005)
    return make_scene("dt-test", vals, p, Box(-0.01, -0.01, 0.02, 0.02), u_ref=u_ref)


# -- choose_dt --------------------------------------------------------------------
def test_fixed_dt_is_returned_whatever_the_speed():
    s = scene(dt=3e-4, nu=1.0, surface_tension=True, sigma=50.0, u_ref=10.0)
    for u in (0.0, 1.0, 1e3):
        assert choose_dt(s, u) == 3e-4


def test_auto_dt_is_dt_max_when_nothing_else_limits_it():
    """At rest, u_ref = 0, nu = 0, no surface tension: only dt_max applies."""
    assert choose_dt(scene(dt_max=2e-3), 0.0) == 2e-3


def test_courant_limit_binds_with_u_max_above_the_u_ref_floor():
    s = scene(courant=0.2, u_ref=0.5)
    assert choose_dt(s, 2.0) == pytest.approx(0.2 * L0 / 2.0, rel=1e-15)  # u_max > u_ref: u_max counts


def test_courant_limit_uses_u_ref_as_a_floor_of_the_speed():
    s = scene(courant=0.2, u_ref=0.5)
    for u in (0.0, 0.1, 0.5):  # a flow at rest or slower than u_ref steps as if it moved at u_ref
        assert choose_dt(s, u) == pytest.approx(0.2 * L0 / 0.5, rel=1e-15)


def test_viscous_limit_binds_for_a_viscous_fluid():
    """nu = 1 m^2/s: 0.125 l0^2 / nu = 1.25e-7 s, below Courant's 2e-4 s."""
    s = scene(courant=0.2, u_ref=1.0, nu=1.0)
    assert choose_dt(s, 1.0) == pytest.approx(0.125 * L0**2 / 1.0, rel=1e-15)


def test_capillary_limit_binds_with_strong_surface_tension():
    """sigma = 50 N/m: capillary_factor sqrt(rho l0^3 / (2 pi sigma)) (5.6e-5 s times the scheme's
    factor, 0.125 for csf), below Courant's 2e-4 s."""
    s = scene(courant=0.2, u_ref=1.0, nu=1e-6, surface_tension=True, sigma=50.0)
    factor = s.numerics.tension.capillary_factor
    assert factor == s.values["capillary_factor"] > 0
    expected = factor * math.sqrt(1000.0 * L0**3 / (2 * math.pi * 50.0))
    assert expected < 0.5 * 0.2 * L0 / 1.0
    assert choose_dt(s, 1.0) == pytest.approx(expected, rel=1e-15)


def test_capillary_limit_is_absent_without_surface_tension():
    """The same sigma with surface_tension = false: sigma = 0 in the physics, Courant binds."""
    s = scene(courant=0.2, u_ref=1.0, surface_tension=False, sigma=50.0)
    assert choose_dt(s, 1.0) == pytest.approx(0.2 * L0, rel=1e-15)


def test_auto_dt_is_the_minimum_of_the_limits():
    """All four limits active at once, over a range of speeds: dt = min of the four."""
    s = scene(courant=0.3, u_ref=0.2, nu=5e-3, surface_tension=True, sigma=1.0, dt_max=1e-3)
    for u in np.geomspace(1e-3, 1e2, 30):
        expected = min(1e-3, 0.3 * L0 / max(u, 0.2), 0.125 * L0**2 / 5e-3,
                       math.sqrt(1000.0 * L0**3 / (2 * math.pi * 1.0)))
        assert choose_dt(s, u) == pytest.approx(expected, rel=1e-15)


# -- last_steps ------------------------------------------------------------------
def test_last_steps_share_a_short_remainder():
    assert last_steps(1.0, 5.0) == 1.0
    assert last_steps(1.0, 2.0) == 1.0  # then 1.0 remains: one full step
    assert last_steps(1.0, 1.5) == 0.75  # two steps of 0.75, not 1.0 + 0.5
    assert last_steps(1.0, 1.0) == 1.0
    assert last_steps(1.0, 0.9) == 0.9


def walk(dt, t_end):
    """Steps of a run with constant dt through last_steps, accumulated as Clock does."""
    t, steps = 0.0, []
    while t < t_end * (1 - 1e-12):
        h = last_steps(dt, t_end - t)
        steps.append(h)
        t += h
        assert len(steps) < 10_000
    return t, np.array(steps)


def test_last_steps_never_leave_a_step_below_half_dt_and_land_on_t_end():
    rng = np.random.default_rng(7)
    for _ in range(500):
        dt = 10 ** rng.uniform(-6, -2)
        t_end = dt * rng.uniform(1.0, 200.0)  # runs of at least one step
        t, steps = walk(dt, t_end)
        assert t == t_end  # exactly: the last step is t_end - t
        assert steps.min() >= 0.5 * dt and steps.max() <= dt
        # and the run has no more steps than ceil(t_end / dt)
        assert len(steps) <= math.ceil(t_end / dt * (1 + 1e-12))


def test_auto_clock_lands_on_t_end_in_equal_steps():
    s = scene(courant=0.2, u_ref=1.0, t_end=0.0105)  # dt = 2e-4 s: 52.5 steps, so 53 of 0.0105 / 53 s
    c = Clock(s)
    dts = []
    while c.running():
        dts.append(c.next_dt(0.0))
        c.advance()
    assert c.t == pytest.approx(s.t_end, rel=1e-14)
    assert c.step == len(dts) == 53
    np.testing.assert_allclose(dts, s.t_end / 53, rtol=1e-9)  # no step shorter than the others


# -- Clock with a fixed dt --------------------------------------------------------
@pytest.mark.parametrize("t_end,dt,n", [(0.1, 1e-3, 100), (0.1, 3e-3, 33), (0.1, 7e-3, 14), (1.0, 1e-4, 10_000)])
def test_fixed_dt_clock_runs_round_t_end_over_dt_steps_without_drift(t_end, dt, n):
    c = Clock(scene(dt=dt, t_end=t_end))
    while c.running():
        assert c.next_dt(123.0) == dt  # the speed does not matter
        c.advance()
    assert c.step == n == round(t_end / dt)
    assert c.t == n * dt  # t = step dt, not a sum of n roundings


# -- courant_speed = u_max ----------------------------------------------------------


def test_state_speed_starts_from_the_u_ref_step_then_grows_by_at_most_dt_growth():
    s = scene(u_ref=1.0, courant_speed="u_max", dt_growth=1.05)
    first = choose_dt(s, 0.0)
    assert first == pytest.approx(0.2 * L0 / 1.0, rel=1e-15)  # no previous step: the u_ref floor
    # a slow state: the Courant limit of u_max = 0.1 is 10 times the first step, growth caps it
    assert choose_dt(s, 0.1, first) == pytest.approx(1.05 * first, rel=1e-15)
    dt, steps = first, 0
    while dt < 0.2 * L0 / 0.1 * (1 - 1e-12):
        dt, steps = choose_dt(s, 0.1, dt), steps + 1
    assert steps == math.ceil(math.log(10.0) / math.log(1.05))  # geometric growth up to the state's limit
    assert dt == pytest.approx(0.2 * L0 / 0.1, rel=1e-15)


def test_state_speed_shrinks_dt_at_once_when_the_flow_speeds_up():
    s = scene(u_ref=1.0, courant_speed="u_max")
    assert choose_dt(s, 4.0, 1e-3) == pytest.approx(0.2 * L0 / 4.0, rel=1e-15)


def test_u_ref_floor_ignores_the_previous_step():
    s = scene(u_ref=1.0)  # courant_speed = u_ref
    assert choose_dt(s, 0.1, 1e-9) == choose_dt(s, 0.1) == pytest.approx(0.2 * L0, rel=1e-15)
