"""CG iterations against the SSOR factor omega, with and without the deflation, on one step's system
(a scipy prototype, independent of the Taichi solver).

    python benchmarks/omega_prototype.py SCENE.py [--preset NAME] [--dt S] [--steps N] [--set NAME=VALUE ...]

Steps the scene ``--steps`` times at the fixed ``--dt``, builds the next step's system up to the
solve, and solves it (unknowns only, particle order, from the solver's warm start, to
||b - A x|| <= 1e-6 ||b||) by PCG with M = (D/w + L)(D/w)^-1(D/w + U) at omega 1.0, 1.2, 1.4 and
1.6, each alone and deflated by the solver's coarse space (the non-empty cells of side r_coarse;
the deflated CG of Saad, Yeung, Erhel and Guyomarc'h 2000, the same Krylov space as DEF1).
Prints the iteration counts (benchmarks/results/speed/FINDINGS_fourth_pass.md):

    python benchmarks/omega_prototype.py scenes/pipe_in_tank.py --preset paper --dt 1.4e-4 --steps 30
    python benchmarks/omega_prototype.py scenes/pipe_in_tank.py --set l0=2e-3 --dt 4e-4 --steps 300
"""

from __future__ import annotations

import sys

import numpy as np

import _scene_args

TOL = 1e-6


def system(a):
    """(A, b, x0, positions) over the unknowns, and the coarse cells' side (m) and origin."""
    _, s = _scene_args.solver_at_a_solve(a, "omega_prototype")
    ps = s.pressure
    A, b = ps.scipy()
    u = np.nonzero(ps.unknowns(s.state))[0]
    origin = np.array(s.nl.origin, dtype=float)
    return (A[u][:, u].tocsr(), b[u], ps.p_solve.to_numpy()[u], s.state.pos.to_numpy()[u],
            s.const.r_coarse, origin)


def pcg(A, b, x0, dt, Z=None, AZ=None, Einv=None, max_iter=2000):
    """Iterations of PCG with M = (Dt + L) Dt^-1 (Dt + U), deflated where Z is given."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve_triangular

    lo = (sp.tril(A, -1) + sp.diags(dt)).tocsr()
    up = (sp.triu(A, 1) + sp.diags(dt)).tocsr()

    def minv(r):
        return spsolve_triangular(up, dt * spsolve_triangular(lo, r, lower=True), lower=False)

    def project(z):
        return z - Z @ Einv(AZ.T @ z) if Z is not None else z

    x = x0.copy()
    if Z is not None:  # the start with Z^T r0 = 0
        x = x + Z @ Einv(Z.T @ (b - A @ x))
    r = b - A @ x
    bn = np.linalg.norm(b)
    z = minv(r)
    p = project(z)
    rz, it = r @ z, 0
    while np.linalg.norm(r) > TOL * bn and it < max_iter:
        q = A @ p
        alpha = rz / (p @ q)
        x += alpha * p
        r -= alpha * q
        it += 1
        z = minv(r)
        rz, rz_old = r @ z, rz
        p = project(z) + (rz / rz_old) * p
    return it


def main(argv=None) -> int:
    import scipy.linalg as sl
    import scipy.sparse as sp

    a = _scene_args.parser(__doc__, 30, "steps before the system is taken").parse_args(argv)
    A, b, x0, pos, h, origin = system(a)
    n = A.shape[0]
    cells = np.floor((pos - origin) / h).astype(np.int64)
    _, agg = np.unique(cells[:, 0] * (1 << 32) + cells[:, 1], return_inverse=True)
    Z = sp.csr_matrix((np.ones(n), (np.arange(n), agg.ravel())), shape=(n, int(agg.max()) + 1))
    AZ = (A @ Z).tocsr()
    E = sl.cho_factor((Z.T @ AZ).toarray())
    D = A.diagonal()
    print(f"{n} unknowns, {Z.shape[1]} coarse cells, step {a.steps + 1} at dt = {a.dt:g} s; "
          f"CG iterations to {TOL:g} from the warm start")
    print("| omega | deflated | SSOR alone |\n|---|---|---|")
    for w in (1.0, 1.2, 1.4, 1.6):
        d = pcg(A, b, x0, D / w, Z, AZ, lambda v: sl.cho_solve(E, v))
        print(f"| {w} | {d} | {pcg(A, b, x0, D / w)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
