"""The command line: every scene runs through ``tmps run``; bad input is refused early."""

import json
import subprocess
import sys

import numpy as np
import pytest

from tmps import cli
from tmps.outputs.series import read_series
from tmps.outputs.snapshots import STATE_ARRAYS, list_snapshots, load_snapshot

SNAP_KEYS = {"t", "step", "l0", *STATE_ARRAYS}


def scene_files(scenes_dir):
    return sorted(p for p in scenes_dir.glob("*.py") if not p.name.startswith("_"))


@pytest.mark.slow
def test_every_scene_runs_a_few_steps_through_tmps_run(scenes_dir, tmp_path):
    files = scene_files(scenes_dir)
    assert files
    for f in files:
        out = tmp_path / f.stem
        rc = cli.main(["run", "--no-render", str(f), "--out", str(out), "--dt", "1e-4", "--t-end", "3e-4", "--quiet",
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
    (["--set", "deflation_cell=2"], "at least re_lap = 4 l0"),
    (["--set", "stiffness_walls=normal"], "needs the wall particles' own normals"),
])
def test_bad_parameters_are_refused_before_any_kernel_compiles(scenes_dir, tmp_path, args, needle):
    r = run_cli("run", str(scenes_dir / "hydrostatic.py"), "--out", str(tmp_path / "x"), *args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Starting on arch" not in r.stdout + r.stderr  # ti.init never ran
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("arch", ["gpu", "cuda", "vulkan"])
def test_a_gpu_arch_runs_or_is_refused_in_one_line_never_a_crash(scenes_dir, tmp_path, arch):
    """Where the backend exists the run finishes; where it does not, one line and exit 2.  Taichi's
    own ti.gpu probed OpenGL and crashed the process (segfault, exit -11) on this headless CPU machine."""
    r = run_cli("run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(tmp_path / "x"), "--arch", arch,
                "--t-end", "1e-4", "--quiet", "--checkpoint-every", "0")
    if r.returncode == 2:
        assert f"arch '{arch}' was requested but is not available on this machine" in r.stderr
        assert "Traceback" not in r.stderr
    else:
        assert r.returncode == 0, r.stderr[-2000:]


@pytest.mark.slow
def test_existing_results_are_not_overwritten_without_force(scenes_dir, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "series.csv").write_text("precious\n")
    args = ["run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(out), "--t-end", "1e-4", "--quiet"]
    assert cli.main(args) == 2
    assert (out / "series.csv").read_text() == "precious\n"
    assert cli.main(args + ["--force"]) == 0
    assert (out / "series.csv").read_text() != "precious\n"


@pytest.mark.slow
def test_vtk_output_reads_back(scenes_dir, tmp_path):
    from tmps.outputs.vtk import read_pvd, read_vtu

    out = tmp_path / "v"
    assert cli.main(["run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(out), "--l0", "4e-3", "--t-end", "0.02",
                     "--snapshot-every", "0.01", "--vtk", "--quiet"]) == 0
    entries = read_pvd(out / "vtk" / "run.pvd")
    snaps = list_snapshots(out)
    assert [t for t, _ in entries] == [float(load_snapshot(f)["t"]) for f in snaps]  # one VTU per snapshot
    snap = load_snapshot(snaps[-1])
    v = read_vtu(out / "vtk" / entries[-1][1])
    assert np.array_equal(v["points"][:, :2], snap["pos"])
    assert np.array_equal(v["pressure"], snap["p"])
    assert np.array_equal(v["kind"], snap["kind"])
    assert np.array_equal(v["surface"].astype(bool), snap["surface"])


def test_gui_without_a_display_is_refused_clearly(scenes_dir, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rc = cli.main(["run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(tmp_path / "g"), "--t-end", "1e-3",
                   "--gui", "--quiet"])
    assert rc == 2
    assert not (tmp_path / "g" / "series.csv").exists()


@pytest.mark.slow
def test_render_plots_and_frames_from_a_real_short_run(scenes_dir, tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "pipe"
    assert cli.main(["run", "--no-render", str(scenes_dir / "pipe_in_tank.py"), "--out", str(out), "--preset", "ci", "--l0", "4e-3",
                     "--t-end", "0.02", "--snapshot-every", "0.01", "--quiet"]) == 0
    assert cli.main(["render", str(out), "--plot", "--what", "both", "--every", "0.01", "--size", "400x300"]) == 0
    levels = iio.imread(out / "plots" / "levels.png")
    assert levels.ndim == 3 and levels.shape[0] > 100
    frames = sorted((out / "frames").glob("pressure_*.png"))
    assert len(frames) == len(list_snapshots(out))
    assert iio.imread(frames[0]).shape[:2] == (300, 400)


def _bad_scene(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


@pytest.mark.parametrize("text,needle", [
    ("x = (\n", "syntax error at line 1"),
    ('NAME = "x"\n', "defines no PARAMETERS"),
    ('NAME = "x"\nPARAMETERS = {}\n', "defines no build"),
    ("raise RuntimeError('boom')\n", "failed on import: RuntimeError: boom"),
])
def test_a_broken_scene_script_gets_one_line_and_exit_2(tmp_path, text, needle):
    for cmd in (["run", _bad_scene(tmp_path, "s.py", text), "--out", str(tmp_path / "o")],
                ["params", _bad_scene(tmp_path, "s.py", text)]):
        r = run_cli(*cmd)
        assert r.returncode == 2, r.stderr
        assert needle in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_an_out_path_that_is_a_file_is_refused(scenes_dir, tmp_path):
    f = tmp_path / "afile"
    f.write_text("precious\n")
    r = run_cli("run", str(scenes_dir / "hydrostatic.py"), "--out", str(f), "--t-end", "1e-4", "--quiet")
    assert r.returncode == 2 and "is an existing file" in r.stderr and "Traceback" not in r.stderr
    assert f.read_text() == "precious\n"


def test_bench_refuses_a_bad_setting_before_any_run(scenes_dir, tmp_path):
    r = run_cli("bench", str(scenes_dir / "hydrostatic.py"), "--vary", "l0=abc", "--out", str(tmp_path / "b"))
    assert r.returncode == 2 and "setting 'l0=abc'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "b" / "runs").exists()


@pytest.mark.slow
def test_resume_names_the_scene_that_made_the_run_and_refuses_a_damaged_checkpoint(scenes_dir, tmp_path):
    out = tmp_path / "r"
    assert cli.main(["run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(out), "--l0", "4e-3", "--t-end", "2e-3",
                     "--dt", "1e-3", "--quiet", "--checkpoint-every", "1e-3"]) == 0
    r = run_cli("run", str(scenes_dir / "dam_break.py"), "--resume", str(out), "--t-end", "3e-3")
    assert r.returncode == 2 and "made by scene 'hydrostatic'" in r.stderr and "Traceback" not in r.stderr
    (out / "checkpoint" / "state.npz").write_bytes(b"not a zip file")
    r = run_cli("run", str(scenes_dir / "hydrostatic.py"), "--resume", str(out), "--t-end", "3e-3")
    assert r.returncode == 2 and "damaged" in r.stderr and "Traceback" not in r.stderr


def test_pareto_front_keeps_only_the_points_nothing_beats():
    from tmps.bench import pareto_front

    pts = [(1.0, 0.5), (2.0, 0.2), (3.0, 0.3), (0.5, 0.9), (2.0, 0.2)]
    # (3, 0.3) is beaten by (2, 0.2); the duplicate (2, 0.2) points do not beat each other
    assert pareto_front(pts) == [0, 1, 3, 4]


def test_bench_replot_draws_an_older_bench_and_an_outside_point(scenes_dir, tmp_path):
    for d, scale in (("new", 1.0), ("old", 2.0)):
        (tmp_path / d).mkdir()
        (tmp_path / d / "bench.csv").write_text(
            "setting,status,wall_s,error\nreference,finished,9,0\n"
            f"base,finished,{5 * scale},0.1\ncourant=0.4,finished,{3 * scale},0.11\n")
    r = run_cli("bench", str(scenes_dir / "dam_break.py"), "--replot", "--out", str(tmp_path / "new"),
                "--against", f"{tmp_path / 'old'}=before", "--point", "SPlisHSPlasH=6.8,0.128")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "new" / "bench.png").stat().st_size > 10_000
    r = run_cli("bench", str(scenes_dir / "dam_break.py"), "--replot", "--out", str(tmp_path / "new"),
                "--point", "peer=abc")
    assert r.returncode == 2 and "LABEL=WALL_S,ERROR" in r.stderr


@pytest.mark.slow
def test_tmps_run_ends_with_the_pictures_and_says_where(scenes_dir, tmp_path):
    """By default a run renders its frames, animations, plots and contact sheets."""
    out = tmp_path / "pics"
    r = run_cli("run", str(scenes_dir / "pipe_in_tank.py"), "--out", str(out), "--preset", "ci", "--l0", "4e-3",
                "--t-end", "0.02", "--snapshot-every", "0.01", "--quiet", "--checkpoint-every", "0")
    assert r.returncode == 0, r.stderr
    n_snap = len(list((out / "snapshots").glob("snap_*.npz")))
    for kind in ("pressure", "velocity"):
        assert len(list((out / "frames").glob(f"{kind}_*.png"))) == n_snap == 3
        assert (out / f"anim_{kind}.mp4").stat().st_size > 1000 or (out / f"anim_{kind}.gif").exists()
        assert (out / "plots" / f"sheet_{kind}.png").exists()
    assert (out / "plots" / "levels.png").exists() and (out / "plots" / "series.png").exists()
    assert "rendered in" in r.stdout and "frames/" in r.stdout and "plots/" in r.stdout
    # --force replaces the pictures with the results; --no-render leaves none
    r = run_cli("run", str(scenes_dir / "pipe_in_tank.py"), "--out", str(out), "--preset", "ci", "--l0", "4e-3",
                "--t-end", "0.01", "--quiet", "--checkpoint-every", "0", "--force", "--no-render")
    assert r.returncode == 0, r.stderr
    assert not (out / "frames").exists() and not (out / "plots").exists() and "rendered" not in r.stdout


@pytest.mark.slow
def test_render_jobs_give_the_same_frames(scenes_dir, tmp_path):
    out = tmp_path / "j"
    assert cli.main(["run", "--no-render", str(scenes_dir / "hydrostatic.py"), "--out", str(out), "--l0", "4e-3",
                     "--t-end", "0.03", "--snapshot-every", "0.01", "--quiet", "--checkpoint-every", "0"]) == 0
    assert cli.main(["render", str(out), "--what", "both", "--out", str(tmp_path / "one")]) == 0
    assert cli.main(["render", str(out), "--what", "both", "--jobs", "2", "--out", str(tmp_path / "two")]) == 0
    one = sorted((tmp_path / "one").glob("*_0*.*"))
    assert len(one) == 3 * 4  # pressure, velocity and piv for 4 snapshots
    for f in one:
        assert f.read_bytes() == (tmp_path / "two" / f.name).read_bytes(), f.name
