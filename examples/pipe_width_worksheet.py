"""Classroom worksheet: how does the pipe's width change the column's oscillation?

The paper's experiment (scenes/pipe_in_tank.py) at the classroom preset
(l0 = 2 mm, 1 s simulated, Courant 0.4), for three pipe widths.  For each
width the script runs the scene, reads the column length L(t) from the run's
series, measures the first period of the oscillation (twice the time between
the column's first fall through its rest length and its next rise through it) and prints it next to
the scene's rigid-column estimate T = 2 pi sqrt((L + l_a) / (g (1 + A_p / A_r)))
(the U-tube formula with the added length l_a = 1.5 w of the water that
feeds the pipe; ``manifest.json`` "predictions").  It overlays the curves
in one plot.

What to expect: the column overshoots its rest length (drawn dashed) by
about half and swings back once in the first 0.6 s.  At l0 = 2 mm the
10 and 14 mm pipes swing close to the rigid-column estimate; the 8 mm pipe,
only four particles across, is held back by its walls and swings slower.
The measured ratios of every round-off twin (list orders, two CPUs, fast_math on
and off) are in docs/validation.md, "Classroom worksheet": the first crossing
moves by a sample or two between twins, so read the three ratios as a spread,
not as the digits one run prints.  The rigid-column
estimate itself hardly changes with the width: a wider pipe holds a
shorter column at rest, but draws on a longer added length.

Run (how long: docs/performance.md, "Run times"; CI runs it shorter, with --t-end 0.7; --force replaces the runs of
an earlier worksheet in --out, which are otherwise kept):
    python examples/pipe_width_worksheet.py
    python examples/pipe_width_worksheet.py --widths 0.006,0.010,0.016 --out renders/worksheet
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import tmps

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "pipe_in_tank.py"


def first_period(t: np.ndarray, L: np.ndarray, L_rest: float) -> float:
    """The first period (s): twice the time between the column's first fall through its
    rest length L_rest and its next rise through it (the column crosses L_rest at its
    fastest, so particle noise hardly moves these times); nan if the run ends first.
    The crossings are taken on L smoothed by a running median of 5 samples: a splash that
    leaves the column's top and rejoins it moves the measured top for a sample or two (at
    l0 = 2 mm, w = 10 mm, up by 4.4 mm for 2 samples while falling through L_rest, which
    read as a period of 0.02 s)."""
    L = np.median(np.lib.stride_tricks.sliding_window_view(np.pad(L, 2, mode="edge"), 5), axis=1)
    i_peak = int(np.argmax(L))
    down = np.nonzero(L[i_peak:] < L_rest)[0]
    if down.size == 0:
        return float("nan")
    i_down = i_peak + int(down[0])
    up = np.nonzero(L[i_down:] > L_rest)[0]
    if up.size == 0:
        return float("nan")
    return 2.0 * float(t[i_down + int(up[0])] - t[i_down])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--widths", default="0.008,0.010,0.014", help="pipe inner widths (m), comma-separated")
    ap.add_argument("--l0", type=float, default=2.0e-3, help="particle spacing (m)")
    ap.add_argument("--t-end", type=float, default=1.0, help="simulated time of each run (s)")
    ap.add_argument("--out", default="renders/worksheet", help="folder for the runs and the plot")
    ap.add_argument("--force", action="store_true", help="replace the runs of an earlier worksheet in --out")
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = []
    for w in (float(x) for x in args.widths.split(",")):
        try:
            run = tmps.run(SCENE, out / f"w{w * 1e3:g}mm", preset="classroom", force=args.force, progress=False,
                           checkpoint_every=0, pipe_width=w, l0=args.l0, t_end=args.t_end)
        except FileExistsError as e:  # tmps.runner.RunDirExists: an earlier worksheet's run is kept
            print(f"pipe_width_worksheet: {e}; or pass --force to this script", file=sys.stderr)
            return 2
        s, pred = run.series, run.manifest["predictions"]
        T = first_period(s["t"], s["column_length"], pred["column_length_eq_m"])
        rows.append((w, run, T, pred["rigid_column_period_s"], pred["column_length_eq_m"]))

    print(f"{'pipe width':>10} {'peak L':>8} {'L at rest':>9} {'period':>8} {'rigid column':>12} {'ratio':>6}")
    for w, run, T, T_rigid, L_eq in rows:
        peak = float(np.max(run.series["column_length"]))
        print(f"{w * 1e3:8.1f} mm {peak * 1e3:5.1f} mm {L_eq * 1e3:6.1f} mm {T:6.3f} s {T_rigid:10.3f} s "
              f"{T / T_rigid:6.3f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (w, run, T, T_rigid, L_eq) in enumerate(rows):
        s = run.series
        ax.plot(s["t"], 1e3 * s["column_length"], color=f"C{k}", label=f"w = {w * 1e3:g} mm")
        ax.axhline(1e3 * L_eq, color=f"C{k}", ls="--", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("column length (mm)")
    ax.set_title("pipe in a tank: column length for three pipe widths (dashed: at rest)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "column_lengths.png", dpi=110)
    print(f"plot: {out / 'column_lengths.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
