"""Bit-for-bit check of a structural change: run every scene for a few hundred
steps with one checkout, then with another, and compare every snapshot array
and every series.csv column exactly.

    python benchmarks/same_outputs.py run  REPO OUT     # runs the cases below with REPO's code
    python benchmarks/same_outputs.py diff OUT_A OUT_B  # exit 0 only if all outputs are identical

Each case is a ``tmps run`` of one scene (or preset) whose stages between
them cover the whole step: collision on and off, surface tension, both
preconditioners, both surface rules, f64 and both lattices.  A case takes
2 to 20 s on a 2-core machine; wall-clock columns (none are in snapshots or
series.csv) are not compared.

Layout: Taichi compiles with fast_math, so LLVM may vectorise a float sum
(4-lane partial sums) and the grouping can follow the data's alignment.
Moving a field into another SNode tree (fields declared after the first
kernel launch start a new one) then changes last digits.  Measured on the
structure change that moved the CG unknowns from the particle
state into the pressure system, the Jacobi cases differ from step 15 on at
1e-15 (max speed); allocating that one field where it was before makes every
case identical again.  Runs of one build are reproducible.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

# name: (scene, t_end s, extra arguments); t_end chosen for 150-400 steps.  Each case names its
# scheme (tmps/schemes.py), so a later change of the default scheme leaves the baseline as it is;
# classic, smooth and paper2004 are the per-scene models before named schemes, bit for bit
# (checked against the code before tmps/schemes.py existed, which ran them as scene defaults)
CASES = {
    "hydrostatic": ("scenes/hydrostatic.py", "0.1", ["--scheme", "classic", "--snapshot-every", "0.02"]),
    "hydrostatic_square_jacobi": ("scenes/hydrostatic.py", "0.05",
                                  ["--scheme", "classic", "--set", "lattice=square", "--set", "precond=jacobi",
                                   "--snapshot-every", "0.01"]),
    "pipe": ("scenes/pipe_in_tank.py", "0.1", ["--scheme", "paper2004", "--l0", "0.002", "--snapshot-every", "0.02"]),
    "pipe_density_rule": ("scenes/pipe_in_tank.py", "0.05",
                          ["--scheme", "paper2004", "--l0", "0.002", "--set", "surface_rule=density",
                           "--set", "collision=false", "--snapshot-every", "0.01"]),
    "dam_break": ("scenes/dam_break.py", "0.1", ["--scheme", "classic", "--snapshot-every", "0.02"]),
    "droplet": ("scenes/droplet.py", "0.1", ["--scheme", "classic", "--snapshot-every", "0.02"]),
    "slosh": ("scenes/slosh.py", "0.1", ["--scheme", "smooth", "--snapshot-every", "0.02"]),
}


def run(repo: Path, out: Path) -> int:
    env = dict(os.environ, PYTHONPATH=str(repo))
    for name, (scene, t_end, extra) in CASES.items():
        args = [sys.executable, "-m", "tmps.cli", "run", str(repo / scene), "--out", str(out / name), "--force",
                "--quiet", "--t-end", t_end, "--checkpoint-every", "0", "--set", "threads=2", *extra]
        if "--no-render" in (repo / "tmps" / "cli.py").read_text():  # versions that render at the end
            args.insert(4, "--no-render")
        proc = subprocess.run(args, env=env, cwd=repo, capture_output=True, text=True)
        print(f"{name}: {proc.stdout.strip() or proc.stderr.strip()[-300:]}")
        if proc.returncode != 0:
            return 1
    return 0


def diff(a: Path, b: Path) -> int:
    bad = 0
    for name in CASES:
        snaps_a = sorted((a / name / "snapshots").glob("*.npz"))
        snaps_b = sorted((b / name / "snapshots").glob("*.npz"))
        if [s.name for s in snaps_a] != [s.name for s in snaps_b] or not snaps_a:
            print(f"{name}: snapshot files differ: {len(snaps_a)} against {len(snaps_b)}")
            bad += 1
            continue
        worst = ""
        for sa, sb in zip(snaps_a, snaps_b):
            with np.load(sa) as za, np.load(sb) as zb:
                if sorted(za.files) != sorted(zb.files):
                    worst = f"{sa.name}: keys {sorted(za.files)} against {sorted(zb.files)}"
                    break
                for key in za.files:
                    if not np.array_equal(za[key], zb[key]):
                        worst = f"{sa.name}: '{key}' differs"
                        break
            if worst:
                break
        sa_text = (a / name / "series.csv").read_text().splitlines()
        sb_text = (b / name / "series.csv").read_text().splitlines()
        if not worst and sa_text != sb_text:
            worst = "series.csv differs"
        print(f"{name}: {len(snaps_a)} snapshots, {len(sa_text) - 1} series rows: "
              f"{worst or 'identical'}")
        bad += bool(worst)
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("run", "diff"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        sys.exit(2)
    cmd, x, y = sys.argv[1], Path(sys.argv[2]).resolve(), Path(sys.argv[3]).resolve()
    sys.exit(run(x, y) if cmd == "run" else diff(x, y))
