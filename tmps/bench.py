"""``tmps bench``: measure speed against accuracy, and the solver against scipy.

    tmps bench SCENE.py --vary l0=2e-3,1.38e-3 --vary cg_tol=1e-4,1e-8 [--set NAME=VALUE ...]
               [--reference NAME=VALUE ...] [--t-end S] [--jobs N] [--out DIR]
    tmps bench SCENE.py --solver [--set ...]    one step's matrix: our CG against scipy (and pyamg)

Each ``--vary`` axis is varied one at a time from the base settings (the
scene's defaults plus ``--set``).  The reference run is the base with, for
each varied parameter, its most accurate value (smallest l0, dt, dt_max,
courant and cg_tol; f64), unless ``--reference`` says otherwise.  Every run
is a separate ``tmps run`` process (a precision or thread count needs its own
``ti.init``); ``--jobs 2`` runs two at a time, each single-threaded, which on
a 2-core machine beats one run on two threads for sweeps (measured with Taichi
1.7.4: a parallel kernel launch costs about 0.1 ms on two threads, 0.015 ms on
one pinned thread, and at 20k particles one thread beat two for every kernel).

Written to DIR (default renders/bench/<scene>/): ``runs/<label>/`` (each
run's outputs), ``bench.csv``, ``bench.md`` (the table) and ``bench.png``
(error against wall time, Pareto front marked).

Errors: each scene declares its metric (``Scene.error_metric``), e.g. the
pipe's column-length RMS difference to the reference run relative to its
peak, the hydrostatic tank's pressure error against rho g (H - y), the dam
break's surge-front error against Martin and Moyce.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import subprocess
import sys
import time
import queue
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .errors import RunFileError
from .manifest import read_manifest
from .outputs.files import atomic_path, atomic_write_text, make_dir
from .outputs.series import read_series
from .params import ParameterError, parse_assignments
from .timing import STAGES

ACCURATE = {"l0": min, "dt": min, "courant": min, "cg_tol": min, "dt_max": min}


def add_bench_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene script")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="a parameter and its values, varied one at a time from the base (repeatable)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="base setting (repeatable)")
    p.add_argument("--reference", action="append", default=[], metavar="NAME=VALUE",
                   help="override of the reference run (repeatable)")
    p.add_argument("--t-end", help="simulated time of every run (s)")
    p.add_argument("--jobs", type=int, default=1, help="runs at a time (each single-threaded when > 1)")
    p.add_argument("--out", help="bench folder (default renders/bench/<scene>)")
    p.add_argument("--solver", action="store_true", help="compare one step's pressure solve with scipy/pyamg")
    p.add_argument("--steps", type=int, default=50, help="--solver: steps before the matrix is taken")
    p.add_argument("--against", action="append", default=[], metavar="DIR[=LABEL]",
                   help="draw another bench folder's points and Pareto front on the plot (e.g. an older version's)")
    p.add_argument("--point", action="append", default=[], metavar="LABEL=WALL_S,ERROR",
                   help="draw one outside point on the plot, e.g. a peer code's run (repeatable)")
    p.add_argument("--replot", action="store_true", help="redraw the plot from --out's bench.csv; run nothing")


def settings(base: dict, vary: dict[str, list[str]], reference: dict) -> list[tuple[str, dict]]:
    """[(label, overrides)]: the reference, the base, then each axis value."""
    ref = dict(base)
    for name, values in vary.items():
        nums = [float(v) for v in values if _is_number(v)]
        if name in ACCURATE and nums:
            ref[name] = repr(ACCURATE[name](nums))
        elif name == "precision":
            ref[name] = "f64"
    ref.update(reference)
    out = [("reference", ref), ("base", dict(base))]
    for name, values in vary.items():
        for v in values:
            ov = dict(base, **{name: v})
            if ov != base and ov != ref:
                out.append((f"{name}={v}", ov))
    return out


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def core_queue(jobs: int) -> queue.Queue:
    """The core indices 0 .. jobs - 1, one per concurrent run, for ``run_on_a_core``."""
    cores = queue.Queue()
    for k in range(jobs):
        cores.put(k)
    return cores


def run_on_a_core(cmd: list[str], cores: queue.Queue | None, env: dict | None = None,
                  **kwargs) -> subprocess.CompletedProcess:
    """``subprocess.run(cmd, **kwargs)`` holding a core from ``cores`` for the run's duration, the
    process pinned to it (``TMPS_CORE``, ``backend.pin_to_one_core``), so no two concurrent runs
    share one; ``cores`` None: unpinned."""
    if cores is None:
        return subprocess.run(cmd, env=env, **kwargs)
    core = cores.get()
    try:
        return subprocess.run(cmd, env=dict(env if env is not None else os.environ, TMPS_CORE=str(core)), **kwargs)
    finally:
        cores.put(core)


def run_one(scene: str, label: str, overrides: dict, t_end: str | None, out: Path, single_thread: bool,
            cores: queue.Queue | None = None) -> dict:
    """One ``tmps run`` subprocess; returns its manifest, or a failure record.  With
    ``cores`` (``core_queue``) the run takes a core for its duration (``run_on_a_core``)."""
    run_dir = out / "runs" / label.replace("/", "_")
    ov = dict(overrides)
    if single_thread:
        ov.setdefault("threads", "1")
    args = [sys.executable, "-m", "tmps.cli", "run", "--no-render", scene, "--out", str(run_dir), "--force", "--quiet",
            "--checkpoint-every", "0", "--snapshot-every", "0"]
    if t_end:
        args += ["--t-end", t_end]
    for k, v in ov.items():
        args += ["--set", f"{k}={v}"]
    t0 = time.monotonic()
    proc = run_on_a_core(args, cores, capture_output=True, text=True)
    man_path = run_dir / "manifest.json"
    try:
        man = read_manifest(man_path)
    except RunFileError as e:  # the run never started (refused) or its manifest is damaged
        man = {"status": "failed", "reason": proc.stderr[-500:] if not man_path.exists() else str(e)}
    man["bench_wall_s"] = time.monotonic() - t0
    man["label"], man["run_dir"] = label, str(run_dir)
    return man


def errors(scene, series: dict, ref: dict) -> dict:
    """The scene's own error metric (``Scene.error_metric``) of a run's series against
    the reference run's; nan where the scene declares none."""
    if scene.error_metric is None:
        return {"error": float("nan")}
    return scene.error_metric(series, ref)


