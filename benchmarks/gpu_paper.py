"""The paper case and the pipe at l0 = 2 mm on a GPU backend, against the CPU, one after the other.

    python benchmarks/gpu_paper.py OUT [--arch gpu|cuda|vulkan|metal] [--case paper|pipe2mm|both]
                                       [--t-end S] [--no-cpu]

Each case is one ``tmps run`` of ``scenes/pipe_in_tank.py`` (no rendering, no snapshots or
checkpoints), whole process timed from outside:
    paper     --preset paper --dt auto  (l0 = 0.69 mm, 20,970 particles; the speed work's target 3, docs/notebook/speed.md)
    pipe2mm   --set l0=2e-3             (3,687 particles; target 2)
first with ``--arch ARCH`` (the pressure solve on the parallel path: ``cg_path = auto``
selects it on a GPU backend, Jacobi-preconditioned, fixed-order reductions), then on the
CPU as the scenes default it (one pinned thread, the serial deflated SSOR CG).  The
window is ``--t-end`` simulated seconds (default 0.05); ms per step is the manifest's
stage time over the steps after the first ten (which compile kernels).

Where the machine has no GPU backend (Taichi falls back to the CPU, which tmps refuses),
the GPU rows say so in one line and the CPU rows are still measured; the exit status is
0 either way, 2 on bad arguments.  Written: OUT/gpu.json (every run, with its stage
table) and OUT/gpu.md.  Quote the GPU's name (``nvidia-smi``, where present) with its
figures, and compare GPU and CPU only as the ratio of one invocation.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "pipe_in_tank.py"
CASES = {"paper": ["--preset", "paper", "--dt", "auto"], "pipe2mm": ["--set", "l0=2e-3"]}
NO_GPU = "not available on this machine"  # tmps.backend's refusal when Taichi fell back to the CPU


def gpu_name() -> str:
    """The NVIDIA card's name where nvidia-smi exists, else ''."""
    if shutil.which("nvidia-smi") is None:
        return ""
    out = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"], capture_output=True, text=True)
    return out.stdout.strip().splitlines()[0] if out.returncode == 0 and out.stdout.strip() else ""


def run_case(case: str, arch: str, t_end: float, out: Path) -> dict:
    """One ``tmps run``; its figures, or {'error': one line} where it could not run."""
    cmd = [sys.executable, "-m", "tmps.cli", "run", str(SCENE), *CASES[case], "--t-end", str(t_end), "--arch", arch,
           "--out", str(out), "--force", "--quiet", "--no-render", "--snapshot-every", "0", "--checkpoint-every", "0"]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        lines = [ln for ln in (res.stderr + res.stdout).splitlines() if ln.strip()]
        msg = next((ln for ln in lines if NO_GPU in ln), lines[-1] if lines else f"exit {res.returncode}")
        return {"case": case, "arch": arch, "error": msg.strip()}
    man = json.loads((out / "manifest.json").read_text())
    timed = man["steps"] - man["timed_from_step"]
    stages = {k: v / timed * 1e3 for k, v in man["stage_seconds"].items()} if timed > 0 else {}
    return {"case": case, "arch": arch, "backend": man.get("backend"), "particles": sum(man["counts"].values()),
            "steps": man["steps"], "t": man["t"], "process_wall_s": wall, "loop_wall_s": man["wall_s"],
            "ms_per_step": sum(stages.values()), "stage_ms": stages}


def table(rows: list[dict], card: str) -> str:
    lines = ["| case | arch | particles | steps | process wall (s) | ms/step | pressure solve ms/step |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['case']} | {r['arch']} | | | | | {r['error']} |")
        else:
            lines.append(f"| {r['case']} | {r['arch']} | {r['particles']:,} | {r['steps']:,} | {r['process_wall_s']:.1f} "
                         f"| {r['ms_per_step']:.2f} | {r['stage_ms'].get('pressure_solve', 0.0):.2f} |")
    head = f"GPU: {card}" if card else "GPU: none named (nvidia-smi absent or silent)"
    return head + "\n\n" + "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path)
    p.add_argument("--arch", default="gpu", choices=("gpu", "cuda", "vulkan", "metal"))
    p.add_argument("--case", default="both", choices=("paper", "pipe2mm", "both"))
    p.add_argument("--t-end", type=float, default=0.05, help="simulated window (s)")
    p.add_argument("--no-cpu", action="store_true", help="skip the CPU runs")
    a = p.parse_args(argv)
    if a.t_end <= 0:
        p.error(f"--t-end {a.t_end:g}: must be positive")
    a.out.mkdir(parents=True, exist_ok=True)
    cases = list(CASES) if a.case == "both" else [a.case]
    rows = []
    for case in cases:
        for arch in [a.arch] + ([] if a.no_cpu else ["cpu"]):
            r = run_case(case, arch, a.t_end, a.out / f"{case}_{arch}")
            rows.append(r)
            print(f"{case} on {arch}: " + (r["error"] if "error" in r else f"{r['ms_per_step']:.2f} ms per step, "
                                           f"{r['steps']} steps, {r['process_wall_s']:.1f} s as one process"))
    if all("error" in r for r in rows if r["arch"] != "cpu"):
        print(f"gpu_paper: no GPU backend on this machine ({a.arch}): only the CPU was measured")
    card = gpu_name()
    (a.out / "gpu.json").write_text(json.dumps({"gpu": card, "runs": rows}, indent=1))
    (a.out / "gpu.md").write_text(table(rows, card))
    return 0


if __name__ == "__main__":
    sys.exit(main())
