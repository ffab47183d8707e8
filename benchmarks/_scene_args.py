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
