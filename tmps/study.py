"""``tmps study``: the full grid of runs of a scene over some of its parameters, a table and plots.

    tmps study SCENE.py --grid NAME=V1,V2,... [--grid ...] [--preset NAME] [--set NAME=VALUE ...]
               [--out DIR] [--jobs N] [--cluster ADDRESS] [--quiet]
    tmps.study(SCENE, {"pipe_width": [0.008, 0.01], "pipe_bottom": [0.015, 0.02]}, preset="classroom")

Every grid point (the product of the ``--grid`` axes, on top of the preset and ``--set``) is
resolved and its scene built before any run starts, so a parameter or geometry error refuses the
whole study in one line (``StudyError``, ``ParameterError``, ``GeometryError``).  Each point is an
ordinary run folder, ``DIR/runs/<name=value,...>/``, made by ``tmps run`` as a subprocess (one
Taichi backend per run; no rendering: ``tmps render`` on a folder draws it).

Written to DIR (default renders/study/<scene>/): ``study.csv`` and ``study.md`` (one row per grid
point: its grid values, status, the scene's key figures from its ``summary(series)``, the scene's
``predictions``, wall time, and the reason of a run that did not finish) and
``plots/vs_<axis>.png`` (each figure against each grid axis, one line per combination of the other
axes, the prediction the scene pairs with a figure, ``summary_predictions``, drawn dashed).

Resumable: a run folder already there is reused when it finished with the same resolved
parameters, scheme and versions (the manifest's ``params``, ``scheme`` and ``versions``: tmps,
taichi, numpy, python); a finished run that differs is moved aside to ``DIR/superseded/`` (never
overwritten), a failed or interrupted one is run again.  A run that fails is a row with its reason;
the study goes on.  A progress line per completed run gives runs done, failed and time left.

Where the runs go: local processes, ``--jobs`` at a time (default: one per core), each pinned to a
core of its own through the bench's core queue (``bench.core_queue``, ``bench.run_on_a_core``); or,
with ``--cluster ADDRESS``, tasks of a Dask distributed scheduler (``pip install -e ".[cluster]"``),
each running ``tmps run`` as a subprocess on its worker into DIR, which the workers must share
with this machine.  An address that does not answer is refused before any run.
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import RunFileError
from .params import ParameterError, parse_assignments

CONNECT_TIMEOUT_S = 10.0  # how long --cluster waits for its scheduler to answer


class StudyError(ValueError):
    """A study that cannot start: its grid, output folder or cluster; the message is one line."""


@dataclass
class Point:
    """One grid point: its grid values, the run folder, and what its built scene says."""

    label: str  # name=value,... (also its folder name under runs/)
    grid: dict[str, Any]  # the grid values, coerced
    overrides: dict[str, str]  # everything --set gives the run (base and grid), as command-line strings
    run_dir: Path
    values: dict[str, Any]  # every resolved parameter
    predictions: dict[str, float] = field(default_factory=dict)
    summary: Callable[[dict], dict] | None = None
    pairs: dict[str, str] = field(default_factory=dict)  # figure -> the prediction it is drawn against


@dataclass
class Study:
    """What ``study`` made: the rows of the table and the files."""

    out: Path
    rows: list[dict]
    axes: list[str]
    figures: list[str]
    ran: int = 0
    reused: int = 0

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r["status"] != "finished"]

    def runs(self):
        """The run folders as ``tmps.Run``, in the table's order."""
        from .api import Run

        return [Run(self.out / r["run"]) for r in self.rows if (self.out / r["run"] / "manifest.json").is_file()]

    def _repr_markdown_(self) -> str:  # a notebook shows the table
        return (self.out / "study.md").read_text()


