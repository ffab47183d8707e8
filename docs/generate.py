"""Regenerate the tables of README.md and docs/*.md that quote measured figures.

One fact in one place: a figure is measured into a result file under
``benchmarks/results/`` once (the benchmark's own csv/json, or, where a figure
was measured before its benchmark wrote files, a json holding the figure, the
command that measures it, the machine and the date), and every table that quotes
it is written from that file by this script.  A generated table sits between

    <!-- generated: NAME (source: FILES; python docs/generate.py) -->
    ...
    <!-- end generated -->

and ``tests/test_docs.py`` regenerates every one in memory and fails, naming the
table, when the committed text differs.  To change a figure, change (or re-measure)
its result file and run

    python docs/generate.py            # rewrite the stale tables in place
    python docs/generate.py --check    # list the stale tables, exit 1 if any

The tables that quote figures but are still typed by hand are named in
``HAND_WRITTEN`` below, each with its reason.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

BLOCK = re.compile(
    r"(?P<head><!-- generated: (?P<name>[\w-]+) \(source: (?P<src>[^;]*); python docs/generate\.py\) -->\n)"
    r"(?P<body>.*?)"
    r"(?P<tail><!-- end generated -->)", re.S)

# name -> (source files relative to the repository root, function returning the table's text)
TABLES: dict[str, tuple[tuple[str, ...], Callable[[], str]]] = {}

# tables that quote figures and are still typed by hand, each with the reason
HAND_WRITTEN = {
    "docs/performance.md, the defaults at l0 = 1.38 mm": "its ranges are pooled from benchmarks/results/twins/*.md, "
    "tables written by hand from several twin runs (no machine-readable file of the pooled runs yet)",
    "docs/performance.md, recommended settings": "each cell cites the run-times row and a twin range in words; "
    "the run-times figures themselves are generated",
    "docs/performance.md, where the time goes": "stage timers of two runs whose manifests are not committed; "
    "re-measuring writes them (tmps run ..., manifest stage_seconds)",
    "docs/study.md, the example study.md": "an example of the tool's output, not a measured claim",
    "docs/notebook/*.md": "the lab notebook is the record: figures as measured at the time, not current facts",
}


def table(name: str, *sources: str):
    """Register ``fn`` as the generator of table ``name``, read from ``sources``."""
    def register(fn):
        TABLES[name] = (sources, fn)
        return fn
    return register


# -- formatting -----------------------------------------------------------------------------------

def md(columns, rows) -> str:
    """A markdown table; each row a list of cells."""
    def line(cells):
        return "|" + "".join(f" {c} |" if str(c) else " |" for c in cells)

    lines = [line(columns), "|" + "---|" * len(columns)] + [line(r) for r in rows]
    return "\n".join(lines) + "\n"


def sig3(x: float) -> str:
    """Three significant figures, trailing zeros kept (83.0, 123, 4.92)."""
    if x == 0:
        return "0"
    decimals = max(0, 2 - int(math.floor(math.log10(abs(x)))))
    return f"{x:.{decimals}f}"


def sci(x: float) -> str:
    """Two significant figures in e-notation without the exponent's padding (2.1e-7)."""
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def count(n) -> str:
    """An integer with thousands commas (20,000)."""
    return f"{int(round(float(n))):,}"


def pct(x: float, decimals: int = 2, sign: bool = False) -> str:
    """A fraction as a percentage (0.0324 -> 3.24 %); zero as 0; minus as the typographic minus."""
    if x == 0:
        return "0"
    s = f"{100 * x:+.{decimals}f}" if sign else f"{100 * x:.{decimals}f}"
    return s.replace("-", "\u2212") + " %"


def read_csv(rel: str) -> dict[str, dict[str, str]]:
    with open(ROOT / rel, newline="", encoding="utf-8") as f:
        return {r["setting"]: r for r in csv.DictReader(f)}


def read_json(rel: str):
    return json.loads((ROOT / rel).read_text(encoding="utf-8"))


def recorded(rel: str) -> str:
    """A recorded table (a json of columns and rows of cells, with command, machine and date)."""
    d = read_json(rel)
    return md(d["columns"], [[r[c] for c in d["columns"]] for r in d["rows"]])


# -- the tables -----------------------------------------------------------------------------------

@table("run-times", "benchmarks/results/run_times.json")
def run_times() -> str:
    return recorded("benchmarks/results/run_times.json")


