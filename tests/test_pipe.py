"""The paper's case at a coarse resolution (l0 = 2 mm, 0.5 s): the first rise,
the overshoot above the tank level and the turn (paper sections V, VI)."""

import numpy as np
import pytest

from tmps.outputs.series import read_series
from tmps.runner import run
from tmps.scene import load_scene


@pytest.fixture(scope="module")
def pipe(tmp_path_factory, scenes_dir):
    scene = load_scene(scenes_dir / "pipe_in_tank.py", overrides={"l0": 2e-3, "t_end": 0.5, "snapshot_every": 0.25})
    out = tmp_path_factory.mktemp("pipe")
    res = run(scene, out, progress=False)
    assert res.status == "finished", res.reason
    return scene, read_series(out / "series.csv")


@pytest.mark.slow
def test_column_rises_from_the_lower_end(pipe):
    scene, s = pipe
    t, L, v = s["t"], s["column_length"], s["pipe_mean_velocity"]
    assert L[0] < scene.values["l0"]  # the pipe starts empty above its lower end
    early = (t >= 0.01) & (t <= 0.1)
    assert np.all(v[early] > 0)  # rising throughout the first 0.1 s
    # measured 1.09 L_eq at 0.1 s (the column passes its equilibrium length before the
    # turn at ~0.22 s); 0.75 L_eq is a 1.45x margin
    assert L[np.argmin(abs(t - 0.1))] > 0.75 * scene.info["column_length_eq"]


@pytest.mark.slow
def test_column_overshoots_the_tank_level(pipe):
    """The pipe's surface rises above the surface outside (both measured from the floor)."""
    scene, s = pipe
    above = s["column_length"] + scene.values["pipe_bottom"] - s["tank_level"]
    assert above.max() > 7 * scene.values["l0"]  # measured 13.2 l0; 1.9x
    assert s["column_length"].max() > scene.info["column_length_eq"] + 6 * scene.values["l0"]  # measured 11.5 l0; 1.9x


@pytest.mark.slow
def test_column_turns_and_falls_before_half_a_second(pipe):
    scene, s = pipe
    t, v, L = s["t"], s["pipe_mean_velocity"], s["column_length"]
    down = np.nonzero((t > 0.05) & (v < 0))[0]
    # the upward velocity vanishes (paper: about 0.2 s; measured 0.221 s); +-0.07 s (30 %)
    assert down.size and 0.15 < t[down[0]] < 0.29
    assert L[-1] < L.max() - 9 * scene.values["l0"]  # and the column has come down (measured 17.6 l0; 2x)


@pytest.mark.slow
def test_drive_pressure_difference_is_large_early_and_decays(pipe):
    """p_outside - p_inside drives the rise (paper VI): positive while the column accelerates."""
    scene, s = pipe
    t, dp = s["t"], s["p_outside"] - s["p_inside"]
    early, late = np.nanmean(dp[(t >= 0.01) & (t <= 0.05)]), np.nanmean(np.abs(dp[(t >= 0.2) & (t <= 0.3)]))
    assert early > 0  # measured 233 Pa
    assert early > 3 * late  # measured 233 Pa against 38.5 Pa, a ratio of 6.0; 2x
