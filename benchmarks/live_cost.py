"""What the live view costs: one scene run with and without ``--gui FIELD`` under a virtual
display (Xvfb, ``tmps.render.xvfb``), alternating, each ``--repeat`` times; prints the wall
times (the process's and the manifest's), the live view's own time (the manifest's ``frames``
stage), the CPU time (the run's and the X server's: on a machine others load, the wall time
of a run pinned to one shared core varies by 20 % from run to run, its CPU time much less)
and their ratios.  The live view's bound: a classroom run
with ``--gui vorticity`` takes at most 1.25 times the run without it.

    python benchmarks/live_cost.py scenes/pipe_in_tank.py --preset classroom --field vorticity
    python benchmarks/live_cost.py ... --screenshot docs/live_view.png   # the window, mid-run
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tmps.render.xvfb import VirtualDisplay, missing_reason  # noqa: E402


def one_run(scene: str, preset: str | None, out: Path, gui: str | None, display: VirtualDisplay,
            screenshot: Path | None = None, at_s: float = 0.0) -> tuple[float, float, float, float]:
    """(process wall s, manifest wall_s, the manifest's frames stage s: the live view's own time,
    CPU s of the process and of the X server) of one run."""
    cmd = [sys.executable, "-m", "tmps.cli", "run", scene, "--out", str(out), "--force", "--no-render", "--quiet"]
    cmd += ["--preset", preset] if preset else []
    cmd += ["--gui", gui] if gui else []
    t0, x0 = time.monotonic(), display.cpu_s()
    proc = subprocess.Popen(cmd, env=display.env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if screenshot is not None:
        def shoot():
            time.sleep(at_s)
            if proc.poll() is None:
                display.grab().save(screenshot)
        threading.Thread(target=shoot, daemon=True).start()
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.monotonic() - t0
    cpu = usage.ru_utime + usage.ru_stime + display.cpu_s() - x0  # the run's and the X server's
    if proc.returncode != 0:
        raise SystemExit(f"live_cost: {' '.join(cmd)} failed: {err.strip().splitlines()[-1:]}")
    man = json.loads((out / "manifest.json").read_text())
    return wall, float(man["wall_s"]), float((man.get("stage_seconds") or {}).get("frames", 0.0)), cpu


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene")
    p.add_argument("--preset")
    p.add_argument("--field", default="vorticity", choices=("pressure", "velocity", "vorticity"))
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--screenshot", type=Path, help="save the screen (the window) this many --at seconds in")
    p.add_argument("--at", type=float, default=20.0, help="seconds into the gui run for --screenshot")
    args = p.parse_args()
    why = missing_reason()
    if why:
        print(f"live_cost: {why}", file=sys.stderr)
        return 2
    rows = {"without": [], "with": []}
    with VirtualDisplay((1280, 1024)) as display, tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for label, gui in (("without", None), ("with", args.field)):
                shot = args.screenshot if (gui and k == 0) else None
                row = one_run(args.scene, args.preset, Path(tmp) / label, gui, display, shot, args.at)
                rows[label].append(row)
                print(f"{label:>7} --gui {args.field}: process {row[0]:.1f} s, manifest wall_s {row[1]:.1f} s, "
                      f"of which the live view {row[2]:.1f} s; CPU {row[3]:.1f} s", flush=True)
    w0 = statistics.median(r[0] for r in rows["without"])
    w1 = statistics.median(r[0] for r in rows["with"])
    m0 = statistics.median(r[1] for r in rows["without"])
    m1 = statistics.median(r[1] for r in rows["with"])
    print(f"median process wall: {w0:.1f} s without, {w1:.1f} s with: ratio {w1 / w0:.3f}")
    print(f"median manifest wall_s: {m0:.1f} s without, {m1:.1f} s with: ratio {m1 / m0:.3f}")
    pairs = [b[0] / a[0] for a, b in zip(rows["without"], rows["with"])]  # each pair run back to back
    print("process wall ratio of each pair: " + ", ".join(f"{r:.3f}" for r in pairs)
          + f"; median {statistics.median(pairs):.3f}")
    # CPU time (the run's and the X server's): what the wall time would be on an idle core
    cpus = [b[3] / a[3] for a, b in zip(rows["without"], rows["with"])]
    print("CPU time ratio of each pair: " + ", ".join(f"{r:.3f}" for r in cpus)
          + f"; median {statistics.median(cpus):.3f}")
    # on a loaded machine the runs' own speed varies more than the view costs; its own time does not
    own = statistics.median(r[2] / (r[1] - r[2]) for r in rows["with"])
    print(f"the live view's own time over the rest of the run (median): {own:.3f}, i.e. a ratio of {1 + own:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
