"""Start-up of one tmps process, from process start to the end of step 1, and where it goes.

    python benchmarks/startup.py [--scene scenes/dam_break.py] [--repeat 5] [--out FILE.json]
    python benchmarks/startup.py --against OTHER_CHECKOUT [--repeat 5]   # A/B, interleaved

Runs ``--repeat`` fresh processes one after the other (caches warm: the first, untimed
process fills Taichi's offline cache), each timing its own phases with ``time.perf_counter``
from the first line of the script (the interpreter's own start, about 20 ms, is before it):

    import       ``import tmps`` and the scene loader (Taichi's import is most of it)
    scene        the scene script: geometry and parameters (numpy)
    ti_init      ``backend.init``: the one ``ti.init``
    fields       ``Solver(scene)``: the Taichi fields and stage objects
    initialise   the first neighbour list, number density and surface flags (first kernels)
    step1        the first step (dt = 1e-4 s): every stage kernel's first launch
    step2        the second step: what a step costs once everything is compiled

and, over ``initialise`` and ``step1``, the share that is Taichi's Python AST transform
(``Kernel.materialize``, once per kernel instance a process launches: Taichi builds each
kernel's IR from its Python source again in every process, to find it in the offline cache)
and the number of instances, the first call of an empty kernel (the floor of one instance: the
runtime's code linked and compiled with it), and the first call of each of tmps's kernel instances (its
transform, its machine code and one run), in wall seconds and in the launching thread's CPU seconds
(``instances_cpu_s``: the JIT runs on that thread, so this one follows the machine's load least).  The rest of those two phases is mostly the first launch of each
instance: Taichi 1.7's offline cache holds each kernel's LLVM IR, and each process optimises it
(LLVM O3) and generates machine code again before the first launch.

``cpu_to_end_of_step1`` is the process's CPU time over the same span (all its threads; the
empty kernel's not taken out): where other processes share the cores, wall seconds follow their
load and CPU seconds much less, so it is the steadier of the two for an A/B comparison.

Prints one line a process and the medians; ``--out`` writes them as JSON.  ``--against DIR`` runs
DIR's own copy of this script's child (DIR's code) in turn with this checkout's, process by process
(DIR first, then this one, ``--repeat`` rounds), so the two medians share the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("import", "scene", "ti_init", "fields", "initialise", "step1", "step2")


def child(scene_path: str) -> dict:
    """One process's phases (s); run as ``startup.py --child SCENE``."""
    t0 = time.perf_counter()
    cpu0 = time.process_time()  # from here, not the interpreter's start (as t0)
    marks = []
    sys.path.insert(0, str(ROOT))
    import tmps  # noqa: F401
    from taichi.lang import kernel_impl

    from tmps import backend
    from tmps.scene import load_scene

    transform = [0, 0.0, 0.0]  # instances, seconds, the thread's CPU seconds
    plain = kernel_impl.Kernel.materialize

    def materialize(self, *a, **k):
        t, c = time.perf_counter(), time.thread_time()
        try:
            return plain(self, *a, **k)
        finally:
            transform[0] += 1
            transform[1] += time.perf_counter() - t
            transform[2] += time.thread_time() - c

    kernel_impl.Kernel.materialize = materialize
    from tmps.kernels import launch

    first = {}  # (kernel, template identities) -> s of its first call: transform, JIT and one run
    call = launch.Kernel.__call__

    def timed_call(self, *a, **k):
        key = (self.__name__, id(self)) + tuple(id(a[i]) for i in getattr(self, "_tpos", ()) if i < len(a))
        if key in first:
            return call(self, *a, **k)
        t, c = time.perf_counter(), time.thread_time()
        try:
            return call(self, *a, **k)
        finally:
            first[key] = (time.perf_counter() - t, time.thread_time() - c)

    launch.Kernel.__call__ = timed_call
    marks.append(time.perf_counter())
    scene = load_scene(scene_path)
    marks.append(time.perf_counter())
    b = scene.numerics.backend
    backend.init(precision=b.precision, threads=b.threads or None, fast_math=b.fast_math)
    marks.append(time.perf_counter())
    import taichi as ti

    probe = ti.field(ti.f64, 1)

    @ti.kernel
    def empty():  # the floor: one instance's first call with next to no code
        probe[0] = 1.0

    t = time.perf_counter()
    empty()
    empty_s = time.perf_counter() - t  # taken out of the next phase: not a part of tmps's start-up
    from tmps.stepper import Solver

    solver = Solver(scene)
    marks.append(time.perf_counter())
    transform_before = list(transform)
    solver.initialise()
    marks.append(time.perf_counter())
    solver.step(1.0e-4)
    marks.append(time.perf_counter())
    cpu_step1 = time.process_time()
    solver.step(1.0e-4)
    marks.append(time.perf_counter())
    out = {name: b - a for name, a, b in zip(PHASES, [t0] + marks[:-1], marks)}
    out["fields"] -= empty_s
    out["to_end_of_step1"] = marks[5] - t0 - empty_s
    out["cpu_to_end_of_step1"] = cpu_step1 - cpu0  # the process's CPU time (all threads), less load-bound
    out["transform_s"] = transform[1] - transform_before[1]
    out["transform_cpu_s"] = transform[2] - transform_before[2]
    out["transform_instances"] = transform[0] - transform_before[0]
    out["particles"] = int(solver.state.count)
    out["empty_kernel_s"] = empty_s
    out["instances_s"], out["instances_cpu_s"] = {}, {}
    for (name, *_), (dt, dc) in sorted(first.items(), key=lambda kv: -kv[1][0]):
        out["instances_s"][name] = out["instances_s"].get(name, []) + [round(dt, 4)]
        out["instances_cpu_s"][name] = out["instances_cpu_s"].get(name, []) + [round(dc, 4)]
    return out


