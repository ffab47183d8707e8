"""Command line: ``tmps run``, ``tmps render``, ``tmps bench``.

    tmps run SCENE.py [--out DIR] [--t-end S] [--l0 M] [--dt S|auto] [--preset NAME]
                      [--set NAME=VALUE ...] [--snapshot-every S] [--arch ARCH] [--force]
    tmps params SCENE.py      list a scene's parameters, defaults, units and ranges

All values are SI (metres, seconds).  Parameters are checked before any
Taichi kernel compiles.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .params import ParameterError, parse_assignments


def _add_run(sub) -> None:
    r = sub.add_parser("run", help="simulate a scene")
    r.add_argument("scene", help="scene script, e.g. scenes/hydrostatic.py")
    r.add_argument("--out", help="output folder (default renders/<scene name>/)")
    r.add_argument("--t-end", type=str, help="simulated end time (s)")
    r.add_argument("--l0", type=str, help="particle spacing (m)")
    r.add_argument("--dt", type=str, help="time step (s) or 'auto' (CFL-adaptive)")
    r.add_argument("--preset", help="a named parameter set of the scene")
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="set a scene parameter (repeatable); see 'tmps params SCENE'")
    r.add_argument("--snapshot-every", type=str, help="snapshot interval (s)")
    r.add_argument("--arch", help="Taichi backend: cpu (default), cuda, vulkan, metal, gpu; or $TMPS_ARCH")
    r.add_argument("--force", action="store_true", help="replace results already in the output folder")
    r.add_argument("--quiet", action="store_true", help="no progress line")


def _overrides(args) -> dict:
    ov = parse_assignments(args.set)
    for flag, name in (("t_end", "t_end"), ("l0", "l0"), ("dt", "dt"), ("snapshot_every", "snapshot_every")):
        v = getattr(args, flag)
        if v is not None:
            ov[name] = v
    return ov


def cmd_run(args) -> int:
    from .runner import RunDirExists, run
    from .scene import GeometryError, load_scene

    try:
        scene = load_scene(args.scene, preset=args.preset, overrides=_overrides(args))
    except (ParameterError, GeometryError, FileNotFoundError) as e:
        print(f"tmps run: {e}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path("renders") / scene.name
    from .backend import BackendError

    try:
        res = run(scene, out, force=args.force, arch=args.arch, progress=not args.quiet)
    except (RunDirExists, BackendError) as e:
        print(f"tmps run: {e}", file=sys.stderr)
        return 2
    c = scene.particles.counts()
    print(f"{res.status}: {scene.name}, {c['fluid']} fluid + {c['wall']} wall + {c['dummy']} dummy particles, "
          f"{res.steps} steps to t = {res.t:.4f} s in {res.wall_s:.1f} s -> {out}")
    return 0 if res.status == "finished" else 1


def cmd_params(args) -> int:
    from .scene import load_module

    mod = load_module(args.scene)
    print(f"{'name':<20} {'default':<12} {'unit':<9} accepts / meaning")
    for name, p in mod.PARAMETERS.items():
        print(f"{name:<20} {str(p.default):<12} {p.unit:<9} {p.accepts()}; {p.doc}")
    for name, preset in getattr(mod, "PRESETS", {}).items():
        print(f"preset {name}: " + ", ".join(f"{k}={v}" for k, v in preset.items()))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tmps", description="2D MPS fluid simulator (Taichi)")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub)
    pp = sub.add_parser("params", help="list a scene's parameters")
    pp.add_argument("scene")
    from .render import add_render_arguments, render_command

    rp = sub.add_parser("render", help="frames, animations, plots and contact sheets from a run folder")
    add_render_arguments(rp)
    args = parser.parse_args(argv)
    return {"run": cmd_run, "params": cmd_params, "render": render_command}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
