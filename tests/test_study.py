"""tmps study: the grid is refused whole before any run, the runs make a table and plots, a second
call reuses what matches, a failed run is a row, and a Dask LocalCluster gives the local table."""

import csv
import importlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

import tmps
from tmps import cli
from tmps.observables import first_swings
from tmps.study import StudyError

S = importlib.import_module("tmps.study")  # the module (``tmps.study`` is the function)
ROOT = Path(__file__).resolve().parents[1]
PIPE = str(ROOT / "scenes" / "pipe_in_tank.py")
# the pipe's coarsest build (the ci preset at l0 = 4 mm, Courant 0.4): 0.7 s in a few seconds a run,
# long enough for the column's first swing and so for real figures in the table
SETS = {"l0": "0.004", "courant": "0.4", "t_end": "0.7", "snapshot_every": "0.1", "series_every": "0.005"}
SMALL = ["--preset", "ci"] + [a for k, v in SETS.items() for a in ("--set", f"{k}={v}")]
GRID = ["--grid", "pipe_bottom=0.015,0.02"]


def read_rows(out: Path) -> list[dict]:
    with open(out / "study.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("args,needle", [
    (["--grid", "pipe_widht=0.01"], "--grid pipe_widht: unknown parameter (did you mean pipe_width"),
    (["--grid", "pipe_width=0.01,5"], "parameter 'pipe_width' = '5': must be a number in [0.002, 0.5]"),
    (["--grid", "pipe_width="], "a grid of zero runs"),
    ([], "no --grid given: a grid of zero runs"),
    (["--grid", "pipe_bottom=0.015,0.08"], "grid point pipe_bottom=0.08: pipe_bottom = 0.08 m must lie below"),
    (["--grid", "pipe_width=0.01,0.010"], "lists 0.01 twice"),
    (["--grid", "pipe_width=0.01", "--set", "pipe_width=0.02"], "also given by --set"),
    (["--grid", "pipe_width=0.01", "--set", "widht=1"], "unknown parameter 'widht'"),
])
def test_bad_grid_is_refused_in_one_line_before_any_run(tmp_path, capsys, args, needle):
    out = tmp_path / "study"
    rc = cli.main(["study", PIPE, "--preset", "classroom", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("tmps study: ") and needle in err, err
    assert not out.exists()  # nothing was made: no run started


def test_unreachable_cluster_is_refused_before_any_run(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed", reason="the cluster extra (dask[distributed]) is not installed")
    monkeypatch.setattr(S, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "study"
    rc = cli.main(["study", PIPE, *SMALL, *GRID, "--out", str(out), "--cluster", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "--cluster tcp://127.0.0.1:9: no Dask scheduler answered" in err
    assert not out.exists()


def test_python_api_refuses_a_grid_of_zero_runs():
    with pytest.raises(StudyError, match="zero runs"):
        tmps.study(PIPE, {"pipe_width": []}, preset="classroom")


def test_first_swings_of_a_damped_oscillation_about_its_rest_value():
    t = np.linspace(0.0, 2.0, 2001)
    T = 0.5
    y = 1.0 - np.exp(-t) * np.cos(2 * np.pi * t / T)  # starts at 0, peaks near t = T/2 at about 1 + e^-0.25
    f = first_swings(t, y, 1.0)
    assert f["first_period"] == pytest.approx(T, abs=2e-3)
    assert f["first_peak_t"] == pytest.approx(T / 2, abs=0.01)
    assert f["first_peak"] == pytest.approx(1 + np.exp(-T / 2), rel=0.01)
    assert f["second_max"] == pytest.approx(1 + np.exp(-3 * T / 2), rel=0.02)
    cut = first_swings(t[:300], y[:300], 1.0)  # ends before the column falls back: no period, no second maximum
    assert np.isfinite(cut["first_peak"]) and np.isnan(cut["first_period"]) and np.isnan(cut["second_max"])


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "local"
    rc = cli.main(["study", PIPE, *SMALL, *GRID, "--out", str(out), "--jobs", "2", "--quiet"])
    return rc, out, read_rows(out) if rc == 0 else []


@pytest.mark.slow  # real runs of the pipe: 40-55 s on the 2-core machine
def test_study_makes_a_run_folder_a_row_and_plots_for_every_grid_point(local_study):
    rc, out, _ = local_study
    assert rc == 0
    rows = read_rows(out)
    assert [r["pipe_bottom"] for r in rows] == ["0.015", "0.02"]
    for r in rows:
        man = json.loads((out / r["run"] / "manifest.json").read_text())
        assert r["status"] == "finished" == man["status"]
        assert man["params"]["pipe_bottom"] == float(r["pipe_bottom"]) and man["params"]["l0"] == 0.004
        assert float(r["predicted_rigid_column_period_s"]) == pytest.approx(
            man["predictions"]["rigid_column_period_s"])
        for k in ("first_peak_m", "first_peak_t_s", "first_period_s"):  # the scene's summary, measured
            assert np.isfinite(float(r[k])), k
    # a deeper lower end (0.015) has the longer column at rest and so the longer rigid-column period
    assert float(rows[0]["predicted_rigid_column_period_s"]) > float(rows[1]["predicted_rigid_column_period_s"])
    assert (out / "study.md").read_text().count("\n") == 2 + len(rows)
    assert (out / "plots" / "vs_pipe_bottom.png").stat().st_size > 10_000


@pytest.mark.slow  # real runs of the pipe: 40-55 s on the 2-core machine
def test_second_call_runs_only_the_new_grid_points_and_sets_aside_a_changed_run(local_study, capsys):
    rc, out, _ = local_study
    assert rc == 0
    before = {r["run"]: (out / r["run"] / "manifest.json").stat().st_mtime_ns for r in read_rows(out)}
    res = tmps.study(PIPE, {"pipe_bottom": "0.015,0.02,0.025"}, out=out, jobs=2, progress=False,
                     preset="ci", **SETS)
    assert (res.ran, res.reused) == (1, 2)
    assert len(res.rows) == 3 and all(r["status"] == "finished" for r in res.rows)
    for run, mtime in before.items():  # the reused runs were not touched
        assert (out / run / "manifest.json").stat().st_mtime_ns == mtime
    # a run made by other versions is not reused, and not overwritten: it is moved aside
    man_path = out / "runs" / "pipe_bottom=0.025" / "manifest.json"
    man = json.loads(man_path.read_text())
    man["versions"]["tmps"] = "0.0.1"
    man_path.write_text(json.dumps(man))
    res = tmps.study(PIPE, {"pipe_bottom": "0.025"}, out=out, jobs=1, progress=True,
                     preset="ci", **SETS)
    assert (res.ran, res.reused) == (1, 0)
    err = capsys.readouterr().err
    assert "pipe_bottom=0.025: running it again: other versions" in err
    kept = json.loads((out / "superseded" / "pipe_bottom=0.025" / "manifest.json").read_text())
    assert kept["versions"]["tmps"] == "0.0.1"


@pytest.mark.slow  # real runs of the pipe: 40-55 s on the 2-core machine
def test_failed_run_is_a_row_with_its_reason_and_the_study_goes_on(tmp_path, capsys):
    out = tmp_path / "study"
    # dt = 0.05 s at l0 = 4 mm: the column blows up in its first steps (the health check stops it)
    rc = cli.main(["study", PIPE, *SMALL, "--set", "t_end=0.3", "--grid", "dt=0.002,0.05", "--out", str(out),
                   "--jobs", "2", "--quiet"])
    err = capsys.readouterr().err
    rows = {r["dt"]: r for r in read_rows(out)}
    assert rc == 1 and "1 run(s) did not finish: runs/dt=0.05" in err
    assert rows["0.002"]["status"] == "finished"
    assert rows["0.05"]["status"] == "failed" and rows["0.05"]["reason"]


@pytest.mark.slow  # a LocalCluster's start and two more runs: about 30 s on the 2-core machine
def test_cluster_of_two_workers_gives_the_local_table(local_study, tmp_path, monkeypatch):
    pytest.importorskip("distributed", reason="the cluster extra (dask[distributed]) is not installed")
    from distributed import LocalCluster

    _, _, want = local_study
    monkeypatch.setenv("PYTHONPATH", str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))  # the workers' tmps
    out = tmp_path / "cluster"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        rc = cli.main(["study", PIPE, *SMALL, *GRID, "--out", str(out), "--cluster", lc.scheduler_address,
                       "--quiet"])
        assert rc == 0
    got = read_rows(out)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert len(want) == 2 and strip(got) == strip(want)


@pytest.mark.slow
def test_lesson_notebook_runs_top_to_bottom_at_ci_size(tmp_path, monkeypatch):
    """examples/pipe_width_lesson.ipynb through nbclient, its parameters cell at a CI size
    (two widths, 0.3 s: the column's first rise and peak); stored without outputs."""
    nbformat = pytest.importorskip("nbformat", reason="the test extra's nbformat is not installed")
    nbclient = pytest.importorskip("nbclient", reason="the test extra's nbclient is not installed")
    pytest.importorskip("ipykernel", reason="the test extra's ipykernel is not installed")
    path = ROOT / "examples" / "pipe_width_lesson.ipynb"
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") and not c.get("execution_count") for c in nb.cells if c.cell_type == "code")
    (params,) = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    params.source = (f"SCENE = {str(ROOT / 'scenes' / 'pipe_in_tank.py')!r}\nOUT = {str(tmp_path)!r}\n"
                     "WIDTHS = [0.010, 0.014]\nT_END = 0.3\nMY_WIDTH = 0.012")
    monkeypatch.setenv("PYTHONPATH", str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))  # this tmps
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT / "examples")}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 3  # the frame, the curves, the class's run
    assert (tmp_path / "study" / "study.csv").is_file() and (tmp_path / "mine" / "manifest.json").is_file()