PIPE_BENCH_ROWS = (  # bench.csv setting -> the row's label, in the table's order
    ("reference", "reference (dt 1e-4, tol 1e-10)"),
    ("courant=0.05", "Courant 0.05"),
    ("dt=1e-4", "fixed dt 1e-4"),
    ("courant=0.1", "Courant 0.1"),
    ("base", "**base: Courant 0.2, tol 1e-6, f64, deflated SSOR (omega auto = 1.0)**"),
    ("courant=0.3", "Courant 0.3"),
    ("courant=0.4", "Courant 0.4"),
    ("cg_tol=1e-10", "CG tol 1e-10"),
    ("cg_tol=1e-8", "CG tol 1e-8"),
    ("cg_tol=1e-4", "CG tol 1e-4"),
    ("precision=f32", "precision f32"),
    ("precond=jacobi", "Jacobi preconditioner"),
    ("deflation=False", "SSOR without deflation (omega auto = 1.4)"),
)


@table("pipe-bench", "benchmarks/results/bench/bench.csv", "benchmarks/results/bench/fifth_pass/bench.csv",
       "benchmarks/results/bench/before/bench.csv")
def pipe_bench() -> str:
    now = read_csv("benchmarks/results/bench/bench.csv")
    fifth = read_csv("benchmarks/results/bench/fifth_pass/bench.csv")
    before = read_csv("benchmarks/results/bench/before/bench.csv")
    rows = []
    for key, label in PIPE_BENCH_ROWS:
        r = now[key]
        rows.append([label, count(r["steps"]), sig3(float(r["wall_s"])), f"{float(r['ms_per_step']):.2f}",
                     f"{float(r['cg_iterations']):.1f}", pct(float(r["error"])),
                     pct(float(r["peak_err"]), 1, sign=True) if float(r["peak_err"]) else "0",
                     f"{float(r['ms_pressure_solve']):.2f}",
                     sig3(float(fifth[key]["wall_s"])) if key in fifth else "",
                     sig3(float(before[key]["wall_s"])) if key in before else ""])
    return md(["setting", "steps", "wall (s)", "ms/step", "CG it./step", "column-length RMS error (of peak)",
               "peak error", "solve ms/step", "wall, fifth pass (s)", "wall before (s)"], rows)


DAM_BENCH_ROWS = (
    ("base", "Courant 0.2 (default)"),
    ("reference", "Courant 0.3 (the bench's reference)"),
    ("courant=0.4", "Courant 0.4"),
    ("courant=0.5", "Courant 0.5"),
)


@table("dam-bench", "benchmarks/results/bench_dam/bench.csv", "benchmarks/results/bench_dam/first_pass/bench.csv",
       "benchmarks/results/bench_dam/before/bench.csv", "benchmarks/results/bench_dam/peer_point.json",
       "benchmarks/results/peer/sixth_pass/peer_default.json")
def dam_bench() -> str:
    now = read_csv("benchmarks/results/bench_dam/bench.csv")
    first = read_csv("benchmarks/results/bench_dam/first_pass/bench.csv")
    before = read_csv("benchmarks/results/bench_dam/before/bench.csv")
    rows = []
    for key, label in DAM_BENCH_ROWS:
        r, b = now[key], before.get(key)
        was = (f"{count(b['steps'])}, {sig3(float(b['wall_s']))} s, {pct(float(b['error']), 1)}"
               if b is not None and key != "reference" else "")
        rows.append([label, count(r["steps"]), f"{float(r['wall_s']):.2f}", f"{float(r['ms_per_step']):.2f}",
                     pct(float(r["error"]), 1), f"{sig3(float(first[key]['wall_s']))} s", was])
    import statistics

    p = read_json("benchmarks/results/bench_dam/peer_point.json")
    loop = statistics.median(r["splishsplash"]["loop_s"] for r in read_json(p["loop_s_from"])["rows"])
    rows.append([p["label"], count(p["steps"]), f"{loop:.2f}", "", pct(p["front_error"], 1), "", ""])
    return md(["setting", "steps", "loop wall (s)", "ms/step", "mean front error (no shift)",
               "first speed pass: loop wall", "before: steps, loop wall, error"], rows)


@table("peer-side-by-side", "benchmarks/results/peer/peer_courant0.4.json", "benchmarks/results/peer/peer_default.json")
def peer_side_by_side() -> str:
    import statistics

    rows = []
    for rel, label in (("benchmarks/results/peer/peer_courant0.4.json", "Courant 0.4"),
                       ("benchmarks/results/peer/peer_default.json", "Courant 0.2 (default; `peer_default.md`)")):
        d = read_json(rel)["rows"]
        ours = statistics.median(r["tmps"]["wall_s"] for r in d)
        peer = statistics.median(r["splishsplash"]["wall_s"] for r in d)
        rows.append([label, f"{ours:.2f} s", f"{peer:.2f} s", f"{ours / peer:.2f}",
                     f"{pct(d[0]['tmps']['front_error'], 1)} / {pct(d[0]['splishsplash']['front_error'], 1)}"])
    return md(["setting", "tmps", "SPlisHSPlasH", "ratio", "front error, tmps / peer"], rows)