def _plot_extras(args) -> tuple[list, list]:
    """(--against: [(label, rows)], --point: [(label, wall_s, error)])."""
    against = []
    for item in args.against:
        d, _, label = item.partition("=")
        against.append((label or Path(d).name, read_table(Path(d) / "bench.csv")))
    points = []
    for item in args.point:
        label, _, xy = item.rpartition("=")
        try:
            x, y = (float(v) for v in xy.split(","))
        except ValueError:
            raise ParameterError(f"--point {item!r}: expected LABEL=WALL_S,ERROR with two numbers") from None
        points.append((label, x, y))
    return against, points


def read_table(path: Path) -> list[dict]:
    """A bench.csv back as rows (numbers as floats)."""
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist (a bench folder holds bench.csv)")
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            rows.append({k: (float(v) if _is_number(v) else v) for k, v in r.items()})
    return rows


def bench(args) -> int:
    from .scene import GeometryError, SceneScriptError, load_module, load_scene, resolve_values

    try:
        extras = _plot_extras(args)
    except (ParameterError, FileNotFoundError) as e:
        print(f"tmps bench: {e}", file=sys.stderr)
        return 2
    if args.replot:
        out = Path(args.out or "")
        try:
            rows = read_table(out / "bench.csv")
        except FileNotFoundError as e:
            print(f"tmps bench --replot: {e}", file=sys.stderr)
            return 2
        plot_pareto(rows, out / "bench.png", *extras)
        print(f"tmps bench: redrew {out / 'bench.png'}")
        return 0

    label = "base"
    try:
        mod = load_module(args.scene)
        base = parse_assignments(args.set)
        base_scene = load_scene(mod, overrides=base)  # for its error metric (no Taichi)
        vary = {k: v.split(",") for k, v in parse_assignments(args.vary).items()}
        runs = settings(base, vary, parse_assignments(args.reference))
        for label, ov in runs:  # every setting is checked before the first run starts
            resolve_values(mod, None, ov)
    except (ParameterError, GeometryError, SceneScriptError, FileNotFoundError, ValueError) as e:
        print(f"tmps bench: setting {label!r}: {e}", file=sys.stderr)
        return 2
    out = Path(args.out or Path("renders") / "bench" / mod.NAME)
    make_dir(out)
    single = args.jobs > 1
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        cores = core_queue(args.jobs) if single else None  # each concurrent run pinned to its own core
        mans = list(pool.map(lambda lr: run_one(args.scene, lr[0], lr[1], args.t_end, out, single, cores), runs))
    ref_man = mans[0]
    if ref_man.get("status") != "finished":
        print(f"tmps bench: the reference run failed: {ref_man.get('reason')}", file=sys.stderr)
        return 1
    ref_series = read_series(Path(ref_man["run_dir"]) / "series.csv")
    rows = []
    for (label, ov), man in zip(runs, mans):
        row = {"setting": label}
        row.update(_row(man, ref_series, base_scene))
        rows.append(row)
    write_table(rows, out)
    plot_pareto(rows, out / "bench.png", *extras)
    print((out / "bench.md").read_text())
    failed = [r["setting"] for r in rows if r.get("status") != "finished"]
    if failed:
        print(f"tmps bench: {len(failed)} run(s) did not finish: {', '.join(failed)} "
              f"(their reasons are in bench.csv and runs/*/manifest.json)", file=sys.stderr)
        return 1
    return 0


