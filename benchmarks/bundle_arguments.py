"""Does a @ti.data_oriented bundle of fields as one ti.template() argument cost anything?
divergence_and_matrix (22 arguments) vs the same body reading a bundle; hydrostatic at l0 = 2 mm."""
import sys, time, statistics
import numpy as np
import taichi as ti
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))
from tmps.scene import load_scene
from tmps.stepper import Solver
from tmps.kernels import pressure as P
from tmps.kernels.launch import kernel
from tmps.kernels.pressure import is_unknown, divergence_pair, matrix_pair, close_row, FREE_SURFACES
from tmps.kernels.weight import w_over_r2
from tmps.kinds import FLUID, WALL

@ti.data_oriented
class Bundle:
    def __init__(self, s, nl, ps):
        self.pos, self.vel, self.kind, self.surface, self.start, self.nbr = s.pos, s.vel, s.kind, s.surface, nl.start, nl.nbr
        self.div, self.pair_f, self.spp_w, self.a_lo, self.a_len = s.div, ps.pair_f, ps.spp_w, ps.a_lo, ps.a_len
        self.a_col, self.a_val, self.diag = ps.a_col, ps.a_val, ps.diag

@kernel
def dam_bundle(f: ti.template(), re: float, wk: ti.template(), c_div: float, c_lap: ti.f64, diag_extra: ti.f64,
               fs: ti.template(), wall: ti.template(), n0: float):
    pos, vel, kind, surface = ti.static(f.pos, f.vel, f.kind, f.surface)
    start, nbr, div, pair_f, spp_w = ti.static(f.start, f.nbr, f.div, f.pair_f, f.spp_w)
    a_lo, a_len, a_col, a_val, diag = ti.static(f.a_lo, f.a_len, f.a_col, f.a_val, f.diag)
    for i in pos:
        lo = start[i]
        hi = start[i + 1]
        unknown = is_unknown(kind, surface, i, fs, wall)
        d = diag_extra
        n_all = 0.0
        s = 0.0
        if kind[i] == FLUID or kind[i] == WALL:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r2 = x_ij.dot(x_ij)
                fw = w_over_r2(r2, re, wk)
                pair_f[k] = fw
                s += divergence_pair(vel, kind, i, j, x_ij, fw, wall)
                if unknown:
                    w_ij = fw * r2
                    if ti.static(fs == FREE_SURFACES["spp"]):
                        n_all += w_ij
                    d, lo, hi = matrix_pair(kind, surface, i, j, r2, w_ij, re, c_lap, fs, wall, d, lo, hi, a_col,
                                            a_val)
        div[i] = c_div * s
        close_row(i, unknown, d, n_all, c_lap, n0, fs, start, lo, hi, spp_w, a_lo, a_len, a_col, a_val, diag)

scene = load_scene(str(__import__("pathlib").Path(__file__).resolve().parents[1] / "scenes" / "hydrostatic.py"), overrides={"l0": 0.002, "threads": 2})
solver = Solver(scene); solver.initialise()
dt = 1e-4
for _ in range(3):
    solver.step(dt)
s, nl, ps, c = solver.state, solver.nl, solver.pressure, solver.const
assert ps.keeps_pairs
b = Bundle(s, nl, ps)
args = (c.r_lap, solver.wk, c.c_div, c.c_lap, c.diagonal_extra(dt), ps.fs, ps.wall, c.n0_lap)
def plain():
    P.divergence_and_matrix(s.pos, s.vel, s.kind, s.surface, nl.start, nl.nbr, c.r_lap, solver.wk, c.c_div, c.c_lap,
                            c.diagonal_extra(dt), ps.fs, ps.wall, c.n0_lap, s.div, ps.pair_f, ps.spp_w, ps.a_lo,
                            ps.a_len, ps.a_col, ps.a_val, ps.diag)
def bundled():
    dam_bundle(b, *args)
outs = {}
for name, fn in (("plain", plain), ("bundle", bundled)):
    fn(); ti.sync()
    outs[name] = [x.to_numpy() for x in (s.div, ps.pair_f, ps.a_val, ps.a_col, ps.diag, ps.a_len)]
same = all(np.array_equal(a, b_) for a, b_ in zip(outs["plain"], outs["bundle"]))
print("particles", s.count, "identical outputs:", same)
res = {"plain": [], "bundle": []}
for rep in range(15):
    for name, fn in (("plain", plain), ("bundle", bundled)):
        ti.sync(); t0 = time.perf_counter()
        for _ in range(200):
            fn()
        ti.sync(); res[name].append((time.perf_counter() - t0) / 200 * 1e6)
for name, v in res.items():
    print(f"{name}: median {statistics.median(v):.1f} us per call (min {min(v):.1f}, max {max(v):.1f}) over 15 x 200 calls")