@table("pipe-convergence", "benchmarks/results/pipe/pipe_study.json")
def pipe_convergence() -> str:
    return recorded("benchmarks/results/pipe/pipe_study.json")


@table("hydrostatic-lattices", "benchmarks/results/hydrostatic/lattices.json")
def hydrostatic_lattices() -> str:
    return recorded("benchmarks/results/hydrostatic/lattices.json")


@table("still-tank", "benchmarks/results/free_surface/still_tank_paper_5s.json",
       "benchmarks/results/free_surface/study_c.json", "benchmarks/results/free_surface/study_c_l1.json")
def still_tank() -> str:
    paper = read_json("benchmarks/results/free_surface/still_tank_paper_5s.json")

    def row(label, t):
        return [label, sci(t["ke_0.25s"]), sci(t["ke_1s"]), sci(t["ke_end"]),
                f"{1e3 * t['u_max_after_0.2s']:.2g} mm/s", f"{t['p_rms_pct']:.2f} %", str(t["lost"])]

    rows = [row(paper["label"], paper["tank"]),
            row("2 mm, default (`spp`, `sum`)", read_json("benchmarks/results/free_surface/study_c.json")["tank"]),
            row("1 mm, default", read_json("benchmarks/results/free_surface/study_c_l1.json")["tank"])]
    return md(["l0, model", "KE at 0.25 s (J/m)", "KE at 1 s", "KE at 5 s",
               "u_max after 0.2 s (limit 0.01 sqrt(gH) = 8.2 mm/s)", "pressure RMS error, last second",
               "particles lost"], rows)


@table("classroom", "benchmarks/results/classroom/classroom.json")
def classroom() -> str:
    return recorded("benchmarks/results/classroom/classroom.json")


@table("worksheet-twins", "benchmarks/results/worksheet/period_ratios.json")
def worksheet_twins() -> str:
    d = read_json("benchmarks/results/worksheet/period_ratios.json")

    def cell(r):
        if isinstance(r, list):
            return f"{r[0]:.2f}–{r[1]:.2f}" if r[0] != r[1] else f"{r[0]:.2f}"
        return f"{r:.3f}"

    lows = [min(r[i][0] if isinstance(r[i], list) else r[i] for r in (t["ratios"] for t in d["twins"]))
            for i in range(len(d["widths_mm"]))]
    highs = [max(r[i][1] if isinstance(r[i], list) else r[i] for r in (t["ratios"] for t in d["twins"]))
             for i in range(len(d["widths_mm"]))]
    rows = [[t["twin"], *[cell(r) for r in t["ratios"]]] for t in d["twins"]]
    rows.append(["**all twins**", *[f"**{lo:.3f}–{hi:.3f}**" for lo, hi in zip(lows, highs)]])
    return md(["twin", *[f"{w} mm pipe" for w in d["widths_mm"]]], rows)


# -- the blocks in the documents ------------------------------------------------------------------

def regenerate(text: str, where: str = "") -> tuple[str, list[str]]:
    """``text`` with every generated block rewritten, and the names of the blocks that changed."""
    stale: list[str] = []

    def sub(m: re.Match) -> str:
        name = m.group("name")
        if name not in TABLES:
            raise KeyError(f"{where}: no generator for table {name!r} (docs/generate.py TABLES)")
        sources, fn = TABLES[name]
        head = f"<!-- generated: {name} (source: {', '.join(sources)}; python docs/generate.py) -->\n"
        body = fn()
        if head != m.group("head") or body != m.group("body"):
            stale.append(name)
        return head + body + m.group("tail")

    return BLOCK.sub(sub, text), stale


def check() -> list[str]:
    """'FILE: NAME' of every generated table whose committed text differs from its result files."""
    out = []
    for path in DOCS:
        _, stale = regenerate(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)))
        out += [f"{path.relative_to(ROOT)}: {n}" for n in stale]
    return out


def blocks() -> list[str]:
    """'FILE: NAME' of every generated table in the documents."""
    return [f"{p.relative_to(ROOT)}: {m.group('name')}" for p in DOCS
            for m in BLOCK.finditer(p.read_text(encoding="utf-8"))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="list the stale tables and exit 1 if any; write nothing")
    args = ap.parse_args(argv)
    if args.check:
        stale = check()
        for s in stale:
            print(f"stale: {s}")
        return 1 if stale else 0
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        new, stale = regenerate(text, str(path.relative_to(ROOT)))
        if stale:
            path.write_text(new, encoding="utf-8")
            print(f"{path.relative_to(ROOT)}: regenerated {', '.join(stale)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
