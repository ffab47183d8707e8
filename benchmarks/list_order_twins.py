"""Round-off twins of one run: the scene run several times with its neighbour grid shifted by a
fraction of a cell, and each twin's error against a reference curve.

    python benchmarks/list_order_twins.py SCENE.py OUT [--shifts 0,0.25,0.5,0.75] [--jobs 2]
        [--preset NAME] [--set NAME=VALUE ...] [--ref CSV] [--label TEXT]

Why: a code change that reorders floating-point sums (a fused walk, another list order) makes a
run a round-off twin of the old one, and a chaotic free-surface flow amplifies that difference
to the size of the settings' own effects.  Twins made by one kind of perturbation can cluster
(the sixth speed pass, docs/notebook/speed.md: three skins of one list order gave 2.75-2.91 %, of another
2.33-2.60 %), so a setting is judged here against twins of several list orders.

How: shifting the neighbour grid's origin by s cells (s in [0, 1)) moves particles between list
cells, so every row of the list, and every sum over it, comes in another order; the physics,
the particle order (and so the SSOR sweeps' order) and every radius stay the same.  Each twin
is ``tmps run SCENE --no-render --checkpoint-every 0`` in a process of its own, pinned to one
core (``--jobs`` at a time, on cores 0 to jobs - 1 through ``TMPS_CORE``; with --jobs 2 on a
2-core machine the wall times are not timings), into OUT/shift_<s> (twins already there are
kept unless ``--force``).  The error is the scene's own metric (``error_metric``, the column
length's RMS difference relative to the reference's peak for the pipe) against ``--ref``, a
csv of t and column length (default: the pipe's 0.69 mm curve,
benchmarks/results/pipe/pipe_l0.69.csv), so the scene must write a ``column_length`` series;
with ``--ref none`` the twins are only run (their folders hold the series to compare).  Prints
one markdown row per twin and the range.
Example (the pipe at its default 1.38 mm, cg_tol 1e-5):

    python benchmarks/list_order_twins.py scenes/pipe_in_tank.py twins_tol1e-5 --set cg_tol=1e-5
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_REF = ROOT / "benchmarks" / "results" / "pipe" / "pipe_l0.69.csv"

# the child: tmps's own command line, with NeighbourList's grid origin moved down-left by
# `shift` cells (its extent grown to match, so the grid still covers the domain)
CHILD = """
import sys
from tmps.kernels import neighbours
shift = float(sys.argv[1])
init = neighbours.NeighbourList.__init__
def shifted(self, n, r_list, skin, origin, extent, *a, **k):
    h = r_list  # the list's cell side (``NeighbourList``: one cell per list radius)
    init(self, n, r_list, skin, (origin[0] - shift * h, origin[1] - shift * h),
         (extent[0] + shift * h, extent[1] + shift * h), *a, **k)
neighbours.NeighbourList.__init__ = shifted
from tmps.cli import main
sys.exit(main(sys.argv[2:]))
"""


def run_twin(args, shift: float, cores) -> Path | None:
    """Run one twin into OUT/shift_<shift>; its folder, or None if the run did not finish.  With
    ``cores`` (``tmps.bench.core_queue``) it takes a core for its duration, as ``tmps bench``'s runs
    do, so no two twins share one."""
    from tmps.bench import run_on_a_core

    out = Path(args.out) / f"shift_{shift:g}"
    cmd = [sys.executable, "-c", CHILD, str(shift), "run", args.scene, "--no-render", "--checkpoint-every", "0",
           "--quiet", "--out", str(out)] + (["--force"] if args.force else [])
    if args.preset:
        cmd += ["--preset", args.preset]
    for s in args.set:
        cmd += ["--set", s]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    rc = run_on_a_core(cmd, cores, env=env).returncode
    if rc != 0:
        print(f"list_order_twins: the twin with shift {shift:g} exited with {rc} (see {out}); it is left out",
              file=sys.stderr)
        return None
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene")
    p.add_argument("out")
    p.add_argument("--shifts", default="0,0.25,0.5,0.75", help="grid shifts in cells, each in [0, 1)")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--preset")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--ref", default=str(DEFAULT_REF),
                   help="csv of t and column length, or 'none' to run the twins without comparing")
    p.add_argument("--label", default="", help="a name for the setting, for the table")
    p.add_argument("--force", action="store_true", help="replace twins already in OUT (otherwise they are kept "
                   "and that twin's run refuses)")
    a = p.parse_args(argv)
    try:
        shifts = [float(s) for s in a.shifts.split(",")]
    except ValueError:
        print(f"list_order_twins: --shifts {a.shifts!r} must be comma-separated numbers in [0, 1)", file=sys.stderr)
        return 2
    if not all(0.0 <= s < 1.0 for s in shifts) or a.jobs < 1:
        print("list_order_twins: every shift must be in [0, 1) and --jobs at least 1", file=sys.stderr)
        return 2
    compare = a.ref != "none"
    if compare and not Path(a.ref).is_file():
        print(f"list_order_twins: --ref {a.ref} is not a file (or 'none': run the twins, compare nothing)",
              file=sys.stderr)
        return 2
    import numpy as np

    import _scene_args  # the repository root onto sys.path; the scene or one clear line
    from tmps.outputs.series import read_series

    scene = _scene_args.load(a, "list_order_twins")
    if compare and scene.error_metric is None:
        print(f"list_order_twins: the scene {scene.name} has no error_metric to compare twins with; "
              "pass --ref none to run them only", file=sys.stderr)
        return 2
    if compare:
        ref_rows = np.loadtxt(a.ref, delimiter=",", skiprows=1)
        ref = {"t": ref_rows[:, 0], "column_length": ref_rows[:, 1]}
    from tmps.bench import core_queue

    cores = core_queue(a.jobs) if a.jobs > 1 else None
    with ThreadPoolExecutor(a.jobs) as pool:
        outs = list(pool.map(lambda shift: run_twin(a, shift, cores), shifts))
    print("| setting | shift (cells) | error | peak (mm) | steps | mean CG iterations | wall (s) |\n|---|---|---|---|---|---|---|")
    errors, done = [], 0
    for s, out in zip(shifts, outs):
        if out is None:
            continue
        try:
            m = json.loads((out / "manifest.json").read_text())
            ser = read_series(out / "series.csv")
        except (OSError, ValueError):
            continue
        done += m.get("status") == "finished"
        err = peak = ""
        if compare:
            e = scene.error_metric(ser, ref)
            errors.append(e["error"])
            err, peak = f"{100 * e['error']:.2f} %", f"{1e3 * e['peak_m']:.1f}"
        print(f"| {a.label or ' '.join(a.set) or 'default'} | {s:g} | {err} | {peak} | {m['steps']} | "
              f"{np.mean(ser['cg_iterations']):.2f} | {m['wall_s']:.1f} |")
    if errors:
        print(f"range {100 * min(errors):.2f}-{100 * max(errors):.2f} %, mean {100 * np.mean(errors):.2f} % "
              f"over {len(errors)} twins")
    return 0 if done == len(shifts) else 1

if __name__ == "__main__":
    sys.exit(main())