# -- the grid -----------------------------------------------------------------------------------------
def parse_grid(items: list[str]) -> dict[str, list[str]]:
    """``["a=1,2", "b=x"]`` -> ``{"a": ["1", "2"], "b": ["x"]}``; refuses a malformed item, a name
    given twice and an axis without values."""
    grid: dict[str, list[str]] = {}
    for item in items:
        name, eq, vals = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise StudyError(f"--grid {item!r}: expected NAME=V1,V2,... (a scene parameter and its values)")
        if name in grid:
            raise StudyError(f"--grid {name} is given twice; give each parameter once, with all its values")
        values = [v.strip() for v in vals.split(",") if v.strip()]
        if not values:
            raise StudyError(f"--grid {name}= lists no values: a grid of zero runs (give NAME=V1,V2,...)")
        grid[name] = values
    return grid


def _cli_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def _label_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return format(v, ".10g") if isinstance(v, float) else str(v)


def _normal(obj: Any) -> Any:
    """``obj`` as the manifest's JSON reads back (tuples as lists, numpy scalars as numbers)."""
    from .outputs.files import _json_default

    return json.loads(json.dumps(obj, default=_json_default))


def plan(scene: str | Path, grid: Mapping[str, list], preset: str | None, base: Mapping[str, Any],
         out: Path) -> tuple[Any, list[Point]]:
    """(scene module, the grid points in order): every point resolved and its scene built, so a
    bad value or geometry raises here (ParameterError, GeometryError, StudyError) before any run."""
    from .scene import load_module, load_scene, resolve_values

    mod = load_module(scene)
    resolve_values(mod, preset, {k: v if isinstance(v, str) else _cli_value(v) for k, v in base.items()})
    if not grid:
        raise StudyError("no --grid given: a grid of zero runs (give --grid NAME=V1,V2,..., repeatable)")
    spec = mod.PARAMETERS
    axes: dict[str, list] = {}
    for name, values in grid.items():
        if name not in spec:
            close = [n for n in spec if n.startswith(name[:3])]
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise StudyError(f"--grid {name}: unknown parameter{hint}; 'tmps params {scene}' lists them")
        if name in base:
            raise StudyError(f"--grid {name} is also given by --set; give it in one place")
        values = list(values)
        if not values:
            raise StudyError(f"--grid {name} lists no values: a grid of zero runs")
        coerced = []
        for v in values:
            try:
                c = spec[name].coerce(name, v)
            except ParameterError as e:
                raise StudyError(f"--grid {name}: {e}") from None
            if c in coerced:
                raise StudyError(f"--grid {name} lists {_label_value(c)} twice; give each value once")
            coerced.append(c)
        axes[name] = coerced
    base_str = {k: v if isinstance(v, str) else _cli_value(v) for k, v in base.items()}
    points = []
    for combo in itertools.product(*axes.values()):
        g = dict(zip(axes, combo))
        label = ",".join(f"{k}={_label_value(v)}" for k, v in g.items())
        ov = {**base_str, **{k: _cli_value(v) for k, v in g.items()}}
        try:
            sc = load_scene(mod, preset=preset, overrides=ov)
        except (ParameterError, ValueError) as e:  # GeometryError is a ValueError
            raise type(e)(f"grid point {label}: {e}") from None
        points.append(Point(label, g, ov, out / "runs" / label, dict(sc.values), dict(sc.predictions),
                            sc.summary, dict(sc.summary_predictions)))
        del sc  # the particles are not needed any more
    return mod, points


