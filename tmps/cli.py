"""Command line: ``tmps run``, ``tmps render``, ``tmps bench``, ``tmps study``.

    tmps run SCENE.py [--out DIR] [--t-end S] [--l0 M] [--dt S|auto] [--preset NAME] [--scheme NAME]
                      [--set NAME=VALUE ...] [--snapshot-every S] [--arch ARCH] [--force]
                      [--gui [pressure|velocity|vorticity]] [--gui-size WxH]
    tmps params SCENE.py      list a scene's parameters, defaults, units and ranges

All values are SI (metres, seconds).  Parameters are checked before any
Taichi kernel compiles.  A write the file system refuses (``OutputError``) or a
damaged or missing run file (``RunFileError``) ends any command in one line on
stderr and a non-zero exit, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import OutputError, RunFileError
from .params import ParameterError, parse_assignments


def _add_run(sub) -> None:
    r = sub.add_parser("run", help="simulate a scene")
    r.add_argument("scene", help="scene script, e.g. scenes/hydrostatic.py")
    r.add_argument("--out", help="output folder (default renders/<scene name>/)")
    r.add_argument("--t-end", type=str, help="simulated end time (s)")
    r.add_argument("--l0", type=str, help="particle spacing (m)")
    r.add_argument("--dt", type=str, help="time step (s) or 'auto' (CFL-adaptive)")
    r.add_argument("--preset", help="a named parameter set of the scene")
    r.add_argument("--scheme", help="the physical model, a named bundle of every physics switch "
                   "(tmps/schemes.py; 'tmps params SCENE' lists them); the same as --set scheme=NAME")
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="set a scene parameter (repeatable); see 'tmps params SCENE'")
    r.add_argument("--snapshot-every", type=str, help="snapshot interval (s)")
    r.add_argument("--arch", help="Taichi backend: cpu (default), cuda, vulkan, metal, gpu; or $TMPS_ARCH")
    r.add_argument("--force", action="store_true", help="replace results already in the output folder")
    r.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint "
                   "(give the same scene, preset and parameters)")
    r.add_argument("--checkpoint-every", type=float, default=0.1, metavar="S",
                   help="checkpoint interval in simulated seconds (default 0.1; 0 = only when stopped)")
    r.add_argument("--frames-every", type=float, default=0.0, metavar="S",
                   help="render a pressure frame into DIR/frames every S simulated seconds")
    r.add_argument("--vtk", action="store_true", help="also write ParaView files (vtk/*.vtu, vtk/run.pvd)")
    r.add_argument("--gui", nargs="?", const="pressure", choices=("pressure", "velocity", "vorticity"),
                   metavar="FIELD", help="show the live view of FIELD (pressure, velocity or vorticity; bare "
                   "--gui: pressure), the picture of the frames, with keys: space pause, n step, s save, "
                   "p/v/w field, Esc stop (needs a display; never required)")
    r.add_argument("--gui-size", metavar="WxH", help="the live view's size in pixels (default: 800 px tall, "
                   "as wide as the frame's aspect needs)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--no-render", action="store_true", help="do not render at the end of the run (by default: "
                   "pressure and velocity frames at every snapshot, an MP4 of each, the plots and contact sheets, "
                   "as 'tmps render DIR --what both --video mp4 --plot --sheet')")


def _overrides(args) -> dict:
    ov = parse_assignments(args.set)
    for flag, name in (("t_end", "t_end"), ("l0", "l0"), ("dt", "dt"), ("snapshot_every", "snapshot_every"),
                       ("scheme", "scheme")):
        v = getattr(args, flag)
        if v is not None:
            ov[name] = v
    return ov


def cmd_run(args) -> int:
    from .runner import RunDirExists, run
    from .scene import GeometryError, SceneScriptError, load_scene

    try:
        overrides = _overrides(args)
        if args.resume:
            overrides = _resume_overrides(Path(args.resume), overrides, args.scene)
            if overrides is None:
                return 2
        scene = load_scene(args.scene, preset=None if args.resume else args.preset, overrides=overrides)
    except (ParameterError, GeometryError, SceneScriptError, FileNotFoundError) as e:
        print(f"tmps run: {e}", file=sys.stderr)
        return 2
    gui_size = None
    if args.gui_size is not None:
        from .render.live import parse_size

        try:
            gui_size = parse_size(args.gui_size)
        except ValueError as e:
            print(f"tmps run: {e}", file=sys.stderr)
            return 2
        if not args.gui:
            print("tmps run: --gui-size sizes the live view: give --gui too", file=sys.stderr)
            return 2
    out = Path(args.resume or args.out or Path("renders") / scene.name)
    if out.exists() and not out.is_dir():
        print(f"tmps run: --out {out} is an existing file, not a folder; choose a folder path", file=sys.stderr)
        return 2
    from .backend import BackendError
    from .runner import check_out_dir

    try:
        if not args.resume:
            check_out_dir(out, args.force)  # nothing compiles for a folder that cannot take the outputs
    except OutputError as e:
        print(f"tmps run: {e} (--out {out})", file=sys.stderr)
        return 2
    except RunDirExists as e:
        print(f"tmps run: {e}", file=sys.stderr)
        return 2
    try:
        res = run(scene, out, force=args.force, resume=bool(args.resume), arch=args.arch,
                  progress=not args.quiet, frames_every=args.frames_every, vtk=args.vtk,
                  checkpoint_every=args.checkpoint_every, gui=args.gui or False,
                  gui_size=gui_size)
    except OutputError as e:
        print(("" if args.quiet else "\n") + f"tmps run: {e}, then {_resume_hint(out, args.scene)}",
              file=sys.stderr)
        return 1
    except (RunDirExists, BackendError, FileNotFoundError, ValueError, RuntimeError) as e:
        print(f"tmps run: {e}", file=sys.stderr)
        return 2
    c = scene.particles.counts()
    status = "preview" if scene.t_end == 0 and res.status == "finished" else res.status
    print(f"{status}: {scene.name}, {c['fluid']} fluid + {c['wall']} wall + {c['dummy']} dummy particles, "
          f"{res.steps} steps to t = {res.t:.4f} s in {res.wall_s:.1f} s -> {out}")
    rendered = args.no_render or _render_at_end(out, args.quiet)
    return 0 if res.status == "finished" and rendered else 1


def _resume_hint(out: Path, scene_path: str) -> str:
    """What continues a run stopped by a refused write: --resume from its last checkpoint, if any."""
    from . import checkpoint

    try:
        t = float(checkpoint.load(out / "checkpoint" / "state.npz")["t"])
    except RunFileError:
        return f"run it again (it wrote no checkpoint to resume from; --force replaces what it wrote in {out})"
    return (f"'tmps run {scene_path} --resume {out}' continues from its last checkpoint (t = {t:.6g} s); "
            "every file it completed is kept")


def _render_at_end(out: Path, quiet: bool) -> bool:
    """The pictures of a run (``render.command.render_run``), timed; a failure to render
    is reported in one line, leaves the run's data as it is and returns False."""
    import contextlib
    import io
    import time

    from .render.command import render_run

    t0 = time.monotonic()
    err = io.StringIO()
    with contextlib.redirect_stderr(err) if quiet else contextlib.nullcontext():
        rc, written = render_run(out)
    took = time.monotonic() - t0
    if rc != 0:
        last = (err.getvalue().strip().splitlines() or ["the reason is on the line above"])[-1]
        print(f"tmps run: rendering failed (the run's data is kept): {last[-300:]}", file=sys.stderr)
        return False
    names = ", ".join(str(w.relative_to(out)) + ("/" if w.is_dir() else "") for w in written)
    print(f"rendered in {took:.1f} s: {names} in {out} (tmps render {out} --help for other views; "
          "--no-render skips this)")
    return True


