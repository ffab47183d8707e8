"""Weight functions and the lattice constants n0 and lambda.

paper    w(r) = 1 - r^2/re^2        for r < re   (paper eq. 1)
classic  w(r) = re/r - 1            for r < re   (Koshizuka and Oka 1996)
wendland w(r) = q^2 (1 - q)^3, q = r/re, for r < re: the pressure gradient's weight only
         (``gradient_weight``).  Its pair factor w / r^2 = (1 - q)^3 / re^2 is bounded, and is
         SPH's gradient of the Wendland C2 kernel, -W'(r) / r = 20 (1 - q)^3 / re^2 for
         W = (1 - q)^4 (1 + 4q) (Wendland 1995), under the MPS normalisation d / n0.  Why: the
         sum gradient carries a pair potential of strength p (``kernels/correction.py``), and
         with the singular pair factors of the other two weights (re/r^3 and 1/r^2 at short
         range) that potential is a stiff elastic lattice whose shear and slip damp slow flows;
         bounded, it is soft (benchmarks/results/scheme/FINDINGS_candidates.md, third pass).

n0 (paper eq. 2) and lambda (paper eq. 5) are taken from an interior particle
of the perfect initial lattice, once per interaction radius, on the host.
"""


from dataclasses import dataclass

import numpy as np
import taichi as ti

from .. import geometry

WEIGHTS = {"paper": 0, "classic": 1, "wendland": 2}


@ti.func
def w(r, re, wk: ti.template()):
    """Weight of a pair at distance r (m) for radius re (m); wk = WEIGHTS[name] (paper eq. 1;
    classic: Koshizuka and Oka 1996).

    The classic weight is computed for every pair and then selected (no branch on the radius):
    once the flow has stirred the lattice, which slots of a row lie beyond re is irregular and a
    branch on it is mispredicted; the paper preset 0.28 s into its run, number density 1.22 ->
    0.91 ms and viscosity 1.16 -> 0.87 ms a step, and the same bits (``benchmarks/same_outputs.py``).
    On the perfect lattice of t = 0 the branch predicts every slot, so a profile of the first
    steps does not show it.  The paper weight keeps its branch: selected, LLVM's fast-math
    rewrites its division and the last bit of some weights changes."""
    out = 0.0
    if ti.static(wk == 0):
        if r > 0.0 and r < re:
            out = 1.0 - (r * r) / (re * re)
    elif ti.static(wk == 2):
        if r > 0.0 and r < re:
            out = (r / re) ** 2 * (1.0 - r / re) ** 3
    else:
        out = ti.select((r > 0.0) & (r < re), re / ti.select(r > 0.0, r, re) - 1.0, 0.0)
    return out


@ti.func
def w_over_r2(r2, re, wk: ti.template()):
    """w(r) / r^2 of a pair at squared distance r2 (m^2), 0 outside (0, re): the factor of the
    MPS gradient and divergence (paper eqs. 4 and 5's neighbours).  One square root and one
    division (classic: (re / r - 1) / r^2 = (re q - 1) q^2, q = 1 / r), where w(sqrt(r2)) / r2
    takes a square root and two divisions.  Computed for every slot and then selected, without a
    branch on the radius (``w``; for both weights the same bits as the branch)."""
    inside = (r2 > 0.0) & (r2 < re * re)
    r2s = ti.select(r2 > 0.0, r2, re * re)  # no division by 0 for the pair i-i
    val = 0.0
    if ti.static(wk == 0):
        val = 1.0 / r2s - 1.0 / (re * re)
    elif ti.static(wk == 2):
        qq = 1.0 - ti.sqrt(r2s) / re
        val = qq * qq * qq / (re * re)
    else:
        q = 1.0 / ti.sqrt(r2s)
        val = (re * q - 1.0) * q * q
    return ti.select(inside, val, 0.0)


def w_host(r: np.ndarray, re: float, weight: str) -> np.ndarray:
    """numpy twin of ``w`` for host-side constants and tests."""
    r = np.asarray(r, dtype=np.float64)
    out = np.zeros_like(r)
    m = (r < re) & (r > 0)
    if weight == "paper":
        out[m] = 1.0 - r[m] ** 2 / re**2
    elif weight == "classic":
        out[m] = re / r[m] - 1.0
    elif weight == "wendland":
        out[m] = (r[m] / re) ** 2 * (1.0 - r[m] / re) ** 3
    else:
        raise ValueError(f"weight {weight!r} is not one of {tuple(WEIGHTS)}")
    return out


@dataclass(frozen=True)
class LatticeConstants:
    """n0 and lambda of one interaction radius on one lattice."""

    re: float  # m
    n0: float  # sum_j w(r_ij) of an interior particle
    lam: float  # lambda = sum r^2 w / sum w  (m^2)


def lattice_constants(lattice: str, l0: float, re_l0: float, weight: str) -> LatticeConstants:
    """n0 and lambda for radius ``re_l0`` (in l0) from the perfect lattice (paper eqs. 2, 5)."""
    re = re_l0 * l0
    span = re + 2 * l0
    pts = geometry.lattice_points(lattice, l0, (-span, -span), (span, span))
    # the lattice point nearest the origin is an interior particle
    c = pts[np.argmin(np.sum(pts**2, axis=1))]
    r = np.linalg.norm(pts - c, axis=1)
    wr = w_host(r, re, weight)
    n0 = float(np.sum(wr))
    lam = float(np.sum(r**2 * wr) / n0)
    return LatticeConstants(re=re, n0=n0, lam=lam)
