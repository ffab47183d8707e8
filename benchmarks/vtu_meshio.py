"""VTU through meshio against tmps/outputs/vtk.py (is our own writer worth keeping?).

One snapshot of the pipe's paper preset (l0 = 0.69 mm, about 21k particles), built without a
run: the scene's initial particles, with the fields a running snapshot has (hydrostatic
pressure, a small random velocity, a number density about n0 with noise, the surface flags of
the fluid's top rows): random low bits are what a running state's floats look like to a
compressor, so the compressed sizes and times are not flattered by zeros.  Each writer writes
the same snapshot atomically (``outputs.files.atomic_path`` around meshio's writer) five times;
the median wall time is reported, with the file size, and each file is read back by meshio's
reader (and by ``tmps.outputs.vtk.read_vtu`` where it can) and compared field by field.

    python benchmarks/vtu_meshio.py [--repeat 5] [--out renders/vtu_meshio] [--preset paper]

Writes the table to stdout; benchmarks/results/vtu_meshio.md holds a run's figures and the decision.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tmps.outputs.files import atomic_path  # noqa: E402
from tmps.outputs.vtk import VTK_VERTEX, read_vtu, write_vtu  # noqa: E402
from tmps.scene import load_scene  # noqa: E402


def snapshot(preset: str) -> dict:
    scene = load_scene(ROOT / "scenes" / "pipe_in_tank.py", preset=preset)
    ps = scene.particles
    rng = np.random.default_rng(31)
    pos = np.asarray(ps.pos, float)
    N = len(pos)
    kind = np.asarray(ps.kind).astype(np.int8)
    depth = scene.values["depth"]
    p = np.clip(1000.0 * 9.81 * (depth - pos[:, 1]), 0.0, None) * (1 + 0.01 * rng.standard_normal(N))
    vel = 0.05 * rng.standard_normal((N, 2))
    n = 6.0 * (1 + 0.01 * rng.standard_normal(N))
    surface = (kind == 0) & (pos[:, 1] > depth - 2 * scene.values["l0"])
    return {"pos": pos, "vel": vel, "p": p, "n": n, "kind": kind, "surface": surface, "t": 0.25}


def write_meshio(path: Path, s: dict, compression: str | None) -> None:
    import meshio

    N = len(s["pos"])
    points = np.zeros((N, 3))
    points[:, :2] = s["pos"]
    vel3 = np.zeros((N, 3))
    vel3[:, :2] = s["vel"]
    mesh = meshio.Mesh(points, [("vertex", np.arange(N, dtype=np.int64).reshape(-1, 1))],
                       point_data={"pressure": np.asarray(s["p"], float), "velocity": vel3,
                                   "number_density": np.asarray(s["n"], float), "kind": s["kind"].astype(np.int8),
                                   "surface": s["surface"].astype(np.uint8)},
                       field_data={"TimeValue": np.array([float(s["t"])])})
    with atomic_path(path) as tmp:  # the hand-written writer's atomic write, kept
        meshio.write(tmp, mesh, file_format="vtu", binary=True, compression=compression)


def write_hand(path: Path, s: dict) -> None:
    write_vtu(path, s["pos"], s["vel"], s["p"], s["n"], s["kind"], s["surface"], t=s["t"])


def write_hand_no_fsync(path: Path, s: dict) -> None:
    """The hand-written writer with meshio's row's atomic write (``atomic_path``: a rename, no
    fsync), so the two rows differ only in the writer."""
    import tmps.outputs.vtk as vtk_mod

    def no_fsync(p, data):
        with atomic_path(p) as tmp:
            tmp.write_bytes(data)

    keep = vtk_mod.atomic_write_bytes
    vtk_mod.atomic_write_bytes = no_fsync
    try:
        write_hand(path, s)
    finally:
        vtk_mod.atomic_write_bytes = keep


def check(path: Path, s: dict) -> str:
    """What meshio's reader (and tmps's) read back: 'same' where every field is the written one."""
    import meshio

    m = meshio.read(path)
    ok = (np.array_equal(m.points[:, :2], s["pos"]) and np.array_equal(m.point_data["pressure"], s["p"])
          and np.array_equal(m.point_data["velocity"][:, :2], s["vel"])
          and np.array_equal(m.point_data["kind"], s["kind"])
          and np.array_equal(m.point_data["surface"].astype(bool), s["surface"])
          and m.cells[0].type == "vertex" and len(m.cells[0].data) == len(s["pos"]))
    out = f"meshio: {'same' if ok else 'DIFFERS'}"
    try:
        r = read_vtu(path)
        same = np.array_equal(r["pressure"], s["p"]) and np.array_equal(r["kind"], s["kind"])
        out += f"; tmps read_vtu: {'same' if same else 'DIFFERS'}"
    except Exception as e:  # noqa: BLE001  (the hand-written reader reads only its own layout)
        out += f"; tmps read_vtu: cannot ({type(e).__name__})"
    try:
        import vtk  # noqa: F401  (ParaView's reader, where installed)

        rd = vtk.vtkXMLUnstructuredGridReader()
        rd.SetFileName(str(path))
        rd.Update()
        out += f"; vtkXMLUnstructuredGridReader: {rd.GetOutput().GetNumberOfPoints()} points"
    except ImportError:
        pass
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--out", default="renders/vtu_meshio")
    args = ap.parse_args(argv)
    import meshio

    s = snapshot(args.preset)
    out = Path(args.out)
    writers = [("tmps/outputs/vtk.py (binary base64, uncompressed)", "hand.vtu", lambda p: write_hand(p, s)),
               ("tmps/outputs/vtk.py, rename without fsync (as the meshio rows)", "hand_nofsync.vtu",
                lambda p: write_hand_no_fsync(p, s)),
               ("meshio binary, uncompressed", "meshio_raw.vtu", lambda p: write_meshio(p, s, None)),
               ("meshio binary, zlib", "meshio_zlib.vtu", lambda p: write_meshio(p, s, "zlib"))]
    print(f"{len(s['pos'])} particles (pipe_in_tank --preset {args.preset}), meshio {meshio.__version__}, "
          f"numpy {np.__version__}, median of {args.repeat}")
    print("| writer | median (ms) | min (ms) | size (kB) | read back |\n|---|---|---|---|---|")
    for name, fname, write in writers:
        path = out / fname
        write(path)  # once before timing: imports, first allocation
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            write(path)
            times.append(time.perf_counter() - t0)
        print(f"| {name} | {1e3 * statistics.median(times):.1f} | {1e3 * min(times):.1f} | "
              f"{path.stat().st_size / 1e3:.0f} | {check(path, s)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
