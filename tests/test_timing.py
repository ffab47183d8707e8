"""The stage timer (tmps/timing.py) and the stage times in a run's manifest."""

import json
import time

import pytest

from tmps.runner import TIMED_FROM_STEP, run
from tmps.scene import load_scene
from tmps.timing import STAGES, StageTimer


def test_stage_names_are_unique():
    assert len(set(STAGES)) == len(STAGES)


def test_an_unknown_stage_name_raises_and_records_nothing():
    T = StageTimer()
    with pytest.raises(KeyError, match="unknown stage 'pressure'"):
        with T("pressure"):
            pass
    assert set(T.total) == set(STAGES) and all(v == 0.0 for v in T.total.values())


def test_nested_stages_raise_and_the_timer_recovers():
    T = StageTimer()
    with pytest.raises(RuntimeError, match="must not nest"):
        with T("explicit"):
            with T("collision"):
                pass
    assert T.total["collision"] == 0.0  # the inner stage never started
    assert T.total["explicit"] > 0.0  # the outer one closed, with its time
    with T("collision"):  # nothing is left open
        pass
    assert T.total["collision"] > 0.0


def test_a_stage_entered_twice_accumulates_its_time():
    T = StageTimer()
    for _ in range(2):
        with T("neighbours"):
            time.sleep(0.01)
    assert T.total["neighbours"] >= 0.02  # perf_counter and sleep: at least the time slept
    T.reset()
    assert all(v == 0.0 for v in T.total.values())


@pytest.mark.slow
def test_manifest_stage_seconds_name_every_stage_and_sum_to_at_most_the_wall_time(scenes_dir, tmp_path):
    """A short run (30 steps, stages timed after step 10): every name of STAGES is
    in stage_seconds, the stages every step runs took time, and the stages
    (which never nest) add up to no more than the run's wall time."""
    scene = load_scene(scenes_dir / "hydrostatic.py",
                       overrides={"l0": 4e-3, "dt": 1e-3, "t_end": 0.03, "snapshot_every": 0.01})
    assert run(scene, tmp_path, progress=False).status == "finished"
    m = json.loads((tmp_path / "manifest.json").read_text())
    st = m["stage_seconds"]
    assert m["steps"] == 30 and m["timed_from_step"] == TIMED_FROM_STEP
    assert set(st) == set(STAGES)
    assert all(v >= 0.0 for v in st.values())
    for name in ("neighbours", "explicit", "collision", "number_density", "surface", "pressure_build",
                 "pressure_solve", "correction", "boundary", "output"):
        assert st[name] > 0.0, name
    assert st["surface_tension"] == 0.0 and st["frames"] == 0.0  # no surface tension, no frames in this run
    assert sum(st.values()) <= m["wall_s"]
