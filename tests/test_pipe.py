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


def test_column_rises_from_the_lower_end(pipe):
    scene, s = pipe
    t, L, v = s["t"], s["column_length"], s["pipe_mean_velocity"]
    assert L[0] < scene.values["l0"]  # the pipe starts empty above its lower end
    early = (t >= 0.01) & (t <= 0.1)
    assert np.all(v[early] > 0)  # rising throughout the first 0.1 s
    print(f"\nMEASURE L(0.1)/L_eq = {L[np.argmin(abs(t - 0.1))] / scene.info['column_length_eq']:.4f}, "
          f"min v early = {v[early].min():.4f}")
    assert L[np.argmin(abs(t - 0.1))] > 0.5 * scene.info["column_length_eq"]


def test_column_overshoots_the_tank_level(pipe):
    """The pipe's surface rises above the surface outside (both measured from the floor)."""
    scene, s = pipe
    above = s["column_length"] + scene.values["pipe_bottom"] - s["tank_level"]
    print(f"\nMEASURE above max/l0 = {above.max() / scene.values['l0']:.3f}, "
          f"(Lmax - Leq)/l0 = {(s['column_length'].max() - scene.info['column_length_eq']) / scene.values['l0']:.3f}")
    assert above.max() > 2 * scene.values["l0"]
    assert s["column_length"].max() > scene.info["column_length_eq"] + 2 * scene.values["l0"]


def test_column_turns_and_falls_before_half_a_second(pipe):
    scene, s = pipe
    t, v, L = s["t"], s["pipe_mean_velocity"], s["column_length"]
    down = np.nonzero((t > 0.05) & (v < 0))[0]
    print(f"\nMEASURE turn t = {t[down[0]] if down.size else None}, fall/l0 = {(L.max() - L[-1]) / scene.values['l0']:.3f}")
    assert down.size and 0.1 < t[down[0]] < 0.4  # the upward velocity vanishes (paper: about 0.2 s)
    assert L[-1] < L.max() - 2 * scene.values["l0"]  # and the column has come down


def test_drive_pressure_difference_is_large_early_and_decays(pipe):
    """p_outside - p_inside drives the rise (paper VI): positive while the column accelerates."""
    scene, s = pipe
    t, dp = s["t"], s["p_outside"] - s["p_inside"]
    print(f"\nMEASURE dp early = {np.nanmean(dp[(t >= 0.01) & (t <= 0.05)]):.3f}, "
          f"late |dp| = {np.nanmean(np.abs(dp[(t >= 0.2) & (t <= 0.3)])):.3f}")
    assert np.nanmean(dp[(t >= 0.01) & (t <= 0.05)]) > 0
    assert np.nanmean(dp[(t >= 0.01) & (t <= 0.05)]) > np.nanmean(np.abs(dp[(t >= 0.2) & (t <= 0.3)]))
