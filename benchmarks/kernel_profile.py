"""Where a step's time goes, kernel by kernel (Taichi's kernel profiler), on one core.

    python benchmarks/kernel_profile.py SCENE.py [--preset NAME] [--dt S] [--steps N] [--warm N] [--set NAME=VALUE ...]

Runs ``--warm`` steps (default 30) at the fixed ``--dt``, then profiles ``--steps``
(default 100) more and prints the mean wall time per step and Taichi's kernel table
(count, min / mean / max milliseconds per launch).  The process is pinned to one core with
one thread, as the scenes' default.  Example (the paper preset at the --dt auto floor):

    python benchmarks/kernel_profile.py scenes/pipe_in_tank.py --preset paper --dt 1.4e-4

The machine is noisy: compare two settings within one invocation of each, one after the
other, and quote ratios.  Profile late in a run too (``--warm 2000`` for the paper preset,
t = 0.28 s): on the perfect lattice of the first steps every branch on a pair's radius is
predicted, and the walks cost 20-40 % less than they will once the flow has stirred it
(``benchmarks/results/speed/FINDINGS_eighth_pass.md``).
"""

from __future__ import annotations

import sys
import time

import _scene_args


def main(argv=None) -> int:
    p = _scene_args.parser(__doc__, 100, "profiled steps")
    p.add_argument("--warm", type=int, default=30)
    a = p.parse_args(argv)
    import taichi as ti

    from tmps import backend

    scene = _scene_args.load(a, "kernel_profile")
    backend.init(arch="cpu", precision="f64", threads=1, profiler=True)  # one thread, pinned to one core
    from tmps.stepper import Solver

    solver = Solver(scene)
    solver.initialise()
    for _ in range(a.warm):
        solver.step(a.dt)
    ti.sync()
    ti.profiler.clear_kernel_profiler_info()
    t0 = time.perf_counter()
    for _ in range(a.steps):
        st = solver.step(a.dt)
    ti.sync()
    ms = (time.perf_counter() - t0) / a.steps * 1e3
    c = solver.state.count
    print(f"{scene.name}: {c} particles, {a.steps} steps at dt = {a.dt:g} s after {a.warm}: {ms:.2f} ms per step "
          f"(profiled), {st.cg_iterations} CG iterations at the last step, {solver.nl.builds} list builds in all")
    ti.profiler.print_kernel_profiler_info()
    return 0


if __name__ == "__main__":
    sys.exit(main())
