"""What a kernel launch costs from Python: Taichi's own call against the cached launch of
``tmps.kernels.launch``, on one core.

    python benchmarks/launch_overhead.py [--calls N]

Times ``--calls`` launches (default 5000) of four small kernels (a serialized loop of one
iteration, a parallel one, a kernel of 10 arguments and one of 20, eight and sixteen of them
fields) through ``Kernel.plain`` (Taichi's path) and through the cached call, and a six-value
return against ``to_numpy`` of a six-entry field.  Prints microseconds a call.  A step of a
scene makes about 28 launches; the kernels here do almost no work, so the figures are the
launch alone.
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import taichi as ti  # noqa: E402

from tmps import backend  # noqa: E402
from tmps.kernels.launch import kernel  # noqa: E402


@kernel
def serial_one(a: ti.template()):
    ti.loop_config(serialize=True)
    for i in range(1):
        a[i] = 1.0


@kernel
def parallel_one(a: ti.template()):
    for i in range(1):
        a[i] = 1.0


@kernel
def ten_args(a: ti.template(), b: ti.template(), c: ti.template(), d: ti.template(), e: ti.template(),
             f: ti.template(), g: ti.template(), h: ti.template(), x: float, y: float):
    for i in range(1):
        a[i] = b[i] + c[i] + d[i] + e[i] + f[i] + g[i] + h[i] + x + y


@kernel
def twenty_args(a: ti.template(), b: ti.template(), c: ti.template(), d: ti.template(), e: ti.template(),
                f: ti.template(), g: ti.template(), h: ti.template(), x: float, y: float,
                a2: ti.template(), b2: ti.template(), c2: ti.template(), d2: ti.template(), e2: ti.template(),
                f2: ti.template(), g2: ti.template(), h2: ti.template(), x2: float, y2: ti.i32):
    for i in range(1):
        a[i] = b[i] + c[i] + d[i] + e[i] + f[i] + g[i] + h[i] + x + y
        a2[i] = b2[i] + c2[i] + d2[i] + e2[i] + f2[i] + g2[i] + h2[i] + x2 + y2


@kernel
def six_values(v: ti.template()) -> (ti.f64, ti.f64, ti.f64, ti.f64, ti.f64, ti.f64):
    return v[0], v[1], v[2], v[3], v[4], v[5]


def per_call_us(fn, args, n: int) -> float:
    fn(*args)
    ti.sync()
    t0 = time.perf_counter()
    for _ in range(n):
        fn(*args)
    ti.sync()
    return (time.perf_counter() - t0) / n * 1e6


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--calls", type=int, default=5000)
    a = p.parse_args(argv)
    backend.init(arch="cpu", precision="f64", threads=1)  # one thread, pinned to one core
    fs = [ti.field(ti.f64, 8) for _ in range(16)]
    cases = [("serialized loop, 1 field", serial_one, (fs[0],)),
             ("parallel loop, 1 field", parallel_one, (fs[0],)),
             ("10 arguments (8 fields)", ten_args, (*fs[:8], 1.0, 2.0)),
             ("20 arguments (16 fields)", twenty_args, (*fs[:8], 1.0, 2.0, *fs[8:16], 3.0, 4))]
    print(f"{a.calls} calls each, microseconds a call")
    print("| kernel | Taichi's call | cached launch |")
    print("|---|---|---|")
    for name, k, args in cases:
        print(f"| {name} | {per_call_us(k.plain, args, a.calls):.1f} | {per_call_us(k, args, a.calls):.1f} |")
    v = fs[0]
    print(f"| six values to the host: to_numpy / returned | {per_call_us(v.to_numpy, (), a.calls):.1f} | "
          f"{per_call_us(six_values, (v,), a.calls):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