def _resume_overrides(run_dir: Path, given: dict, scene_path: str) -> dict | None:
    """A resumed run takes every parameter from the run's manifest; only t_end may change.
    The scene script must be the one that made the run."""
    from .scene import load_module

    from .manifest import read_manifest

    man = run_dir / "manifest.json"
    if not man.exists():
        print(f"tmps run: --resume {run_dir}: no manifest.json there", file=sys.stderr)
        return None
    try:
        manifest = read_manifest(man)
        values, made_by = manifest["params"], manifest["scene"]
    except RunFileError as e:
        print(f"tmps run: --resume {run_dir}: {e}", file=sys.stderr)
        return None
    except (KeyError, TypeError) as e:
        print(f"tmps run: --resume {run_dir}: manifest.json is damaged ({type(e).__name__}: {e})", file=sys.stderr)
        return None
    name = getattr(load_module(scene_path), "NAME", None)
    if name != made_by:
        print(f"tmps run: --resume {run_dir}: that run was made by scene {made_by!r}, not by {scene_path} "
              f"(scene {name!r}); give the scene script that made it", file=sys.stderr)
        return None
    other = sorted(k for k in given if k != "t_end" and str(given[k]) != str(values.get(k)))
    if other:
        print(f"tmps run: --resume continues with the run's own parameters; only --t-end may change "
              f"(got {', '.join(other)})", file=sys.stderr)
        return None
    return {**values, **({"t_end": given["t_end"]} if "t_end" in given else {})}


