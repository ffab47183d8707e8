"""The Python API (tmps/api.py): tmps.run and tmps.load, and what a Run gives."""

import subprocess
import sys

import numpy as np
import pytest

import tmps
from tmps.params import ParameterError
from tmps.runner import RunDirExists


@pytest.fixture(scope="module")
def small_run(tmp_path_factory, scenes_dir):
    out = tmp_path_factory.mktemp("api") / "tank"
    return tmps.run(scenes_dir / "hydrostatic.py", out, l0=4e-3, t_end=0.03, snapshot_every=0.01,
                    progress=False, checkpoint_every=0)


@pytest.mark.slow
def test_a_run_gives_its_series_snapshots_and_manifest(small_run):
    s = small_run.series
    assert s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(0.03)
    assert isinstance(s["kinetic_energy"], np.ndarray) and len(s["kinetic_energy"]) == len(s["t"])
    assert len(small_run) == 4 and np.allclose(small_run.times(), [0, 0.01, 0.02, 0.03], atol=1e-3)
    snap = small_run.snapshot(0.012)
    assert abs(snap["t"] - 0.01) < 1e-3 and snap["pos"].shape[1] == 2
    assert [round(x["t"], 3) for x in small_run] == [round(t, 3) for t in small_run.times()]
    m = small_run.manifest
    assert m["scene"] == "hydrostatic" and m["status"] == "finished" and m["params"]["l0"] == 4e-3
    assert tmps.load(small_run.dir).manifest == m


@pytest.mark.slow
def test_a_run_draws_frames_and_plots_as_png_for_notebooks(small_run):
    png = small_run.frame(0.02, what="velocity")._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    assert small_run.plot()._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"
    assert small_run._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"
    assert small_run.render(what="pressure", times=[0.01, 0.03]) == 0
    assert len(list((small_run.dir / "frames").glob("pressure_*.png"))) == 2


@pytest.mark.slow
def test_bad_parameters_and_existing_results_raise_one_clear_error(small_run, scenes_dir):
    with pytest.raises(ParameterError, match="parameter 'l0'"):
        tmps.run(scenes_dir / "hydrostatic.py", small_run.dir.parent / "x", l0="abc")
    with pytest.raises(ParameterError, match="unknown parameter 'widht'"):
        tmps.run(scenes_dir / "hydrostatic.py", small_run.dir.parent / "x", widht=0.1)
    with pytest.raises(RunDirExists, match="force=True"):
        tmps.run(scenes_dir / "hydrostatic.py", small_run.dir, l0=4e-3, t_end=0.01)
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        tmps.load(small_run.dir.parent / "nothing")


def test_importing_tmps_loads_neither_taichi_nor_jupyter():
    code = "import sys, tmps; print('taichi' in sys.modules, 'IPython' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False", "False"]
