"""Dam break against Martin and Moyce (1952), and the scene's probes."""

import numpy as np
import pytest

from tmps import validation
from tmps.outputs.series import read_series
from tmps.runner import run
from tmps.scene import load_scene


@pytest.fixture(scope="module")
def dam(tmp_path_factory, scenes_dir):
    scene = load_scene(scenes_dir / "dam_break.py", overrides={"l0": 3e-3, "t_end": 0.2, "snapshot_every": 0.1})
    out = tmp_path_factory.mktemp("dam")
    assert run(scene, out, progress=False).status == "finished"
    return scene, read_series(out / "series.csv")


@pytest.mark.slow
def test_surge_front_matches_martin_moyce_within_10_percent(dam):
    """Mean relative error of Z = x/a up to T = 3, no time shift (l0 = a/19).

    Measured 9.5 %: the 10 % limit (the acceptance figure) leaves only
    1.05x; most of the error is the gate's start-up delay, which the shifted
    test below separates out."""
    scene, s = dam
    a, g = scene.info["a"], scene.values["g"]
    err = validation.surge_front_error(s["t"], s["surge_front"], a, g, T_max=3.0)
    print(f"surge front mean relative error: {err:.3f}")
    assert err < 0.10


@pytest.mark.slow
def test_column_height_falls_like_martin_moyce(dam):
    scene, s = dam
    a, g = scene.info["a"], scene.values["g"]
    err = validation.column_height_error(s["t"], s["column_height"], a, g, tau_max=2.0)
    print(f"\ncolumn height mean relative error: {err:.4f}")
    assert err < 0.04  # measured 1.86 %; 2x for platform and run-to-run spread


@pytest.mark.slow
def test_probes_write_their_columns(dam):
    scene, s = dam
    for name in ("p_wall_low", "p_wall_high", "level_a_half", "level_2a"):
        assert name in s
    # the level at a/2 starts at the column height and falls; at 2a the floor is dry at first
    assert s["level_a_half"][0] == pytest.approx(scene.values["column_height"], abs=scene.values["l0"])
    assert s["level_a_half"][-1] < 0.7 * s["level_a_half"][0]
    assert np.isnan(s["level_2a"][0]) and np.nanmax(s["level_2a"]) > 0
    # the far wall feels nothing before the front arrives
    assert np.all(np.isnan(s["p_wall_low"][s["surge_front"] < 0.9 * scene.values["tank_length"]]) |
                  (s["p_wall_low"][s["surge_front"] < 0.9 * scene.values["tank_length"]] == 0))


@pytest.mark.slow
def test_surge_front_lags_experiment_by_a_constant_start_up_delay(dam):
    """The experiment's gate took time to lift: the best single time shift is a
    few milliseconds and removes most of the error (measured 10 to 12 ms at
    l0 = 3, 2 and 1.5 mm, leaving 1.6 to 1.9 %), so the lag is a start-up
    offset, not a discretisation error."""
    scene, s = dam
    a, g = scene.info["a"], scene.values["g"]
    shift, err = validation.best_time_shift(s["t"], s["surge_front"], a, g, T_max=3.0, max_shift_s=0.03)
    print(f"\nbest shift {shift * 1e3:.2f} ms, shifted error {err:.4f}")
    assert 0.005 < shift < 0.015  # measured 9.9 ms here; 10 to 12 ms at finer l0 (above); +-5 ms
    assert err < 0.03  # measured 1.60 %; 1.9x
