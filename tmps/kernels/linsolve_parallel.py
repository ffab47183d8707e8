"""Jacobi-preconditioned CG as parallel kernels, for GPU backends (``cg_path``).

The serial solver (``linsolve.py``) runs the whole iteration in one
serialized kernel: the fastest on two CPU cores, but one thread on a GPU.
Here every vector operation is a parallel loop, and one CG iteration is one
kernel launch (Hestenes and Stiefel 1952, with M = diag(A)):

    q = A d                     parallel over rows (a gather: row i writes q_i)
    alpha = (r.z) / (d.q)
    x += alpha d, r -= alpha q, z = r / D
    beta = (r.z)_new / (r.z)
    d = z + beta d

Reductions in a fixed order.  A float atomic add would make the sums, and
so the run, depend on the thread schedule.  Each dot product is instead
summed in two levels: block b (``BLOCK`` consecutive rows) is summed by one
thread in row order into ``partial[b]``, then one serial loop adds the
partials in block order.  The result depends only on the row order, so
repeated runs agree bit for bit, whatever the thread count or backend.
A Taichi kernel with several top-level loops is one launch whose loops run
one after the other, so a whole iteration, its two reductions included,
costs one launch; the host reads ||r||^2 after each iteration for the stop
test.

The matrix storage is that of ``pressure.py`` (off-diagonals in the
neighbour-list slots, ``a_start``/``a_len``; the diagonal ``diag``).
Rows outside the unknowns are identity rows with b = 0, as in the serial
solver.  Everything is f64.
"""

import taichi as ti

from .launch import kernel

BLOCK = 64  # rows per partial sum


@ti.func
def _row(a_start, a_len, a_col, a_val, diag, v, i):
    """(A v)_i."""
    s = diag[i] * v[i]
    for k in range(a_start[i], a_start[i] + a_len[i]):
        s += a_val[k] * v[a_col[k]]
    return s


@ti.func
def _sum_partials(partial, nb: ti.i32, c: ti.template()):
    """Column c of the block partial sums, added in block order."""
    s = ti.cast(0.0, ti.f64)
    for blk in range(nb):
        s += partial[blk, c]
    return s


@kernel
def start(a_start: ti.template(), a_len: ti.template(), a_col: ti.template(), a_val: ti.template(),
          diag: ti.template(), b: ti.template(), x: ti.template(), r: ti.template(), z: ti.template(),
          d: ti.template(), partial: ti.template(), scal: ti.template()):
    """r = b - A x, z = d = r / D; scal = [||b||^2, ||r||^2, r.z, alpha, beta]."""
    n = b.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    for blk in range(nb):
        sb = ti.cast(0.0, ti.f64)
        sr = ti.cast(0.0, ti.f64)
        sz = ti.cast(0.0, ti.f64)
        for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
            ri = b[i] - _row(a_start, a_len, a_col, a_val, diag, x, i)
            r[i] = ri
            z[i] = ri / diag[i]
            d[i] = z[i]
            sb += b[i] * b[i]
            sr += ri * ri
            sz += ri * z[i]
        partial[blk, 0] = sb
        partial[blk, 1] = sr
        partial[blk, 2] = sz
    for _ in range(1):
        for c in ti.static(range(3)):
            scal[c] = _sum_partials(partial, nb, c)


@kernel
def iterate(a_start: ti.template(), a_len: ti.template(), a_col: ti.template(), a_val: ti.template(),
            diag: ti.template(), x: ti.template(), r: ti.template(), z: ti.template(), d: ti.template(),
            q: ti.template(), partial: ti.template(), scal: ti.template()) -> ti.f64:
    """One CG iteration (module docstring); returns ||r||^2, or -1 on breakdown (d.q <= 0,
    nothing changed)."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    for blk in range(nb):  # q = A d, partial d.q
        s = ti.cast(0.0, ti.f64)
        for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
            qi = _row(a_start, a_len, a_col, a_val, diag, d, i)
            q[i] = qi
            s += d[i] * qi
        partial[blk, 0] = s
    for _ in range(1):  # alpha (scal[3] = 0 flags a breakdown)
        dq = ti.cast(0.0, ti.f64)
        for blk in range(nb):
            dq += partial[blk, 0]
        scal[3] = scal[2] / dq if dq > 0.0 else 0.0
    for blk in range(nb):  # x, r, z; partial ||r||^2 and r.z
        alpha = scal[3]
        sr = ti.cast(0.0, ti.f64)
        sz = ti.cast(0.0, ti.f64)
        if alpha != 0.0:
            for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
                x[i] += alpha * d[i]
                r[i] -= alpha * q[i]
                z[i] = r[i] / diag[i]
                sr += r[i] * r[i]
                sz += r[i] * z[i]
        partial[blk, 1] = sr
        partial[blk, 2] = sz
    for _ in range(1):  # beta
        if scal[3] != 0.0:
            rr = ti.cast(0.0, ti.f64)
            rz = ti.cast(0.0, ti.f64)
            for blk in range(nb):
                rr += partial[blk, 1]
                rz += partial[blk, 2]
            scal[4] = rz / scal[2]
            scal[1] = rr
            scal[2] = rz
    for i in range(n):  # d = z + beta d
        if scal[3] != 0.0:
            d[i] = z[i] + scal[4] * d[i]
    return scal[1] if scal[3] != 0.0 else -1.0


@kernel
def true_residual(a_start: ti.template(), a_len: ti.template(), a_col: ti.template(), a_val: ti.template(),
                  diag: ti.template(), b: ti.template(), x: ti.template(), partial: ti.template()) -> ti.f64:
    """||b - A x||^2, summed in the fixed block order."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    for blk in range(nb):
        s = ti.cast(0.0, ti.f64)
        for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
            e = b[i] - _row(a_start, a_len, a_col, a_val, diag, x, i)
            s += e * e
        partial[blk, 0] = s
    out = ti.cast(0.0, ti.f64)
    for _ in range(1):
        out = _sum_partials(partial, nb, 0)
    return out


def solve(A, b, x, r, z, d, q, partial, scal, tol: float, max_iter: int):
    """Solve A x = b from the initial x; returns (iterations, true relative residual, ||b||,
    initial relative residual), as the serial solvers' ``info``.  ``A`` is
    (a_start, a_len, a_col, a_val, diag); ``partial`` is an f64 field of shape
    (ceil(n / BLOCK), 3), ``scal`` an f64 field of 5."""
    start(*A, b, x, r, z, d, partial, scal)
    s = scal.to_numpy()
    b_norm, rr = float(s[0]) ** 0.5, float(s[1])
    if b_norm == 0.0:
        x.fill(0.0)
        return 0, 0.0, 0.0, 0.0
    res0 = rr**0.5 / b_norm
    it = 0
    while it < max_iter and rr**0.5 > tol * b_norm:
        rr_new = iterate(*A, x, r, z, d, q, partial, scal)
        if rr_new < 0.0:
            break  # breakdown: A not positive definite on this direction
        rr = rr_new
        it += 1
    tr = true_residual(*A, b, x, partial) ** 0.5
    return it, tr / b_norm, b_norm, res0
