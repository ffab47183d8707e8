"""The benchmark scripts that take the solver apart (stage by stage, outside ``tmps run``) still
run against the current solver: a change to a stage's signature broke ``solve_step.py`` once
unnoticed.  Each runs in its own process (one ``ti.init`` per process) on a coarse dam break."""

import pytest
import subprocess
import sys

from conftest import ROOT

SMALL = ["scenes/dam_break.py", "--set", "l0=0.005", "--dt", "4e-4", "--steps", "5"]


def _run(script, *args):
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *SMALL, *args], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def _table(text, first):
    """The rows of a markdown table whose first cell is ``first``, as lists of cells."""
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if line.startswith("| " + first)]


@pytest.mark.slow
def test_solve_step_times_both_solvers_and_their_fixed_cost():
    text = _run("solve_step.py", "--repeat", "1")
    rows = {r[0]: r for r in _table(text, "ssor")}
    assert set(rows) == {"ssor", "ssor deflated", "ssor, cap 0", "ssor deflated, cap 0"}
    assert int(rows["ssor"][3]) > 0 and int(rows["ssor deflated"][3]) > 0
    assert int(rows["ssor, cap 0"][3]) == 0
    assert float(rows["ssor deflated"][4]) <= 1e-6  # the true residual meets the default tolerance


@pytest.mark.slow
def test_omega_prototype_counts_iterations_for_each_omega():
    text = _run("omega_prototype.py")
    rows = [r for r in _table(text, "1.") if len(r) == 3]
    assert [r[0] for r in rows] == ["1.0", "1.2", "1.4", "1.6"], text
    assert all(0 < int(r[1]) <= int(r[2]) for r in rows)  # the deflation never costs iterations here


@pytest.mark.slow
def test_kernel_profile_lists_the_solver_kernels():
    text = _run("kernel_profile.py", "--warm", "2")
    assert "pcg_ssor_deflated" in text and "divergence_and_matrix" in text  # the default path's matrix kernel


def test_launch_overhead_times_both_launch_paths():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "launch_overhead.py"), "--calls", "200"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [r for r in _table(out.stdout, "") if r[0] not in ("kernel", "---")]
    assert len(rows) == 5, out.stdout
    assert all(float(r[1]) > 0 and float(r[2]) > 0 for r in rows)


@pytest.mark.slow
def test_list_order_twins_are_round_off_twins(tmp_path):
    """benchmarks/list_order_twins.py: the twins of a shifted neighbour grid run the same physics
    with their sums in another order, so after 25 steps of the 2 mm pipe they differ, by round-off
    grown through the flow (measured: 2e-11 m, 1e-8 l0), far below anything physical (bound:
    1e-6 l0), and both get a row of the table."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "list_order_twins.py"), "scenes/pipe_in_tank.py",
                          str(tmp_path), "--shifts", "0,0.5", "--set", "l0=2e-3", "--set", "t_end=0.01",
                          "--set", "snapshot_every=0.01", "--label", "smoke"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = _table(out.stdout, "smoke")
    assert [r[1] for r in rows] == ["0", "0.5"], out.stdout
    import numpy as np

    a, b = (np.load(tmp_path / f"shift_{s}" / "snapshots" / "snap_000001.npz") for s in ("0", "0.5"))
    d = np.abs(a["pos"] - b["pos"]).max()
    assert 0.0 < d < 1e-6 * 2e-3


@pytest.mark.slow
def test_neumann_wall_normals_leave_list_order_twins_round_off_twins(tmp_path):
    """The regularised scheme's Neumann walls (each wall particle's own normal): two list orders of
    the 2 mm pipe stay round-off twins over 25 steps.  Measured 4.1e-6 m apart (2e-3 l0) while a
    wall particle whose solid sides cancel took the direction of its round-off as its normal, a
    direction that changes with the list order; 1.8e-11 m once such a particle has no normal
    (kernels/pressure.py, wall_normals).  Bound: 1e-6 l0, as for the paper model's twins above."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "list_order_twins.py"), "scenes/pipe_in_tank.py",
                          str(tmp_path), "--shifts", "0,0.5", "--set", "l0=2e-3", "--set", "t_end=0.01",
                          "--set", "snapshot_every=0.01", "--set", "scheme=regularised", "--ref", "none"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    import numpy as np

    a, b = (np.load(tmp_path / f"shift_{s}" / "snapshots" / "snap_000001.npz") for s in ("0", "0.5"))
    d = np.abs(a["pos"] - b["pos"]).max()
    assert 0.0 < d < 1e-6 * 2e-3
