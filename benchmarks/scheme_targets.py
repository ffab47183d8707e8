"""The schemes' acceptance table: every case run on round-off twins under one scheme, each
figure with its spread over the twins, each target judged on every twin.

    python benchmarks/scheme_targets.py OUT [--scheme tmps] [--cases still_2mm,slosh,...]
                                            [--twins shift0,shift0.5,shift0.25,nofastmath] [--jobs 2] [--force]
                                            [--set NAME=VALUE ... --label NAME]

``--set`` adds a switch or parameter to every run (a candidate scheme, judged before it is named;
its runs go to OUT/<label>/ instead of OUT/<scheme>/).

Twins: ``shiftS`` runs the scene with the neighbour grid moved by S cells (every sum over a
row of the list in another order; benchmarks/list_order_twins.py), ``nofastmath`` compiles it
with ``fast_math = false`` (the sums in program order, as another CPU's vector width reorders
them).  Each run is ``tmps run SCENE --no-render --checkpoint-every 0 --scheme NAME ...`` in a
process of its own, pinned to a core, into OUT/<scheme>/<case>/<twin>; a finished run already
there is reused unless ``--force`` (so the table can be grown a case at a time).  Writes
OUT/<scheme>/targets.md (the table) and targets.json (every twin's figures); exit 0 only if every
target holds on every twin of every case run.

Cases (the table's rows, with their l0 and duration):

    still_2mm, still_1mm   still tank (scenes/hydrostatic.py), 5 s: u_max after 0.2 s < 4 mm/s;
                           KE(5 s) <= KE(0.25 s); pressure RMS over the last second < 0.6 % of
                           rho g H; no particle lost
    u_tube_ci, u_tube_1mm  U-tube (preset ci: 2 mm, 0.8 s; default: 1 mm, 1.5 s): >= 4 zero
                           crossings of the level difference about its mean; period (mean of the
                           crossings) within 2 % of 2 pi sqrt(L / 2g); damping (a fit to every
                           extremum) <= 1.0 1/s at 1 mm
    slosh                  scenes/slosh.py, 2 mm, 3 s: >= 12 zero crossings of level_left about
                           its mean; period within 1 % of linear theory; decay <= 0.25 1/s (both
                           from a damped cosine fitted to the whole run: late swings of a tenth
                           of a millimetre add crossings of the surface's particle noise, which
                           shorten the crossings' mean period; that and the extrema's decay are
                           reported beside it)
    pipe_2, pipe_1.38,     the pipe in the tank, 2 s at l0 = 2, 1.38, 1.0, 0.69 mm: first peak,
    pipe_1.0, pipe_0.69    second maximum and first period reported (their change from 1.0 to
                           0.69 mm < 1.5 % is judged in the table's last lines), column pressure
                           noise < 15 Pa at 2 mm, at least two rebounds by 2 s
    drop_10, drop_20       water drop (circle, nu = 1e-6, R = 5 mm) at R = 10 and 20 l0, 0.5 s:
                           none beyond R + 3 l0, KE < 1 % of sigma 2 pi R
    drop_dt4               drop_20 at a quarter of the capillary time step: stable, as drop_20
    ellipse_20, ellipse_30 n = 2 oscillation, 0.3 s: omega^2 within 5 % of 6 sigma / (rho R^3)
    laplace_30             circle at R = 30 l0, 0.05 s: interior pressure within 5 % of sigma / R
    dam_break              Martin and Moyce at 2 mm: front error after the best shift < 2 % with
                           the shift in 8-14 ms; raw error reported
    draining_1mm           draining tank at 1 mm: jet >= 0.9 sqrt(2gh); C_d >= 0.58
    vessels                communicating vessels (u_tube preset vessels_ci): the legs' level, weighted
                           by their widths, within 0.5 mm of volume conservation over the last
                           tenth (the plain mean and the level difference reported)

The full table is long (the 0.69 mm pipe alone is about 40 minutes a twin on one core of a 2-core
AMD EPYC with 512 KB of L2): run
cases a few at a time; the table is re-written from every finished run in OUT each time.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "scenes"))

from free_surface_study import dam_figures, drop_figures, pipe_figures, tank_figures  # noqa: E402
from list_order_twins import CHILD  # noqa: E402

from tmps.outputs.series import read_series  # noqa: E402

TWINS = {"shift0": (0.0, True), "shift0.5": (0.5, True), "shift0.25": (0.25, True), "nofastmath": (0.0, False)}

_DROP = ["--set", "nu=1e-6", "--set", "radius=5e-3"]
# case: (scene, arguments)
CASES = {
    "still_2mm": ("hydrostatic.py", ["--t-end", "5", "--l0", "2e-3", "--snapshot-every", "0.5"]),
    "still_1mm": ("hydrostatic.py", ["--t-end", "5", "--l0", "1e-3", "--snapshot-every", "0.5"]),
    "u_tube_ci": ("u_tube.py", ["--preset", "ci", "--snapshot-every", "0"]),
    "u_tube_1mm": ("u_tube.py", ["--snapshot-every", "0"]),
    "slosh": ("slosh.py", ["--t-end", "3", "--snapshot-every", "0"]),
    "pipe_2": ("pipe_in_tank.py", ["--l0", "2e-3", "--snapshot-every", "0.01"]),
    "pipe_1.38": ("pipe_in_tank.py", ["--l0", "1.38e-3", "--snapshot-every", "0.05"]),
    "pipe_1.0": ("pipe_in_tank.py", ["--l0", "1e-3", "--snapshot-every", "0.05"]),
    # the paper's spacing in the geometry of the three coarser cases (the paper preset has 3 mm pipe walls
    # against the scene's 8 mm, and a thinner wall moves the column: first period 0.43 against 0.46 s)
    "pipe_0.69": ("pipe_in_tank.py", ["--l0", "0.69e-3", "--snapshot-every", "0.1"]),
    "drop_10": ("droplet.py", [*_DROP, "--set", "shape=circle", "--l0", "5e-4", "--t-end", "0.5",
                               "--snapshot-every", "0.05"]),
    "drop_20": ("droplet.py", [*_DROP, "--set", "shape=circle", "--l0", "2.5e-4", "--t-end", "0.5",
                               "--snapshot-every", "0.05"]),
    "drop_dt4": ("droplet.py", [*_DROP, "--set", "shape=circle", "--l0", "2.5e-4", "--t-end", "0.5",
                                "--set", "capillary_factor=0.25", "--snapshot-every", "0.05"]),
    "ellipse_20": ("droplet.py", [*_DROP, "--set", "shape=ellipse", "--l0", "2.5e-4", "--t-end", "0.3",
                                  "--snapshot-every", "0"]),
    "ellipse_30": ("droplet.py", [*_DROP, "--set", "shape=ellipse", "--l0", f"{5e-3 / 30!r}", "--t-end", "0.3",
                                  "--snapshot-every", "0"]),
    "laplace_30": ("droplet.py", [*_DROP, "--set", "shape=circle", "--l0", f"{5e-3 / 30!r}", "--t-end", "0.05",
                                  "--snapshot-every", "0"]),
    "dam_break": ("dam_break.py", ["--l0", "2e-3", "--t-end", "0.25", "--snapshot-every", "0.05"]),
    "draining_1mm": ("draining_tank.py", ["--snapshot-every", "0.1"]),
    "vessels": ("u_tube.py", ["--preset", "vessels_ci", "--snapshot-every", "0"]),
}


def _crossings(t, d):
    """Times of the zero crossings of d - mean(d) (linear interpolation)."""
    d = d - np.nanmean(d)
    s = np.nonzero(np.sign(d[1:]) != np.sign(d[:-1]))[0]
    return t[s] - d[s] * (t[s + 1] - t[s]) / (d[s + 1] - d[s]), d


def oscillation(t, d, predicted_period: float) -> dict:
    """Zero crossings about the mean, their mean period against the prediction, and the decay
    rate of the extrema (``u_tube.decay_rate``, a log-linear fit to every extremum)."""
    from u_tube import decay_rate

    tc, dm = _crossings(np.asarray(t, float), np.asarray(d, float))
    period = float(2 * np.mean(np.diff(tc))) if len(tc) >= 2 else float("nan")
    return {"crossings": int(len(tc)), "period_s": period, "period_error_pct": 100 * (period / predicted_period - 1),
            "decay_1_s": decay_rate(t, dm)}


def _series_manifest(run: Path):
    return read_series(run / "series.csv"), json.loads((run / "manifest.json").read_text())


def u_tube_figures(run: Path) -> dict:
    """The crossings and the extrema's fit (judged: the targets' measures), and a damped cosine fitted
    to the whole level difference (reported: at the CI size, 3 crossings in 0.8 s, one glitch of the
    level difference moves the crossings and the extrema's fit)."""
    s, man = _series_manifest(run)
    T = man["predictions"]["u_tube_period_s"]
    return {**oscillation(s["t"], s["level_difference"], T), **damped_cosine(s["t"], s["level_difference"], T)}


def damped_cosine(t, d, predicted_period: float) -> dict:
    """Period and decay rate of a damped cosine A exp(-g t) cos(w t + ph) + C fitted to d(t): robust
    where late, small swings add crossings of the surface's particle noise."""
    from scipy.optimize import curve_fit

    def f(t, A, g, w, ph, C):
        return A * np.exp(-g * t) * np.cos(w * t + ph) + C

    t, d = np.asarray(t, float), np.asarray(d, float)
    ok = np.isfinite(d)
    try:
        (A, g, w, ph, C), _ = curve_fit(f, t[ok], d[ok], p0=[np.nanmax(np.abs(d)), 1.0, 2 * np.pi / predicted_period,
                                                               0.0, np.nanmean(d)], maxfev=20000)
    except RuntimeError:
        return {"fit_period_error_pct": float("nan"), "fit_decay_1_s": float("nan")}
    return {"fit_period_error_pct": 100 * (2 * np.pi / abs(w) / predicted_period - 1), "fit_decay_1_s": float(g)}


def slosh_figures(run: Path) -> dict:
    s, man = _series_manifest(run)
    T = man["predictions"]["slosh_period_s"]
    return {**oscillation(s["t"], s["level_left"], T), **damped_cosine(s["t"], s["level_left"], T)}


def pipe_convergence_figures(run: Path) -> dict:
    """First peak (mm) and its time, second maximum (mm), first period (s: between the first two
    maxima), rebounds (maxima after the first) and the column pressure noise (Pa)."""
    s, man = _series_manifest(run)
    t, L = s["t"], s["column_length"]
    out = pipe_figures(run)
    # maxima of the curve smoothed over 10 ms that are the largest within 0.1 s either side and
    # stand 2 mm above the lowest point of the next 0.25 s: swings, not a ripple of one particle
    step = max(np.median(np.diff(t)), 1e-9)
    k, win, ahead = max(1, int(round(0.01 / step))), max(1, int(round(0.1 / step))), max(1, int(round(0.25 / step)))
    Ls = np.convolve(L, np.ones(k) / k, mode="same")
    big = [j for j in range(1, len(Ls) - 1) if Ls[j] == Ls[max(0, j - win):j + win + 1].max()
           and Ls[j] - Ls[j:j + ahead].min() > 2e-3]
    out["second_max_mm"] = 1000 * float(L[big[1]]) if len(big) > 1 else float("nan")
    out["first_period_s"] = float(t[big[1]] - t[big[0]]) if len(big) > 1 else float("nan")
    out["rebounds"] = max(0, len(big) - 1)
    out["rigid_column_period_s"] = man["predictions"].get("rigid_column_period_s", float("nan"))
    return out


def ellipse_figures(run: Path) -> dict:
    from scipy.optimize import curve_fit

    s, man = _series_manifest(run)
    t, D = s["t"], s["deformation"]
    w_th = np.sqrt(man["predictions"]["mode2_omega2_1_s2"])

    def f(t, A, g, w, ph, C):
        return A * np.exp(-g * t) * np.cos(w * t + ph) + C

    try:
        (A, g, w, ph, C), _ = curve_fit(f, t, D, p0=[D[0], 1.0, w_th, 0.0, 0.0], maxfev=20000)
    except RuntimeError:
        return {"omega2_error_pct": float("nan")}
    return {"omega2_error_pct": 100 * ((w * w + g * g) / w_th**2 - 1), "decay_1_s": float(g)}


def laplace_figures(run: Path) -> dict:
    s, man = _series_manifest(run)
    p = man["params"]
    late = s["t"] >= 0.6 * s["t"][-1]
    return {"laplace_error_pct": 100 * (float(np.nanmean(s["interior_pressure"][late])) / (p["sigma"] / p["radius"]) - 1)}


def draining_figures(run: Path) -> dict:
    from draining_tank import discharge_coefficient

    s, man = _series_manifest(run)
    late = s["t"] >= 0.05
    return {"jet_over_torricelli": float(np.nanmean(s["jet_speed"][late] / s["torricelli_speed"][late])),
            "c_d": discharge_coefficient(s, man["params"]["outlet"], man["params"]["g"], 0.05)}


def vessels_figures(run: Path) -> dict:
    """Over the last tenth of the run: the legs' level weighted by their widths (the water's volume above
    the bottom section over the two legs' width: what volume conservation fixes, whether or not the legs
    still swing), judged; the plain mean of the two levels, reported (it swings with the level
    difference, the legs being 16 and 40 mm wide); the level difference's largest size, reported (how
    far from settled)."""
    s, man = _series_manifest(run)
    late = s["t"] >= 0.9 * s["t"][-1]
    w_l = man["params"]["width"]
    w_r = man["params"]["width_right"] or w_l
    final = man["predictions"]["final_level_m"]
    volume = (w_l * s["level_left"][late] + w_r * s["level_right"][late]).mean() / (w_l + w_r)
    mean = 0.5 * (s["level_left"][late] + s["level_right"][late]).mean()
    d = s["level_difference"][late]
    return {"volume_level_error_mm": 1000 * float(volume - final),
            "final_level_error_mm": 1000 * float(mean - final),
            "late_difference_mm": 1000 * float(np.abs(d).max())}


def _lt(x):
    return lambda v: v < x


def _le(x):
    return lambda v: v <= x


def _ge(x):
    return lambda v: v >= x


def _abs_lt(x):
    return lambda v: abs(v) < x


# case: (figures, {figure: (target text, predicate)}); a figure without a target is reported only
JUDGED = {
    "still": (tank_figures, {"u_max_after_0.2s": ("< 4 mm/s", _lt(4e-3)), "p_rms_pct": ("< 0.6 %", _lt(0.6)),
                             "lost": ("0", lambda v: v == 0), "ke_end": ("<= KE(0.25 s)", None)}),
    "u_tube": (u_tube_figures, {"crossings": (">= 4", _ge(4)), "period_error_pct": ("within 2 %", _abs_lt(2.0)),
                                "decay_1_s": ("<= 1.0 1/s (1 mm)", None),
                                "fit_period_error_pct": ("reported (damped-cosine fit)", None),
                                "fit_decay_1_s": ("reported (damped-cosine fit)", None)}),
    "slosh": (slosh_figures, {"crossings": (">= 12", _ge(12)),
                              "fit_period_error_pct": ("within 1 % (damped-cosine fit)", _abs_lt(1.0)),
                              "fit_decay_1_s": ("<= 0.25 1/s (damped-cosine fit)", _le(0.25)),
                              "period_error_pct": ("reported (mean of the crossings)", None),
                              "decay_1_s": ("reported (fit to the extrema)", None)}),
    "pipe": (pipe_convergence_figures, {"rebounds": (">= 2", _ge(2)), "peak_mm": ("reported", None),
                                        "second_max_mm": ("reported", None), "first_period_s": ("reported", None),
                                        "column_p_noise_pa": ("< 15 Pa at 2 mm", None)}),
    "drop": (drop_figures, {"max_far": ("0", lambda v: v == 0), "max_ke_over_e0": ("< 0.01", _lt(0.01))}),
    "ellipse": (ellipse_figures, {"omega2_error_pct": ("within 5 %", _abs_lt(5.0))}),
    "laplace": (laplace_figures, {"laplace_error_pct": ("within 5 %", _abs_lt(5.0))}),
    "dam": (dam_figures, {"front_error_shifted_pct": ("< 2 %", _lt(2.0)),
                          "shift_ms": ("8-14 ms", lambda v: 8.0 <= v <= 14.0), "front_error_pct": ("reported", None)}),
    "draining": (draining_figures, {"jet_over_torricelli": (">= 0.9", _ge(0.9)), "c_d": (">= 0.58", _ge(0.58))}),
    "vessels": (vessels_figures, {"volume_level_error_mm": ("within 0.5 mm", _abs_lt(0.5)),
                                  "final_level_error_mm": ("reported (the plain mean of the legs)", None),
                                  "late_difference_mm": ("reported (the largest level difference, last tenth)", None)}),
}


def kind_of(case: str) -> str:
    for k in ("still", "u_tube", "slosh", "pipe", "drop", "ellipse", "laplace", "dam", "draining", "vessels"):
        if case.startswith(k):
            return k
    raise KeyError(case)


def case_targets(case: str) -> dict:
    """The case's own targets: the still tank's KE(5 s) <= KE(0.25 s), the U-tube's damping at
    1 mm, the pipe's noise at 2 mm."""
    fig, tg = JUDGED[kind_of(case)]
    tg = dict(tg)
    if kind_of(case) == "still":
        tg["ke_end"] = ("<= KE(0.25 s)", None)  # judged against the same twin's ke_0.25s in judge()
    if case == "u_tube_1mm":
        tg["decay_1_s"] = ("<= 1.0 1/s", _le(1.0))
    if case == "pipe_2":
        tg["column_p_noise_pa"] = ("< 15 Pa", _lt(15.0))
    return tg


def run_twin(out: Path, scheme: str, case: str, twin: str, force: bool, cores, label: str = "",
             sets: tuple = ()) -> Path:
    from tmps.bench import run_on_a_core

    scene, args = CASES[case]
    shift, fast = TWINS[twin]
    run = out / (label or scheme) / case / twin
    man = run / "manifest.json"
    if not force and man.is_file():
        try:
            if json.loads(man.read_text()).get("status") == "finished":
                return run
        except ValueError:
            pass
    cmd = [sys.executable, "-c", CHILD, str(shift), "run", str(ROOT / "scenes" / scene), "--no-render",
           "--checkpoint-every", "0", "--quiet", "--force", "--out", str(run), "--scheme", scheme,
           "--set", f"fast_math={str(fast).lower()}", *args, *[x for s in sets for x in ("--set", s)]]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    # each twin sets fast_math itself: the whole-suite switch would make the nofastmath twin a copy of shift0
    env.pop("TMPS_FAST_MATH", None)
    rc = run_on_a_core(cmd, cores, env=env).returncode
    if rc not in (0, 1):
        print(f"scheme_targets: {case}/{twin} exited with {rc} (see {run})", file=sys.stderr)
    return run


def judge(case: str, figs: dict) -> dict:
    """{figure: True/False/None} for one twin."""
    out = {}
    for name, (_, pred) in case_targets(case).items():
        v = figs.get(name)
        if case.startswith("still") and name == "ke_end":
            out[name] = None if v is None else bool(v <= figs.get("ke_0.25s", float("inf")))
        elif pred is None or v is None or (isinstance(v, float) and not np.isfinite(v)):
            out[name] = None if pred is None else False
        else:
            out[name] = bool(pred(v))
    return out


def table(out: Path, scheme: str, described: str = "") -> tuple[str, dict, bool]:
    """The markdown table from every finished run under OUT/<scheme>, and whether every judged
    target held on every twin."""
    rows, record, ok = [], {}, True
    for case in CASES:
        figs_by_twin = {}
        for twin in TWINS:
            run = out / scheme / case / twin
            if not (run / "manifest.json").is_file():
                continue
            try:
                status = json.loads((run / "manifest.json").read_text()).get("status")
                figs = JUDGED[kind_of(case)][0](run) if status == "finished" else {}
            except Exception as e:  # a damaged or incomplete run: reported, never the end of the table
                status, figs = f"no figures ({type(e).__name__}: {e})", {}
            figs_by_twin[twin] = {"status": status, **{k: v for k, v in figs.items() if k != "status"}}
        if not figs_by_twin:
            continue
        record[case] = figs_by_twin
        for name, (target, _) in case_targets(case).items():
            vals = [f.get(name) for f in figs_by_twin.values() if isinstance(f.get(name), (int, float))]
            verdicts = [judge(case, f).get(name) if f["status"] == "finished" else False
                        for f in figs_by_twin.values()]
            if any(v is False for v in verdicts):
                ok = False
            verdict = "—" if all(v is None for v in verdicts) else ("yes" if all(v is not False for v in verdicts)
                                                                    else "**no**")
            spread = (f"{min(vals):.4g}" if len(vals) and min(vals) == max(vals)
                      else f"{min(vals):.4g} – {max(vals):.4g}" if vals else "n/a")
            rows.append(f"| {case} | {name} | {spread} | {target} | {verdict} | {len(figs_by_twin)} |")
    conv = []
    if "pipe_1.0" in record and "pipe_0.69" in record:
        for name in ("peak_mm", "second_max_mm"):
            a = [f[name] for f in record["pipe_1.0"].values() if name in f]
            b = [f[name] for f in record["pipe_0.69"].values() if name in f]
            if a and b:
                change = 100 * abs(np.mean(b) / np.mean(a) - 1)
                ok &= change < 1.5
                conv.append(f"| pipe 1.0 -> 0.69 mm | {name} change | {change:.2f} % (twin means) | < 1.5 % | "
                            f"{'yes' if change < 1.5 else '**no**'} | {len(a)}+{len(b)} |")
    head = (f"# Targets of the named schemes: `{described or scheme}`\n\n"
            "`python benchmarks/scheme_targets.py OUT --scheme " + (described or scheme) + "`; each figure's range over the "
            "twins run (shift0, shift0.5, shift0.25: list orders; nofastmath: fast-math off).\n\n"
            "| case | figure | over the twins | target | met on every twin | twins |\n|---|---|---|---|---|---|\n")
    return head + "\n".join(rows + conv) + "\n", record, ok


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path)
    p.add_argument("--scheme", default="tmps")
    p.add_argument("--cases", default=",".join(CASES), help="comma-separated, of: " + ", ".join(CASES))
    p.add_argument("--twins", default=",".join(TWINS), help="comma-separated, of: " + ", ".join(TWINS))
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--force", action="store_true", help="re-run finished twins already in OUT")
    p.add_argument("--table-only", action="store_true", help="write the table from OUT's runs, run nothing")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a switch or parameter for every run (a candidate); needs --label")
    p.add_argument("--label", default="", help="the folder and the table's name for a --set candidate")
    a = p.parse_args(argv)
    from tmps import schemes

    cases, twins = a.cases.split(","), a.twins.split(",")
    bad = [c for c in cases if c not in CASES] + [t for t in twins if t not in TWINS]
    if a.set and not a.label:
        print("scheme_targets: --set needs --label NAME (the candidate's folder under OUT)", file=sys.stderr)
        return 2
    if bad or a.scheme not in schemes.SCHEMES or a.jobs < 1:
        print(f"scheme_targets: unknown {', '.join(bad) or 'scheme ' + a.scheme}; cases: {', '.join(CASES)}; "
              f"twins: {', '.join(TWINS)}; schemes: {', '.join(schemes.SCHEMES)}; --jobs at least 1", file=sys.stderr)
        return 2
    if not a.table_only:
        from tmps.bench import core_queue

        cores = core_queue(a.jobs) if a.jobs > 1 else None
        jobs = [(c, t) for c in cases for t in twins]
        with ThreadPoolExecutor(a.jobs) as pool:
            list(pool.map(lambda ct: run_twin(a.out, a.scheme, ct[0], ct[1], a.force, cores, a.label, a.set), jobs))
    name = a.label or a.scheme
    text, record, ok = table(a.out, name, a.scheme + "".join(f" --set {s}" for s in a.set))
    (a.out / name).mkdir(parents=True, exist_ok=True)
    (a.out / name / "targets.md").write_text(text)
    (a.out / name / "targets.json").write_text(json.dumps(record, indent=1, default=float))
    print(text)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