# -- resume -----------------------------------------------------------------------------------------
def versions() -> dict[str, str]:
    """What a manifest records under ``versions`` for a run made now (no Taichi import)."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    import numpy as np

    from . import __version__

    try:
        ti = version("taichi")
    except PackageNotFoundError:
        ti = "?"
    return {"tmps": __version__, "taichi": ti, "numpy": np.__version__, "python": platform.python_version()}


def reuse(point: Point, now: dict[str, str]) -> tuple[bool, str]:
    """(True, "") when ``point``'s folder holds a finished run of the same resolved parameters,
    scheme and versions; else (False, why not), "" where there is no run."""
    from . import schemes
    from .manifest import read_manifest

    path = point.run_dir / "manifest.json"
    if not path.exists():
        return False, ""
    try:
        man = read_manifest(path)
    except RunFileError as e:
        return False, str(e)
    if man.get("status") != "finished":
        return False, f"its status is {man.get('status')!r}"
    if man.get("params") != _normal(point.values):
        diff = sorted(k for k, v in _normal(point.values).items() if (man.get("params") or {}).get(k) != v)
        return False, "other parameters (" + ", ".join(diff[:5]) + ")"
    if man.get("scheme") != _normal(schemes.describe(point.values)):
        return False, "another scheme"
    if man.get("versions") != now:
        return False, f"other versions ({man.get('versions')} against {now})"
    return True, ""


def _set_aside(point: Point, out: Path) -> Path:
    """Move a finished run that no longer matches to DIR/superseded/<label>[.N]/ (never overwritten)."""
    from .outputs.files import make_dir

    make_dir(out / "superseded")
    k, dest = 0, out / "superseded" / point.label
    while dest.exists():
        k += 1
        dest = out / "superseded" / f"{point.label}.{k}"
    try:
        os.replace(point.run_dir, dest)
    except OSError as e:
        from .errors import OutputError

        raise OutputError(dest, e) from None
    return dest


# -- running ----------------------------------------------------------------------------------------
def run_args(scene: Path, point: Point, preset: str | None) -> list[str]:
    """The ``tmps run`` arguments of a point (after ``python -m tmps.cli``)."""
    args = ["run", str(scene), "--out", str(point.run_dir), "--force", "--quiet", "--no-render",
            "--checkpoint-every", "0"]
    if preset:
        args += ["--preset", preset]
    for k, v in point.overrides.items():
        args += ["--set", f"{k}={v}"]
    return args


def run_task(args: list[str]) -> dict:
    """One ``tmps run`` subprocess where this runs (a local thread or a Dask worker):
    {rc, stderr (its last lines), wall_s}."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "tmps.cli", *args], capture_output=True, text=True)
    return {"rc": proc.returncode, "stderr": proc.stderr[-2000:], "wall_s": time.monotonic() - t0}


def _local_env() -> dict:
    """The environment of a local run: this process's, with this tmps first on the path, so the
    runs are made by the code that planned them."""
    root = str(Path(__file__).resolve().parents[1])
    path = os.environ.get("PYTHONPATH", "")
    return dict(os.environ, PYTHONPATH=root + (os.pathsep + path if path else ""))


def _run_local(args: list[str], cores, env) -> dict:
    from .bench import run_on_a_core

    t0 = time.monotonic()
    proc = run_on_a_core([sys.executable, "-m", "tmps.cli", *args], cores, env=env, capture_output=True, text=True)
    return {"rc": proc.returncode, "stderr": proc.stderr[-2000:], "wall_s": time.monotonic() - t0}


def connect(address: str, timeout: float | None = None):
    """A ``distributed.Client`` on ``address``; StudyError (one line) where dask is missing or
    nothing answers there within ``timeout`` s (default ``CONNECT_TIMEOUT_S``)."""
    try:
        from distributed import Client
    except ImportError:
        raise StudyError("--cluster needs dask's distributed scheduler, which is not installed: "
                         "pip install -e \".[cluster]\" (or run without --cluster)") from None
    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    try:
        import logging

        logging.getLogger("distributed").setLevel(logging.CRITICAL)  # its retries are not the user's news
        return Client(address, timeout=timeout, set_as_default=False)
    except Exception as e:  # OSError, TimeoutError, ValueError (a malformed address), ...
        why = " ".join(str(e).split())[:200] or type(e).__name__
        raise StudyError(f"--cluster {address}: no Dask scheduler answered ({why}); start one "
                         "(dask scheduler, or a LocalCluster) and give its address, e.g. tcp://host:8786") from None


