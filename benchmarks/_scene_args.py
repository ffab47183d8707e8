"""The command line the scene benchmarks share: a scene script, a preset, a fixed dt, step
counts and --set overrides; the scene loaded with one clear line on bad input."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def parser(doc: str, steps: int, steps_help: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("scene")
    p.add_argument("--preset")
    p.add_argument("--dt", type=float, default=1.0e-4, help="fixed time step (s)")
    p.add_argument("--steps", type=int, default=steps, help=steps_help)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    return p


def load(args, prog: str, **forced):
    """The scene of ``args`` with its --set overrides (and ``forced`` ones), or exit 2 with one line."""
    from tmps.params import ParameterError
    from tmps.scene import load_scene

    try:
        return load_scene(args.scene, args.preset, {**dict(s.split("=", 1) for s in args.set), **forced})
    except (ParameterError, ValueError, OSError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        sys.exit(2)


def solver_at_a_solve(args, prog: str, **forced):
    """The scene of ``args`` (CPU, f64, one thread) stepped ``args.steps`` times at ``args.dt``, then
    taken up to the next step's pressure solve (``to_the_solve``): (scene, solver)."""
    from tmps import backend

    scene = load(args, prog, **forced)
    backend.init(arch="cpu", precision="f64", threads=1)
    from tmps.stepper import Solver

    s = Solver(scene)
    s.initialise()
    for _ in range(args.steps):
        s.step(args.dt)
    to_the_solve(s, args.dt)
    return scene, s


def to_the_solve(s, dt: float) -> None:
    """Run solver ``s``'s next step up to its pressure solve (``Solver.step``'s stages 1 to 5c), so
    that its pressure system holds the next step's matrix and right-hand side."""
    s.refresh_neighbours(dt)
    s.explicit_acceleration()
    if s.surface_tension is not None:
        s.add_surface_tension()
    s.predict(dt)
    if s.num.collision.enabled:
        s.refresh_neighbours(dt)
        s.collide(dt)
    s.refresh_neighbours(dt)
    s.number_density()
    s.judge_surface()
    s.build_pressure_equation(dt)
