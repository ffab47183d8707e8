"""precision = f32 (particle state in single precision, pressure solve in f64).

Taichi allows one ti.init per process and this test session runs f64, so the
f32 run is a subprocess of ``python -m tmps.cli run``; the f64 run of the same
scene runs here.  The still tank moves little, so the two runs differ by
round-off only and the comparison is particle by particle.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from tmps import geometry as geo
from tmps.outputs.snapshots import list_snapshots, load_snapshot
from tmps.runner import run
from tmps.scene import load_scene

OVERRIDES = {"l0": 4e-3, "t_end": 0.25, "snapshot_every": 0.05}


def snapshots(out):
    return [load_snapshot(f) for f in list_snapshots(out)]


@pytest.fixture(scope="module")
def runs(scenes_dir, tmp_path_factory):
    out32, out64 = tmp_path_factory.mktemp("f32"), tmp_path_factory.mktemp("f64")
    cmd = [sys.executable, "-m", "tmps.cli", "run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(out32),
           "--force", "--quiet", "--set", "precision=f32"]
    for k, v in OVERRIDES.items():
        cmd += ["--set", f"{k}={v}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    scene = load_scene(scenes_dir / "hydrostatic.py", overrides=OVERRIDES)
    assert run(scene, out64, progress=False).status == "finished"
    return scene, out32, out64


@pytest.mark.slow
def test_f32_run_is_a_single_precision_run(runs):
    _, out32, out64 = runs
    m32 = json.loads((out32 / "manifest.json").read_text())
    m64 = json.loads((out64 / "manifest.json").read_text())
    assert m32["status"] == "finished" and m32["steps"] == m64["steps"]
    assert m32["backend"]["precision"] == "f32" and m64["backend"]["precision"] == "f64"
    # positions stored as f64 in the snapshots hold f32 values in the f32 run
    pos32 = snapshots(out32)[-1]["pos"]
    assert np.array_equal(pos32, pos32.astype(np.float32).astype(np.float64))
    assert not np.array_equal(pos32, snapshots(out64)[-1]["pos"])


@pytest.mark.slow
def test_f32_hydrostatic_pressure_agrees_with_f64(runs):
    """Per particle, at every snapshot: RMS of p_f32 - p_f64 within 6e-6 rho g H.

    Measured (2-core x86-64 CPU, Taichi 1.7.4): 1.4e-6 to 1.7e-6 rho g H at
    t = 0.05 to 0.2 s and 2.9e-6 at t_end (after the two shortened last steps:
    the MPS pressure scales like 1/dt).  The limit is 2x the worst: the
    difference is f32 round-off (2^-24 = 6e-8 per operation) accumulated over
    367 steps, and compiler choices (fused multiply-add, vector width) move it
    from CPU to CPU.  The pressure error of either run against rho g (H - y) is
    ~1e-2 rho g H, so the limit is far below anything a user could see."""
    scene, out32, out64 = runs
    rho_g_H = scene.info["rho_g_H"]
    s32, s64 = snapshots(out32), snapshots(out64)
    assert [float(a["t"]) for a in s32] == [float(b["t"]) for b in s64] and len(s32) >= 5
    fluid = s64[0]["kind"] == geo.FLUID
    worst = 0.0
    for a, b in zip(s32, s64):
        assert np.array_equal(a["kind"], b["kind"])
        worst = max(worst, float(np.sqrt(np.mean((a["p"][fluid] - b["p"][fluid]) ** 2))) / rho_g_H)
    print(f"\nf32 - f64 pressure: worst snapshot RMS {worst:.3e} rho g H")
    assert worst < 6e-6
    # the pressure solve (f64 in both runs) reached cg_tol at every step of the f32 run too
    from tmps.outputs.series import read_series

    for out in (out32, out64):
        res = read_series(out / "series.csv")["cg_residual"][1:]  # row 0 is t = 0, before any solve
        assert res.max() <= scene.numerics.solver.cg_tol, out
    # and both are the hydrostatic pressure (the scene's own check, tests/test_hydrostatic.py)
    last32 = s32[-1]
    exact = scene.exact_pressure(last32["pos"][fluid])
    assert np.sqrt(np.mean((last32["p"][fluid] - exact) ** 2)) < 0.05 * rho_g_H
