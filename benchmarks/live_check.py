"""The live view's acceptance check, on a real window under a virtual display (Xvfb):

1. ``tmps run SCENE --preset P --gui`` opens the window; after ``--at`` seconds the keys are
   pressed as a teacher would (xdotool): space (pause), s (save the pressure view), w (switch
   to vorticity), s, n (step one view), s, Escape (stop); ``--screenshot`` keeps the paused
   window as it is on the screen.
2. Each saved view is compared with ``tmps render``'s frame of the snapshot at its time, at the
   view's size (``render.compare``: walls within 2 px, median fluid colour difference <= 12/255).
3. The stopped run (status interrupted) is resumed without the window and its snapshots and
   series compared with an uninterrupted run's (``--reference DIR``, else run here): bit for bit.

    python benchmarks/live_check.py scenes/pipe_in_tank.py --preset classroom --screenshot docs/live_view.png
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tmps.render.xvfb import VirtualDisplay, missing_reason  # noqa: E402


def tmps(*args: str, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tmps.cli", *args], env=env, capture_output=True, text=True)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene")
    p.add_argument("--preset")
    p.add_argument("--reference", type=Path, help="an uninterrupted run of the same scene and preset")
    p.add_argument("--at", type=float, default=12.0, help="seconds after the window opens to pause")
    p.add_argument("--screenshot", type=Path, help="write the paused window here (PNG)")
    args = p.parse_args()
    why = missing_reason() or ("" if shutil.which("xdotool") else "xdotool is not installed")
    if why:
        print(f"live_check: {why}", file=sys.stderr)
        return 2
    from tmps.outputs.snapshots import STATE_ARRAYS, list_snapshots, load_snapshot
    from tmps.render import live
    from tmps.render.compare import particle_area, picture_difference

    preset = ["--preset", args.preset] if args.preset else []
    tmp = Path(tempfile.mkdtemp(prefix="live_check_"))
    run = tmp / "run"
    ok = True
    with VirtualDisplay((1280, 1024)) as display:
        env = display.env()
        proc = subprocess.Popen([sys.executable, "-m", "tmps.cli", "run", args.scene, *preset, "--out", str(run),
                                 "--no-render", "--quiet", "--gui"], env=env, stderr=subprocess.PIPE, text=True)
        xdo = lambda *a: subprocess.run(["xdotool", *a], env=env, capture_output=True, text=True).stdout  # noqa: E731
        win = None
        while win is None and proc.poll() is None:
            win = (xdo("search", "--name", "tmps: ") .split() or [None])[0]
            time.sleep(0.2)
        time.sleep(args.at)

        def key(k: str, wait: float = 1.5) -> None:
            xdo("windowfocus", "--sync", win, "key", k)
            time.sleep(wait)

        key("space")
        if args.screenshot:
            geo = xdo("getwindowgeometry", win)
            w, h = (int(v) for v in geo.split("Geometry:")[1].split()[0].split("x"))
            shot = display.grab()
            box = shot.convert("L").point(lambda v: 255 if v else 0).getbbox()  # the window on a black screen
            shot.crop((box[0], box[1], box[0] + w, box[1] + h)).save(args.screenshot, optimize=True)
            print(f"screenshot {args.screenshot} ({w}x{h} px)")
        for k in ("s", "w", "s", "n", "s"):
            key(k, 4.0 if k == "n" else 1.5)
        key("Escape")
        err = proc.communicate(timeout=120)[1]
    man = json.loads((run / "manifest.json").read_text())
    print(f"stopped: status {man['status']}, {man['reason']}; exit {proc.returncode}")
    ok &= man["status"] == "interrupted" and (run / "checkpoint" / "state.npz").exists()
    import imageio.v3 as iio

    views = sorted((run / live.VIEWS).glob("view_*.png"))
    print(f"saved views: {[v.name for v in views]}")
    ok &= len(views) == 3
    for v in views:
        what, t = live.saved_view(v)
        img = iio.imread(v)[..., :3]
        size = (img.shape[1], img.shape[0])
        sub = tmp / f"render_{v.stem}"
        r = tmps("render", str(run), "--what", what, "--times", repr(t), "--size", f"{size[0]}x{size[1]}", "--out",
                 str(sub), "--piv-format", "none")
        if r.returncode:
            print(r.stderr)
            return 1
        frame = iio.imread(sub / f"{what}_000000.png")[..., :3]
        wall_px, diff = picture_difference(img, frame, particle_area(run, what, size))
        snap_t = min((abs(float(load_snapshot(s)["t"]) - t), float(load_snapshot(s)["t"])) for s in list_snapshots(run))
        print(f"{v.name}: {what} at t = {t:.6f} s (snapshot at {snap_t[1]:.6f} s), {size[0]}x{size[1]} px: "
              f"walls within {wall_px:.1f} px, median fluid colour difference {diff:.2f}/255")
        ok &= wall_px <= 2 and diff <= 12 and snap_t[0] < 1e-6  # the name keeps 6 decimals
    r = tmps("run", args.scene, "--resume", str(run), "--no-render", "--quiet")
    print(f"resumed: exit {r.returncode}, status {json.loads((run / 'manifest.json').read_text())['status']}")
    ref = args.reference
    if ref is None:
        ref = tmp / "reference"
        tmps("run", args.scene, *preset, "--out", str(ref), "--no-render", "--quiet")
    a, b = list_snapshots(ref), list_snapshots(run)
    same = [x.name for x in a] == [y.name for y in b] and all(
        np.array_equal(load_snapshot(x)[k], load_snapshot(y)[k]) for x, y in zip(a, b) for k in STATE_ARRAYS)
    same_series = (ref / "series.csv").read_text() == (run / "series.csv").read_text()
    print(f"resumed against uninterrupted: {len(b)} snapshots bit for bit: {same}; series.csv identical: "
          f"{same_series}")
    ok &= same and same_series
    print("PASS" if ok else "FAIL", f"(files in {tmp})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
