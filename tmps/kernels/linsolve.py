"""Preconditioned conjugate gradient for the pressure equation, in f64.

A is symmetric positive (semi-)definite, stored as off-diagonals in the
neighbour-list slots plus a diagonal (see pressure.py).  The whole iteration runs in ONE serialized
kernel: on these 2-core CPUs a kernel launch costs about 0.1 ms, more than a
CG iteration's arithmetic at small N (TAICHI.md), and serial dot products are
deterministic.

Preconditioners
    jacobi  M = diag(A)                                (baseline)
Convergence test: ||r_k|| <= tol ||b|| on the recursive residual; the true
residual ||b - A x|| / ||b|| is then computed and reported.
"""

import taichi as ti


@ti.func
def matvec(a_start, a_len, a_col, a_val, diag, v, out, n: ti.i32):
    """out = A v, row i's off-diagonals in a_col/a_val[a_start[i] : a_start[i] + a_len[i]]."""
    for i in range(n):
        s = diag[i] * v[i]
        for k in range(a_start[i], a_start[i] + a_len[i]):
            s += a_val[k] * v[a_col[k]]
        out[i] = s


@ti.kernel
def pcg_jacobi(a_start: ti.template(), a_len: ti.template(), a_col: ti.template(), a_val: ti.template(),
               diag: ti.template(),
               b: ti.template(), x: ti.template(), r: ti.template(), z: ti.template(), d: ti.template(),
               q: ti.template(), tol: ti.f64, max_iter: ti.i32, info: ti.template()):
    """Solve A x = b from the initial x; info = [iterations, true relative residual, ||b||]."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        n = b.shape[0]
        bb = 0.0
        for i in range(n):
            bb += b[i] * b[i]
        b_norm = ti.sqrt(bb)
        matvec(a_start, a_len, a_col, a_val, diag, x, q, n)
        rz = 0.0
        rr = 0.0
        for i in range(n):
            r[i] = b[i] - q[i]
            z[i] = r[i] / diag[i]
            d[i] = z[i]
            rz += r[i] * z[i]
            rr += r[i] * r[i]
        it = 0
        if b_norm == 0.0:
            for i in range(n):
                x[i] = 0.0
            rr = 0.0
        while it < max_iter and ti.sqrt(rr) > tol * b_norm:
            matvec(a_start, a_len, a_col, a_val, diag, d, q, n)
            dq = 0.0
            for i in range(n):
                dq += d[i] * q[i]
            if dq <= 0.0:
                break  # breakdown: A not positive definite on this direction
            alpha = rz / dq
            rr = 0.0
            rz_new = 0.0
            for i in range(n):
                x[i] += alpha * d[i]
                r[i] -= alpha * q[i]
                z[i] = r[i] / diag[i]
                rr += r[i] * r[i]
                rz_new += r[i] * z[i]
            beta = rz_new / rz
            rz = rz_new
            for i in range(n):
                d[i] = z[i] + beta * d[i]
            it += 1
        # true residual
        matvec(a_start, a_len, a_col, a_val, diag, x, q, n)
        tr = 0.0
        for i in range(n):
            e = b[i] - q[i]
            tr += e * e
        info[0] = ti.cast(it, ti.f64)
        info[1] = ti.sqrt(tr) / b_norm if b_norm > 0.0 else 0.0
        info[2] = b_norm