def _line(row: dict) -> str:
    return " ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
                    if not k.startswith("instances_"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="scenes/dam_break.py")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--against", type=Path, help="another checkout, run in turn with this one")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child)))
        return 0
    if args.against:
        return against(args.against.resolve(), args.scene, args.repeat, args.out)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, __file__, "--child", args.scene]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True)  # fills the offline cache
    rows = []
    for _ in range(args.repeat):
        r = subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True, text=True)
        rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
        print(_line(rows[-1]))
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0] if not k.startswith("instances_")}
    print("median " + _line(med))
    inst = {name: statistics.median(sum(r["instances_s"].get(name, [0.0])) for r in rows)
            for name in rows[0]["instances_s"]}
    print("first calls of tmps's kernels (median over processes, s; instances of one kernel summed): "
          + ", ".join(f"{n} {v:.3f}" + (f" (x{len(rows[0]['instances_s'][n])})" if len(rows[0]["instances_s"][n]) > 1
                                         else "") for n, v in sorted(inst.items(), key=lambda kv: -kv[1])))
    med["first_calls_s"] = inst
    if args.out:
        args.out.write_text(json.dumps({"scene": args.scene, "repeat": args.repeat, "runs": rows, "median": med},
                                       indent=1) + "\n")
    return 0


def against(other: Path, scene: str, repeat: int, out: Path | None) -> int:
    """``--against``: OTHER's child and this checkout's, in turn, ``repeat`` rounds; the two medians."""
    sides = {}
    for name, root in (("other", other), ("this", ROOT)):
        env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        cmd = [sys.executable, str(root / "benchmarks" / "startup.py"), "--child", scene]
        subprocess.run(cmd, cwd=root, env=env, check=True, capture_output=True)  # fills the offline cache
        sides[name] = (root, env, cmd, [])
    for _ in range(repeat):
        for name, (root, env, cmd, rows) in sides.items():
            r = subprocess.run(cmd, cwd=root, env=env, check=True, capture_output=True, text=True)
            rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
            print(f"{name}: " + _line(rows[-1]), flush=True)
    result = {"scene": scene, "repeat": repeat}
    for name, (root, _, _, rows) in sides.items():
        med = {k: statistics.median(r[k] for r in rows) for k in rows[0] if not k.startswith("instances_")}
        for key, src in (("first_calls_s", "instances_s"), ("first_calls_cpu_s", "instances_cpu_s")):
            med[key] = {n: statistics.median(sum(r.get(src, {}).get(n, [0.0])) for r in rows)
                        for n in rows[0].get(src, {})}
        print(f"median {name} ({root}): " + _line({k: v for k, v in med.items() if not k.startswith("first_calls")}))
        for key in ("first_calls_s", "first_calls_cpu_s"):
            print(f"  {key}: " + ", ".join(f"{n} {v:.3f}" for n, v in
                                           sorted(med[key].items(), key=lambda kv: -kv[1])[:12]))
        result[name] = {"root": str(root), "runs": rows, "median": med}
    if out:
        out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
