"""One step's pressure solve, SSOR CG against the deflated SSOR CG, interleaved, on one core.

    python benchmarks/solve_step.py SCENE.py [--preset NAME] [--dt S] [--steps N] [--repeat R] [--set NAME=VALUE ...]

Steps the scene ``--steps`` times at the fixed ``--dt``, rebuilds the next step's system up
to the solve, then solves it ``--repeat`` times from the same warm start with each solver in
turn (and each once more with the iteration cap at 0, which times its fixed cost: set-up,
start and the final true residual).  Prints the median and minimum wall time, the
iterations and the true residual of each.  Examples (four cases):

    python benchmarks/solve_step.py scenes/pipe_in_tank.py --preset paper --dt 1.4e-4 --steps 30
    python benchmarks/solve_step.py scenes/pipe_in_tank.py --preset paper --dt 1e-5 --steps 60
    python benchmarks/solve_step.py scenes/pipe_in_tank.py --dt 2.8e-4 --steps 60
    python benchmarks/solve_step.py scenes/dam_break.py --set l0=0.002 --dt 2e-4 --steps 200
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import replace

import _scene_args


def main(argv=None) -> int:
    p = _scene_args.parser(__doc__, 30, "steps before the system is taken")
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args(argv)
    import taichi as ti

    scene, s = _scene_args.solver_at_a_solve(a, "solve_step", deflation=True)
    ps = s.pressure
    x0 = ps.p_solve.to_numpy()
    cap = ps.settings.cg_max_iter
    res: dict[str, list] = {}
    for _ in range(a.repeat + 1):  # the first round compiles
        for name, deflated, max_iter in (("ssor", False, cap), ("ssor deflated", True, cap),
                                         ("ssor, cap 0", False, 0), ("ssor deflated, cap 0", True, 0)):
            ps.p_solve.from_numpy(x0)
            ps.deflated = deflated
            ps.settings = replace(ps.settings, cg_max_iter=max_iter)
            ti.sync()
            t0 = time.perf_counter()
            info = s.solve_pressure()
            ti.sync()
            res.setdefault(name, []).append((1e3 * (time.perf_counter() - t0), info.iterations, info.residual))
    n = int(ps.unknowns(s.state).sum())
    print(f"{scene.name}: {n} unknowns, step {a.steps + 1} at dt = {a.dt:g} s, from the warm start; ms over "
          f"{a.repeat} repeats")
    print("| solver | median (ms) | min (ms) | iterations | true residual |\n|---|---|---|---|---|")
    for name, rows in res.items():
        t = [r[0] for r in rows[1:]]
        print(f"| {name} | {statistics.median(t):.2f} | {min(t):.2f} | {rows[-1][1]} | {rows[-1][2]:.2g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