def _row(man: dict, ref_series: dict, scene) -> dict:
    if man.get("status") != "finished":
        return {"status": man.get("status", "failed"), "reason": " ".join(man.get("reason", "").split())[-200:]}
    series = read_series(Path(man["run_dir"]) / "series.csv")
    c = man["counts"]
    steps = max(1, man["steps"] - man.get("timed_from_step", 0))
    st = man.get("stage_seconds", {})
    row = {"status": "finished", "fluid": c["fluid"], "wall": c["wall"], "dummy": c["dummy"],
           "steps": man["steps"], "wall_s": round(man["wall_s"], 2),
           "ms_per_step": round(1000 * sum(st.values()) / steps, 3),
           "cg_iterations": round(float(np.mean(series["cg_iterations"][1:])), 1),
           "l0": man["params"]["l0"], "dt": man["params"]["dt"], "cg_tol": man["params"]["cg_tol"],
           "precision": man["params"]["precision"], "threads": man["params"]["threads"]}
    for s in STAGES:
        row["ms_" + s] = round(1000 * st.get(s, 0.0) / steps, 3)
    row.update(errors(scene, series, ref_series))
    return row


def write_table(rows: list[dict], out: Path) -> None:
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    f = io.StringIO()
    w = csv.DictWriter(f, fieldnames=cols)
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(out / "bench.csv", f.getvalue())
    show = ["setting", "fluid", "steps", "wall_s", "ms_per_step", "cg_iterations", "error", "peak_err", "peak_t_err"]
    show += [c for c in cols if c.startswith("ms_") and c != "ms_per_step" and any(r.get(c) for r in rows)]
    show = [c for c in show if c in cols]
    lines = ["| " + " | ".join(show) + " |", "|" + "---|" * len(show)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c, "")) for c in show) + " |")
    atomic_write_text(out / "bench.md", "\n".join(lines) + "\n")


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats in both coordinates (lower is better)."""
    front = []
    for i, (a, b) in enumerate(points):
        if not any((c <= a and d <= b) and (c < a or d < b) for j, (c, d) in enumerate(points) if j != i):
            front.append(i)
    return front


def _finished(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "finished" and r["setting"] != "reference"
            and np.isfinite(float(r.get("error", np.nan)))]


def plot_pareto(rows: list[dict], path: Path, against: list | None = None, points: list | None = None) -> None:
    """Error against wall time with the Pareto front; ``against`` adds other benches'
    points and fronts in grey ([(label, rows)]), ``points`` single outside points
    ([(label, wall_s, error)])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = _finished(rows)
    if not ok:
        return
    pts = [(float(r["wall_s"]), max(float(r["error"]), 1e-12)) for r in ok]
    front = set(pareto_front(pts))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k, (label, other) in enumerate(against or []):
        o = _finished(other)
        opts = [(float(r["wall_s"]), max(float(r["error"]), 1e-12)) for r in o]
        if not opts:
            continue
        grey = ("0.55", "0.75", "0.35")[k % 3]
        ax.plot(*zip(*opts), "s", color=grey, ms=4)
        of = sorted(opts[i] for i in pareto_front(opts))
        ax.plot([p[0] for p in of], [p[1] for p in of], "--", color=grey, lw=1, label=f"Pareto front, {label}")
    for label, x, y in points or []:
        ax.plot(x, y, "*", ms=12, color="C2", label=label)
    for i, (r, (x, y)) in enumerate(zip(ok, pts)):
        ax.plot(x, y, "o", color="C3" if i in front else "C0")
        ax.annotate(r["setting"], (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    fx = sorted((pts[i] for i in front))
    ax.plot([p[0] for p in fx], [p[1] for p in fx], "-", color="C3", lw=1, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("error (the scene's metric)")
    ax.margins(x=0.08, y=0.12)  # no point on the frame
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the axes: it hides no point
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)


def compare_solvers(args) -> int:
    """Time one step's pressure solve: our CG (jacobi, ssor, ssor deflated) against scipy's CG (and pyamg)."""
    import scipy.sparse.linalg as spla

    from dataclasses import replace

    from . import backend
    from .scene import load_scene
    from .stepper import Solver
    from .timestep import choose_dt

    backend.init(threads=None)
    scene = load_scene(args.scene, overrides=parse_assignments(args.set))
    solver = Solver(scene)
    solver.initialise()
    dt = 0.0
    for _ in range(args.steps):
        dt = choose_dt(scene, solver.last.max_speed, dt)
        solver.step(dt)
    ps = solver.pressure
    A_full, b_full = ps.scipy()
    unk = solver.pressure.unknowns(solver.state)
    A, b = A_full[unk][:, unk].tocsr(), b_full[unk]
    tol = scene.numerics.solver.cg_tol
    x_keep = ps.p_solve.to_numpy()
    results = []
    deflated = ps.deflated  # the coarse storage exists only where the scene deflates (the default)
    variants = [("jacobi", "jacobi", False), ("ssor", "ssor", False)]
    variants += [("ssor deflated", "ssor", True)] if deflated else []
    for name, precond, defl in variants:
        ps.settings = replace(ps.settings, precond=precond)
        ps.deflated = defl
        ps.p_solve.fill(0.0)
        solver.solve_pressure()  # compile
        times = []
        for _ in range(3):
            ps.p_solve.fill(0.0)
            t0 = time.perf_counter()
            info = solver.solve_pressure()
            times.append(time.perf_counter() - t0)
        results.append((f"tmps {name}", min(times), info.iterations, info.residual))
    ps.deflated = deflated
    ps.p_solve.from_numpy(x_keep)
    d = A.diagonal()
    M = spla.LinearOperator(A.shape, matvec=lambda v: v / d)
    for name, Mop in (("scipy cg jacobi", M),):
        its = [0]
        times = []
        for _ in range(3):
            its[0] = 0
            t0 = time.perf_counter()
            x, info = spla.cg(A, b, rtol=tol, maxiter=10000, M=Mop, callback=lambda xk: its.__setitem__(0, its[0] + 1))
            times.append(time.perf_counter() - t0)
        results.append((name, min(times), its[0], float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))))
    try:
        import pyamg

        t0 = time.perf_counter()
        ml = pyamg.smoothed_aggregation_solver(A)
        setup = time.perf_counter() - t0
        res = []
        t0 = time.perf_counter()
        x = ml.solve(b, tol=tol, accel="cg", residuals=res)
        results.append((f"pyamg sa+cg (setup {setup * 1000:.0f} ms)", time.perf_counter() - t0 + setup, len(res) - 1,
                        float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))))
    except ImportError:
        pass
    n = A.shape[0]
    print(f"pressure solve of one step: {n} unknowns, {A.nnz} non-zeros, tol {tol:g}, from x = 0, "
          f"{os.cpu_count()} cores")
    print("| solver | time (ms) | iterations | ms / iteration | true residual |\n|---|---|---|---|---|")
    for name, t, it, res in results:
        print(f"| {name} | {1000 * t:.1f} | {it} | {1000 * t / max(it, 1):.3f} | {res:.1e} |")
    return 0


def bench_command(args) -> int:
    return compare_solvers(args) if args.solver else bench(args)