def cmd_params(args) -> int:
    from .scene import SceneScriptError, load_module

    try:
        mod = load_module(args.scene)
    except (SceneScriptError, FileNotFoundError) as e:
        print(f"tmps params: {e}", file=sys.stderr)
        return 2
    from . import schemes

    spec = mod.PARAMETERS
    row = lambda name, default, p: print(f"{name:<20} {str(default):<12} {p.unit:<9} {p.accepts()}; {p.doc}")  # noqa: E731
    print(f"{'name':<20} {'default':<12} {'unit':<9} accepts / meaning")
    for name, p in spec.items():
        if name not in schemes.SWITCHES and name not in schemes.EXPERIMENTAL:
            row(name, p.default, p)
    default = schemes.get(spec["scheme"].default)
    print(f"\nscheme switches: set by the scheme (default {default.name}; --scheme NAME picks another); "
          "--set NAME=VALUE overrides one for an experiment, and the manifest records it")
    for name in schemes.SWITCHES:
        if name in spec:
            row(name, default.switches[name], spec[name])
    print("\nexperimental: candidates no scheme uses, off by default "
          "(benchmarks/results/scheme/FINDINGS_candidates.md)")
    for name in schemes.EXPERIMENTAL:
        if name in spec:
            row(name, spec[name].default, spec[name])
    print("\nschemes (tmps/schemes.py):")
    for s in schemes.SCHEMES.values():
        print(f"  {s.name:<10} {s.summary}")
    for name, preset in getattr(mod, "PRESETS", {}).items():
        print(f"preset {name}: " + ", ".join(f"{k}={v}" for k, v in preset.items()))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog="tmps", description="2D MPS fluid simulator (Taichi)")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub)
    pp = sub.add_parser("params", help="list a scene's parameters")
    pp.add_argument("scene")
    commands = {"run": cmd_run, "params": cmd_params}
    if not argv or argv[0] not in commands:  # `tmps run` does not pay for importing the renderer
        from .render import add_render_arguments, render_command

        rp = sub.add_parser("render", help="frames, animations, plots and contact sheets from a run folder")
        add_render_arguments(rp)
        from .bench import add_bench_arguments, bench_command

        bp = sub.add_parser("bench", help="speed against accuracy over a list of settings; solver against scipy")
        add_bench_arguments(bp)
        from .study import add_study_arguments, study_command

        sp = sub.add_parser("study", help="the full grid of runs over some parameters: a table and plots")
        add_study_arguments(sp)
        commands.update(render=render_command, bench=bench_command, study=study_command)
    args = parser.parse_args(argv)
    try:
        return commands[args.command](args)
    except (OutputError, RunFileError) as e:  # a refused write or a damaged run file: one line, never a traceback
        print(f"tmps {args.command}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
