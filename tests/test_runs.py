"""Runs as a user sees them: determinism, interruption and resume, failure handling."""

import pytest
import json
import signal
import subprocess
import sys
import time

import numpy as np

from tmps.outputs.series import read_series
from tmps.outputs.snapshots import STATE_ARRAYS, list_snapshots, load_snapshot
from tmps.runner import run
from tmps.scene import load_scene

COARSE = {"l0": 4e-3, "t_end": 0.1, "snapshot_every": 0.05}


def final_state(out):
    return load_snapshot(list_snapshots(out)[-1])


def assert_same_state(a, b):
    for k in STATE_ARRAYS:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.slow
def test_two_identical_runs_give_identical_snapshots(scenes_dir, tmp_path):
    outs = []
    for name in ("a", "b"):
        res = run(load_scene(scenes_dir / "hydrostatic.py", overrides=COARSE), tmp_path / name, progress=False)
        assert res.status == "finished"
        outs.append(tmp_path / name)
    snaps_a, snaps_b = list_snapshots(outs[0]), list_snapshots(outs[1])
    assert len(snaps_a) == len(snaps_b) >= 3
    for fa, fb in zip(snaps_a, snaps_b):
        assert_same_state(load_snapshot(fa), load_snapshot(fb))


def cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "tmps.cli", "run", "--no-render", *args, "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.slow
def test_sigterm_mid_run_keeps_outputs_and_resumes_bit_for_bit(scenes_dir, tmp_path):
    scene = str(scenes_dir / "hydrostatic.py")
    args = ["--l0", "4e-3", "--t-end", "1.5", "--snapshot-every", "0.25", "--checkpoint-every", "0.05"]
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    p_ref = cli(scene, "--out", str(ref), *args)
    p_cut = cli(scene, "--out", str(cut), *args)
    # kill the second run once it has written its first periodic checkpoint
    deadline = time.monotonic() + 120
    while not (cut / "checkpoint" / "state.npz").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    p_cut.send_signal(signal.SIGTERM)
    out, err = p_cut.communicate(timeout=120)
    assert p_cut.returncode != 0
    man = json.loads((cut / "manifest.json").read_text())
    assert man["status"] == "interrupted" and "SIGTERM" in man["reason"]
    assert 0 < man["t"] < 1.5
    assert len(read_series(cut / "series.csv")["t"]) > 1
    for f in list_snapshots(cut):
        load_snapshot(f)  # every snapshot readable
    # resume to the end, then compare with the uninterrupted run
    p_res = cli(scene, "--resume", str(cut))
    assert p_res.wait(timeout=300) == 0, p_res.stderr.read()
    assert p_ref.wait(timeout=300) == 0, p_ref.stderr.read()
    assert json.loads((cut / "manifest.json").read_text())["status"] == "finished"
    assert_same_state(final_state(ref), final_state(cut))
    s_ref, s_cut = read_series(ref / "series.csv"), read_series(cut / "series.csv")
    assert np.array_equal(s_ref["t"], s_cut["t"])
    assert np.array_equal(s_ref["max_speed"], s_cut["max_speed"])