class _Progress:
    """The study's progress line: runs done, failed, time left."""

    def __init__(self, total: int, reused: int, width: int, on: bool):
        self.total, self.done, self.failed, self.width, self.on = total, reused, 0, max(1, width), on
        self.walls: list[float] = []
        self.t0 = time.monotonic()

    def show(self, label: str, status: str, wall_s: float) -> None:
        self.done += 1
        self.failed += status != "finished"
        self.walls.append(wall_s)
        if not self.on:
            return
        left = self.total - self.done
        each = sorted(self.walls)[len(self.walls) // 2]
        eta = math.ceil(left / self.width) * each
        print(f"study: {self.done}/{self.total} runs done, {self.failed} failed, about {_dur(eta)} left "
              f"({label}: {status} in {wall_s:.1f} s)", file=sys.stderr, flush=True)


def _dur(s: float) -> str:
    return f"{s:.0f} s" if s < 90 else f"{s / 60:.0f} min" if s < 5400 else f"{s / 3600:.1f} h"


# -- the table and the plots --------------------------------------------------------------------------
def _row(point: Point, out: Path, axes: list[str], done: dict | None) -> dict:
    """The table row of a point from its run folder; ``done`` the run's task record (None: reused)."""
    from .manifest import read_manifest
    from .outputs.series import read_series

    row: dict[str, Any] = {"run": str(point.run_dir.relative_to(out)), **{a: point.grid[a] for a in axes}}
    try:
        man = read_manifest(point.run_dir / "manifest.json")
    except RunFileError as e:
        last = (done or {}).get("stderr", "").strip().splitlines()
        reason = last[-1] if last else str(e)
        if out.is_absolute() and not point.run_dir.parent.is_dir():
            reason += f" (the run folder {point.run_dir} is not visible here: the workers must share it)"
        return {**row, "status": "failed", "reason": " ".join(reason.split())[-300:]}
    row["status"] = man.get("status", "failed")
    figures: dict[str, float] = {}
    if row["status"] == "finished" and point.summary is not None:
        try:
            figures = point.summary(read_series(point.run_dir / "series.csv"))
        except RunFileError as e:
            row["status"], man["reason"] = "failed", str(e)
    row.update({k: float(v) for k, v in figures.items()})
    row.update({f"predicted_{k}": v for k, v in point.predictions.items()})
    row["wall_s"] = round(float(man.get("wall_s", float("nan"))), 2)
    if row["status"] != "finished":
        reason = man.get("reason") or ""
        if done and not reason:
            reason = (done["stderr"].strip().splitlines() or [""])[-1]
        row["reason"] = " ".join(str(reason).split())[-300:]
    return row


def write_table(rows: list[dict], out: Path) -> None:
    """study.csv (every column, full precision) and study.md (figures to 4 significant digits)."""
    from .outputs.files import atomic_write_text

    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    if "reason" in cols:  # last: it is long
        cols = [c for c in cols if c != "reason"] + ["reason"]
    f = io.StringIO()
    w = csv.DictWriter(f, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(out / "study.csv", f.getvalue())
    show = [c for c in cols if c != "run"]
    lines = ["| " + " | ".join(show) + " |", "|" + "---|" * len(show)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c, "")) for c in show) + " |")
    atomic_write_text(out / "study.md", "\n".join(lines) + "\n")


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def plot_study(rows: list[dict], axes: list[str], figures: list[str], pairs: dict[str, str], out: Path) -> list[Path]:
    """plots/vs_<axis>.png for each grid axis: a panel per figure against that axis, a line per
    combination of the other axes' values; the prediction paired with a figure dashed."""
    from matplotlib.figure import Figure  # no pyplot: the backend of a notebook's kernel stays as it is

    from .outputs.files import atomic_path

    written = []
    if not figures:
        return written
    for axis in axes:
        others = [a for a in axes if a != axis]
        xs = list(dict.fromkeys(r[axis] for r in rows))
        numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
        xpos = (lambda x: x) if numeric else (lambda x: xs.index(x))  # noqa: E731
        groups: dict[tuple, list[dict]] = {}
        for r in rows:
            groups.setdefault(tuple(r[a] for a in others), []).append(r)
        ncol = min(2, len(figures))
        nrow = math.ceil(len(figures) / ncol)
        fig = Figure(figsize=(5.2 * ncol, 3.4 * nrow))
        axs = fig.subplots(nrow, ncol, squeeze=False)
        for k, name in enumerate(figures):
            ax = axs[k // ncol][k % ncol]
            for c, (key, rs) in enumerate(groups.items()):
                rs = sorted(rs, key=lambda r: xpos(r[axis]))
                tag = ", ".join(f"{a} = {_label_value(v)}" for a, v in zip(others, key)) or "measured"
                x = [xpos(r[axis]) for r in rs]
                ax.plot(x, [float(r.get(name, math.nan)) for r in rs], "o-", color=f"C{c}", label=tag)
                pred = pairs.get(name)
                if pred and any(f"predicted_{pred}" in r for r in rs):
                    ax.plot(x, [float(r.get(f"predicted_{pred}", math.nan)) for r in rs], "x--", color=f"C{c}",
                            lw=1, label=f"{pred}" + (f" ({tag})" if others else ""))
            ax.set_xlabel(axis)
            ax.set_ylabel(name)
            if not numeric:
                ax.set_xticks(range(len(xs)), [str(x) for x in xs])
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        for k in range(len(figures), nrow * ncol):
            axs[k // ncol][k % ncol].set_visible(False)
        fig.suptitle(f"the key figures against {axis} (dashed: the scene's prediction)", fontsize=10)
        fig.tight_layout()
        path = out / "plots" / f"vs_{axis}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=100)
        written.append(path)
    return written


# -- the study ----------------------------------------------------------------------------------------
def study(scene, grid: Mapping[str, Any], *, preset: str | None = None, out=None, jobs: int | None = None,
          cluster: str | None = None, progress: bool = True, connect_timeout: float | None = None,
          **params) -> Study:
    """Run the full grid of ``scene`` (a scene script's path) over ``grid`` ({name: [values]}, or
    {name: "v1,v2"}), ``params`` the settings every run shares (as ``tmps.run``'s), and write the
    table and plots into ``out`` (default renders/study/<scene name>/).  Bad input raises
    ``StudyError``, ``ParameterError`` or ``GeometryError`` before any run; a run that fails is a
    row of the returned ``Study`` with its reason.  ``jobs``: local runs at a time (default one
    per core); ``cluster``: a Dask scheduler's address instead."""
    from .outputs.files import check_writable
    from .scene import load_module

    scene = Path(scene).resolve() if Path(scene).is_file() else Path(scene)
    g = {k: (v.split(",") if isinstance(v, str) else list(v) if isinstance(v, (list, tuple)) else [v])
         for k, v in grid.items()}
    name = load_module(scene).NAME
    out = Path(out) if out is not None else Path("renders") / "study" / name
    if out.exists() and not out.is_dir():
        raise StudyError(f"--out {out} is an existing file, not a folder; choose a folder path")
    mod, points = plan(scene, g, preset, params, out.resolve() if cluster else out)
    if jobs is not None and jobs < 1:
        raise StudyError(f"--jobs {jobs}: must be at least 1")
    client = connect(cluster, connect_timeout) if cluster else None
    try:
        check_writable(out)
        return _execute(mod, scene, points, preset, out.resolve() if cluster else out, jobs, client, progress)
    finally:
        if client is not None:
            client.close()


def _execute(mod, scene: Path, points: list[Point], preset, out: Path, jobs, client, progress: bool) -> Study:
    from .bench import core_queue

    axes = list(points[0].grid)
    now = versions()
    todo, reused = [], 0
    for p in points:
        ok, why = reuse(p, now)
        if ok:
            reused += 1
            continue
        if why and progress:
            print(f"study: {p.label}: running it again: {why}", file=sys.stderr)
        if why and (p.run_dir / "manifest.json").is_file() and why.startswith(("other", "another")):
            dest = _set_aside(p, out)
            if progress:
                print(f"study: the earlier run of {p.label} is kept in {dest}", file=sys.stderr)
        todo.append(p)
    if client is not None:
        width = max(1, len(client.scheduler_info().get("workers", {})))
    else:
        width = jobs or _cores()
    if progress:
        where = f"on the Dask cluster at {client.scheduler.address}" if client is not None else \
            f"{min(width, max(1, len(todo)))} at a time"
        print(f"study: {len(points)} runs of {mod.NAME} into {out}: {reused} reused, {len(todo)} to run, {where}",
              file=sys.stderr, flush=True)
    bar = _Progress(len(points), reused, width, progress)
    records: dict[str, dict] = {}
    if todo and client is not None:
        from distributed import as_completed as dask_completed

        futs = {client.submit(run_task, run_args(scene, p, preset), pure=False, key=f"tmps-run-{p.label}-{uuid.uuid4().hex[:8]}"): p
                for p in todo}
        with client.as_current():  # the client as_completed talks to (it is not made the default)
            for fut in dask_completed(list(futs)):
                p = futs[fut]
                try:
                    records[p.label] = fut.result()
                except Exception as e:  # the worker died, or the task could not run there
                    records[p.label] = {"rc": -1, "stderr": f"the cluster's task failed: {type(e).__name__}: {e}",
                                        "wall_s": 0.0}
                bar.show(p.label, _status(p), records[p.label]["wall_s"])
    elif todo:
        cores = core_queue(width) if width > 1 else None
        env = _local_env()
        with ThreadPoolExecutor(max_workers=width) as pool:
            futs = {pool.submit(_run_local, run_args(scene, p, preset), cores, env): p for p in todo}
            for fut in as_completed(futs):
                p = futs[fut]
                records[p.label] = fut.result()
                bar.show(p.label, _status(p), records[p.label]["wall_s"])
    rows = [_row(p, out, axes, records.get(p.label)) for p in points]
    figures = []
    for r in rows:
        figures += [k for k in r if k not in figures and k not in axes and not k.startswith("predicted_")
                    and k not in ("run", "status", "wall_s", "reason")]
    write_table(rows, out)
    pairs = {k: v for p in points for k, v in p.pairs.items()}
    plot_study([r for r in rows if r["status"] == "finished"] or rows, axes, figures, pairs, out)
    return Study(out=out, rows=rows, axes=axes, figures=figures, ran=len(todo), reused=reused)


def _status(p: Point) -> str:
    from .manifest import read_manifest

    try:
        return str(read_manifest(p.run_dir / "manifest.json").get("status", "failed"))
    except RunFileError:
        return "failed"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


# -- the command ----------------------------------------------------------------------------------------
def add_study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene script, e.g. scenes/pipe_in_tank.py")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="a parameter and its values; the study runs every combination of the axes (repeatable)")
    p.add_argument("--preset", help="a named parameter set of the scene, under every run")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a setting every run shares (repeatable); see 'tmps params SCENE'")
    p.add_argument("--out", help="study folder (default renders/study/<scene>/)")
    p.add_argument("--jobs", type=int, help="local runs at a time, each on a core of its own (default: one per core)")
    p.add_argument("--cluster", metavar="ADDRESS",
                   help="send the runs to the Dask scheduler at ADDRESS (e.g. tcp://host:8786); the workers must "
                        "share the --out folder (pip install -e \".[cluster]\")")
    p.add_argument("--quiet", action="store_true", help="no progress lines; only the table")


def study_command(args) -> int:
    from .errors import OutputError
    from .scene import GeometryError, SceneScriptError

    try:
        res = study(args.scene, parse_grid(args.grid), preset=args.preset, out=args.out, jobs=args.jobs,
                    cluster=args.cluster, progress=not args.quiet, **parse_assignments(args.set))
    except (StudyError, ParameterError, GeometryError, SceneScriptError, FileNotFoundError) as e:
        print(f"tmps study: {e}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"tmps study: {e}", file=sys.stderr)
        return 1
    print((res.out / "study.md").read_text(), end="")
    print(f"study: {len(res.rows)} runs ({res.ran} run now, {res.reused} reused), {len(res.failed)} failed: "
          f"{res.out / 'study.csv'}, {res.out / 'study.md'}, {res.out / 'plots'}/")
    if res.failed:
        print(f"tmps study: {len(res.failed)} run(s) did not finish: "
              f"{', '.join(r['run'] for r in res.failed)} (their reasons are in study.csv)", file=sys.stderr)
        return 1
    return 0
