"""The command line: every scene runs through ``tmps run``; bad input is refused early."""

import json
import subprocess
import sys

import numpy as np
import pytest

from tmps import cli
from tmps.outputs.series import read_series
from tmps.outputs.snapshots import list_snapshots, load_snapshot

SNAP_KEYS = {"t", "step", "pos", "vel", "p", "n", "kind", "surface"}


def scene_files(scenes_dir):
    return sorted(p for p in scenes_dir.glob("*.py") if not p.name.startswith("_"))


def test_every_scene_runs_a_few_steps_through_tmps_run(scenes_dir, tmp_path):
    files = scene_files(scenes_dir)
    assert files
    for f in files:
        out = tmp_path / f.stem
        rc = cli.main(["run", str(f), "--out", str(out), "--dt", "1e-4", "--t-end", "3e-4", "--quiet",
                       "--set", "l0=0.004"] + (["--preset", "ci"] if "ci" in _presets(f) else []))
        assert rc == 0, f.name
        man = json.loads((out / "manifest.json").read_text())
        assert man["status"] == "finished" and man["steps"] == 3
        assert man["params"]["l0"] == 0.004
        s = read_series(out / "series.csv")
        assert {"t", "dt", "cg_iterations", "cg_residual", "max_speed"} <= set(s)
        snaps = list_snapshots(out)
        assert len(snaps) >= 2
        z = load_snapshot(snaps[-1])
        assert SNAP_KEYS <= set(z)
        assert z["pos"].shape == (len(z["kind"]), 2) and z["kind"].dtype == np.int8
        assert z["surface"].dtype == bool


def _presets(f):
    from tmps.scene import load_module

    return getattr(load_module(f), "PRESETS", {})


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "tmps.cli", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args,needle", [
    (["--set", "widht=0.1"], "unknown parameter 'widht'"),
    (["--set", "width=abc"], "parameter 'width'"),
    (["--set", "width=-1"], "[0.005, 5]"),
    (["--l0", "1"], "parameter 'l0'"),
    (["--set", "lattice=hex"], "one of staggered, square"),
    (["--preset", "nope"], "preset 'nope'"),
])
def test_bad_parameters_are_refused_before_any_kernel_compiles(scenes_dir, tmp_path, args, needle):
    r = run_cli("run", str(scenes_dir / "hydrostatic.py"), "--out", str(tmp_path / "x"), *args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Starting on arch" not in r.stdout + r.stderr  # ti.init never ran
    assert not (tmp_path / "x").exists()


def test_existing_results_are_not_overwritten_without_force(scenes_dir, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "series.csv").write_text("precious\n")
    args = ["run", str(scenes_dir / "hydrostatic.py"), "--out", str(out), "--t-end", "1e-4", "--quiet"]
    assert cli.main(args) == 2
    assert (out / "series.csv").read_text() == "precious\n"
    assert cli.main(args + ["--force"]) == 0
    assert (out / "series.csv").read_text() != "precious\n"
