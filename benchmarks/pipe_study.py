"""Analyse pipe-in-tank runs: the figures the paper reports, per run folder.

    python benchmarks/pipe_study.py RUN_DIR [RUN_DIR ...] [--csv-dir DIR]

Prints a markdown table: peak column length and its time, mean rise velocity
over 0.01-0.1 s, the first time the upward velocity vanishes, first period
(between the first two maxima of the column length), the rigid-column period
with the potential-flow added length l_a = 1.5 w (and its 1.2-1.6 w bracket), the meniscus sign while rising and falling, the inside-outside
pressure difference early and late, and, for consecutive resolutions, the RMS
difference of their column-length curves relative to the finer run's peak.
With --csv-dir it also writes the small column-length csv of each run.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tmps.outputs.series import read_series  # noqa: E402


def rigid_column_period(m: dict, la_widths: float) -> float:
    """2 pi sqrt((L + l_a) / (g (1 + A_p/A_r))) (s) with l_a = la_widths pipe widths, from a
    run's manifest (the scene's prediction; computed here so older runs are read too)."""
    i, g = m["info"], m["params"]["g"]
    L_a = i["column_length_eq"] + la_widths * i["A_p"]
    return float(2 * np.pi * np.sqrt(L_a / (g * (1 + i["A_p"] / i["A_r"]))))


def analyse(run: Path) -> dict:
    m = json.loads((run / "manifest.json").read_text())
    s = read_series(run / "series.csv")
    t, L, v = s["t"], s["column_length"], s["pipe_mean_velocity"]
    # smooth the column length over ~5 ms to find extrema robustly
    k = max(1, int(round(0.005 / np.median(np.diff(t)))))
    Ls = np.convolve(L, np.ones(k) / k, mode="same")
    peak = int(np.argmax(Ls))
    rise = (t >= 0.01) & (t <= 0.1)
    up = np.nonzero((t > 0.02) & (v <= 0))[0]
    # maxima of the column: where the (10 ms smoothed) pipe velocity turns from up to down
    k2 = max(1, int(round(0.010 / np.median(np.diff(t)))))
    vs = np.convolve(v, np.ones(k2) / k2, mode="same")
    turn = np.nonzero((vs[:-1] > 0) & (vs[1:] <= 0) & (t[:-1] > 0.05))[0]
    kept = []
    for i in turn:
        if not kept or t[i] - t[kept[-1]] > 0.1:
            kept.append(i)
    period = t[kept[1]] - t[kept[0]] if len(kept) >= 2 else float("nan")
    men = s.get("meniscus")
    rising = (t > 0.02) & (v > 0.1)
    falling = (t > 0.2) & (v < -0.1)
    dp = s["p_outside"] - s["p_inside"]
    late = t > 1.5
    return {
        "run": run.name, "l0_mm": 1000 * m["params"]["l0"], "fluid": m["counts"]["fluid"], "steps": m["steps"],
        "wall_s": round(m["wall_s"], 1), "st": m["params"].get("surface_tension"),
        "peak_mm": 1000 * Ls[peak], "peak_t": t[peak],
        "rise_v": float(np.mean(v[rise])), "v0_t": float(t[up[0]]) if up.size else float("nan"),
        "period": period, "T_rigid": rigid_column_period(m, 1.5),
        "T_rigid_range": f"{rigid_column_period(m, 1.2):.3f}-{rigid_column_period(m, 1.6):.3f}",
        "maxima_mm": " ".join(f"{1000 * Ls[i]:.1f}" for i in kept[:4]),
        "maxima_t": " ".join(f"{t[i]:.3f}" for i in kept[:4]),
        "meniscus_rise_mm": 1000 * float(np.nanmean(men[rising])) if men is not None and rising.any() else np.nan,
        "meniscus_fall_mm": 1000 * float(np.nanmean(men[falling])) if men is not None and falling.any() else np.nan,
        "dp_early": float(np.nanmean(dp[rise])), "dp_late": float(np.nanmean(dp[late])) if late.any() else np.nan,
        "level_eq_mm": 1000 * m["info"]["column_length_eq"], "t": t, "L": L,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--csv-dir", type=Path)
    a = ap.parse_args()
    res = [analyse(r) for r in a.runs]
    cols = ["run", "l0_mm", "fluid", "steps", "wall_s", "peak_mm", "peak_t", "rise_v", "v0_t", "period", "T_rigid",
            "T_rigid_range", "maxima_mm", "maxima_t", "meniscus_rise_mm", "meniscus_fall_mm", "dp_early", "dp_late"]
    print("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols))
    for r in res:
        print("| " + " | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    res_sorted = sorted(res, key=lambda r: -r["l0_mm"])
    for c, f in zip(res_sorted, res_sorted[1:]):
        d = np.interp(f["t"], c["t"], c["L"]) - f["L"]
        print(f"column-length RMS difference l0 {c['l0_mm']:.3g} -> {f['l0_mm']:.3g} mm: "
              f"{np.sqrt(np.mean(d**2)) / f['L'].max():.3%} of the finer peak")
    if a.csv_dir:
        a.csv_dir.mkdir(parents=True, exist_ok=True)
        for r in res:
            step = max(1, int(round(0.005 / np.median(np.diff(r["t"])))))
            np.savetxt(a.csv_dir / f"{r['run']}.csv", np.stack([r["t"][::step], r["L"][::step]], axis=1),
                       delimiter=",", header="t_s,column_length_m", comments="", fmt="%.5g")


if __name__ == "__main__":
    main()
