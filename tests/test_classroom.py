"""Classroom experiments (scenes/u_tube.py): each against its textbook answer, at a CI size."""

import sys
from pathlib import Path

import numpy as np
import pytest

from tmps.scene import load_scene
from tmps.stepper import Solver
from tmps.timestep import Clock

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scenes"))
from u_tube import crossing_period, decay_rate  # noqa: E402


def run_series(scene, every=2e-3):
    """Step a scene to its end with the run's clock; the scene's observables and probes every ``every`` s."""
    solver = Solver(scene)
    solver.initialise()
    clock = Clock(scene)
    rows, next_t = [], 0.0
    while clock.running():
        if clock.t >= next_t - 1e-12:
            host = solver.state.host()
            values = scene.observables(host) if scene.observables is not None else {}
            rows.append({"t": clock.t, **values, **{probe.name: probe(host) for probe in scene.probes}})
            next_t += every
        solver.step(clock.next_dt(solver.last.max_speed))
        clock.advance()
        assert solver.last.nonfinite == 0
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def u_tube(scenes_dir):
    scene = load_scene(scenes_dir / "u_tube.py", preset="ci")
    return scene, run_series(scene)


@pytest.mark.slow
def test_u_tube_swings_at_the_rigid_column_period(u_tube):
    """T = 2 pi sqrt(L / 2g).  Measured at the ci preset (l0 = 2 mm, w = 16 mm, 0.8 s, the
    scene's soft scheme): 0.980 times it (the smooth scheme: 0.999; the paper's model: 1.016);
    the limit 8 % leaves room for what the rigid column leaves out (the corners, the entry of
    the bottom section).  Round-off twins on the AMD EPYC, fast-math on / off: 0.9795 / 0.9796."""
    scene, s = u_tube
    d = s["level_difference"]
    crossings = np.count_nonzero(np.sign(d[1:]) != np.sign(d[:-1]))
    assert crossings >= 2  # it swings back: a column that freezes (the sum gradient) crosses once
    T = crossing_period(s["t"], d)
    print(f"\nU-tube period / rigid column: {T / scene.predictions['u_tube_period_s']:.4f} ({crossings} crossings)")
    assert abs(T / scene.predictions["u_tube_period_s"] - 1.0) < 0.08


@pytest.fixture(scope="module")
def u_tube_smooth_gradient(scenes_dir):
    """The classic scheme (spp, sum, re/r - 1) with only the gradient's own weight changed to
    1 - r^2/re^2 (``gradient_weight = paper``)."""
    scene = load_scene(scenes_dir / "u_tube.py", preset="ci",
                       overrides={"scheme": "classic", "gradient_weight": "paper"})
    return scene, run_series(scene)


@pytest.mark.slow
def test_u_tube_swings_with_the_sum_gradient_once_its_weight_is_smooth(u_tube_smooth_gradient):
    """With re/r - 1 in the sum gradient the column stops after half a swing, 5 mm off level,
    at l0 = 2 and 1 mm alike (benchmarks/results/free_surface/FINDINGS_slow_flows.md); with
    the smooth weight it swings back: measured 1.032 times the rigid-column period at the ci
    preset (1.037 at l0 = 1 mm; on the AMD EPYC 1.0282 / 1.0254 with fast-math on / off).  Same
    8 % limit as the paper's model above."""
    scene, s = u_tube_smooth_gradient
    d = s["level_difference"]
    assert np.count_nonzero(np.sign(d[1:]) != np.sign(d[:-1])) >= 2
    T = crossing_period(s["t"], d)
    print(f"\nU-tube, smooth gradient weight, period / rigid column: {T / scene.predictions['u_tube_period_s']:.4f}")
    assert abs(T / scene.predictions["u_tube_period_s"] - 1.0) < 0.08


@pytest.mark.slow
def test_u_tube_swing_decays_but_keeps_most_of_its_amplitude_over_a_period(u_tube):
    """Measured decay rate 0.67 1/s at the ci preset (the smooth scheme: 1.85; the paper's
    model: 1.87; the Stokes-layer estimate is 0.15 1/s: the particle model damps harder); within one period
    (0.57 s) the amplitude falls by less than 2/3, so the test fails for an over-damped or a
    growing swing.  Twins on the AMD EPYC, fast-math on / off: 0.668 / 0.668 1/s."""
    scene, s = u_tube
    g = decay_rate(s["t"], s["level_difference"])
    T = scene.predictions["u_tube_period_s"]
    print(f"\nU-tube decay rate: {g:.3f} 1/s")
    assert 0.0 < g and np.exp(-g * T) > 1 / 3


@pytest.mark.slow
def test_slosh_surface_keeps_sloshing_at_the_first_linear_mode_period(scenes_dir):
    """scenes/slosh.py (the README's worked example, l0 = 2 mm, 1 s, a 5 mm tilt):
    omega^2 = g k tanh(k H).  Measured (the soft scheme): 5 zero crossings, period 0.3762 s
    against 0.3882 s (-3.1 %; the smooth scheme: 0.3870 s, -0.3 %, decaying three times as fast).  With re/r - 1 in the sum gradient the tilt freezes after 0.6 s (4 crossings,
    then 0.2-0.8 mm off level; mean period -14 %), which fails both asserts.  Limit 5 %:
    the U-tube's rigid-column period is met within 2 % at this spacing; the rest is room
    for the level probes' reading of a surface only about 1.5 rows high.  Twins on the AMD EPYC,
    fast-math on / off: 0.9691 / 0.9691 of the linear mode."""
    scene = load_scene(scenes_dir / "slosh.py")
    s = run_series(scene, every=1e-3)
    d = s["level_left"] - s["level_right"]
    assert np.count_nonzero(np.sign(d[1:]) != np.sign(d[:-1])) >= 5
    T = crossing_period(s["t"], d)
    print(f"\nslosh period / linear mode: {T / scene.predictions['slosh_period_s']:.4f}")
    assert abs(T / scene.predictions["slosh_period_s"] - 1.0) < 0.05


@pytest.fixture(scope="module")
def vessels(scenes_dir):
    scene = load_scene(scenes_dir / "u_tube.py", preset="vessels_ci")
    return scene, run_series(scene, every=5e-3)


@pytest.mark.slow
def test_communicating_vessels_settle_at_the_level_that_conserves_the_volume(vessels):
    """A 16 mm and a 40 mm leg, released 30 mm apart.  Measured over the last 0.2 s of 2 s:
    mean level 53.5 mm against the predicted 53.9 mm, legs within 1.9 mm of each other
    (the paper's model: 54.9 mm, 3 mm).  Limits:
    2.5 mm on the level (about 1.5 row pitches: the level is read to one row, and the swing
    has not fully died out) and 6 mm between the legs (a fifth of the initial difference).
    Twins on the AMD EPYC, fast-math on / off: 53.62 / 53.54 mm, legs within 1.95 / 1.66 mm."""
    scene, s = vessels
    late = s["t"] >= 0.9 * s["t"][-1]
    mean = 0.5 * (s["level_left"][late] + s["level_right"][late]).mean()
    print(f"\nvessels: level {mean * 1e3:.2f} mm against {scene.predictions['final_level_m'] * 1e3:.2f} mm, "
          f"legs within {np.abs(s['level_difference'][late]).max() * 1e3:.2f} mm")
    assert abs(mean - scene.predictions["final_level_m"]) < 2.5e-3
    assert abs(s["level_difference"][0]) > 0.025
    assert np.abs(s["level_difference"][late]).max() < 6e-3


@pytest.mark.slow
def test_inclined_pipe_column_oscillates_near_the_tilted_rigid_column_period(scenes_dir):
    """The paper's case with the pipe leaning 30 degrees (preset inclined_ci, l0 = 2 mm, 0.8 s).
    The estimate T = 2 pi sqrt((L + l_a) / (g (cos(tilt) + w / A_r))) is a rigid-column model
    with the vertical pipe's added length: measured 0.911 of it (the vertical pipe at this
    spacing: 1.11; twins on the AMD EPYC, fast-math on / off: 0.885 / 0.904); the limit 20 % is
    that model's reach, not a fit.  The column's rest
    height follows the tank level: (level - pipe_bottom) / cos(tilt) along the axis."""
    sys.path.insert(0, str(ROOT / "examples"))
    from pipe_width_worksheet import first_period

    scene = load_scene(scenes_dir / "pipe_in_tank.py", preset="inclined_ci")
    s = run_series(scene, every=5e-3)
    P = scene.predictions
    assert s["column_length"].max() > 1.3 * P["column_length_eq_m"]  # it overshoots (measured 1.60 times)
    T = first_period(s["t"], s["column_length"], P["column_length_eq_m"])
    print(f"\ninclined pipe: period / tilted rigid column {T / P['rigid_column_period_s']:.4f}")
    assert abs(T / P["rigid_column_period_s"] - 1.0) < 0.2
    np.testing.assert_allclose(s["column_height"], s["column_length"] * np.cos(np.radians(30.0)), rtol=1e-12)


@pytest.mark.slow
def test_draining_tank_jet_and_level_follow_torricelli_with_a_reported_discharge_coefficient(scenes_dir):
    """A slot 6 particles high in the side wall (preset ci, l0 = 2 mm, 0.25 s).  Measured after
    the start-up (t >= 0.05 s): jet speed 0.84 of sqrt(2 g h); discharge coefficient 0.65 from
    the water that left (Kirchhoff's sharp 2D slot: 0.611; a wall this thick is a short
    channel); the level within 0.44 mm RMS of the quasi-steady solution with that C_d, and
    7.6 mm with C_d = 1.  Limits: a jet between 0.7 and 1.0 of Torricelli's speed, C_d between
    0.5 and 0.9, the level within 1.5 mm (three quarters of a spacing) and C_d = 1 at least
    three times worse.  Twins on the AMD EPYC, fast-math on / off: jet 0.844, C_d 0.652, level
    0.45 mm both."""
    from draining_tank import discharge_coefficient, quasi_steady_level

    scene = load_scene(scenes_dir / "draining_tank.py", preset="ci")
    s = run_series(scene)
    v = scene.values
    outlet, width, g = v["outlet"], v["width"], v["g"]
    late = s["t"] >= 0.05
    jet = np.nanmean(s["jet_speed"][late] / s["torricelli_speed"][late])
    assert 0.7 < jet < 1.0
    cd = discharge_coefficient(s, outlet, g, 0.05)
    assert 0.5 < cd < 0.9
    i0 = int(np.argmax(late))
    yc = scene.info["slot_centre"]

    def rms(c):
        q = quasi_steady_level(s["t"][late], s["t"][i0], s["level"][i0], c, width, outlet, g, yc)
        return float(np.sqrt(np.mean((q - s["level"][late]) ** 2)))

    print(f"\ndraining tank: jet {jet:.3f} of Torricelli, C_d {cd:.3f}, level RMS {rms(cd) * 1e3:.2f} mm "
          f"({rms(1.0) * 1e3:.2f} mm with C_d = 1)")
    assert rms(cd) < 1.5e-3
    assert rms(1.0) > 3 * rms(cd)
