"""Preconditioned conjugate gradient for the pressure equation, in f64.

A is symmetric positive (semi-)definite, stored as off-diagonals in the
neighbour-list slots plus a diagonal (see pressure.py).  The whole iteration runs in ONE serialized
kernel: on 2-core CPUs a parallel kernel launch was measured at about 0.1 ms
(Taichi 1.7.4, 2 threads), more than a CG iteration's arithmetic at small N,
and a whole CG loop as one serialized kernel was the fastest solver measured;
serial dot products are also deterministic.

Preconditioners
    jacobi  ``pcg_jacobi``: M = D = diag(A) (baseline).
    ssor    ``pcg_ssor``: M = (D/w + L) (D/w)^-1 (D/w + U), symmetric SOR with
            relaxation w = ``omega`` in particle order, applied with
            Eisenstat's trick (Eisenstat 1981, SIAM J. Sci. Stat. Comput. 2, 1;
            Saad, Iterative Methods for Sparse Linear Systems, 9.2.2): CG runs
            on A^ = (D/w + L)^-1 A (D/w + U)^-1, whose product costs one
            backward and one forward sweep over half the entries each, i.e.
            about one matrix-vector product per iteration.
Every scalar and vector here is f64, whatever the particle-state precision
(accumulators start from an f64 zero: a bare 0.0 would take the default
float type, f32 under precision=f32).
Convergence: the target is ||b - A x|| <= tol ||b||.  The Jacobi solver stops
when its recursive residual meets it.  The SSOR solvers iterate on the
transformed residual r^ = (D/w + L)^-1 r and stop when it has shrunk by the
factor the true one needs, ||r^|| <= ||r^_0|| tol ||b|| / ||r_0|| (``ssor_goal``),
then check the true residual and, where it misses ``tol``, go on with a tighter
goal.  All of them compute the true residual at the end and report it.
"""

import taichi as ti

from .launch import kernel


@kernel
def solve_info(info: ti.template()) -> (ti.f64, ti.f64, ti.f64, ti.f64, ti.f64, ti.f64):
    """The six figures a solve leaves in ``info``, as returned values: one host read of about 8 us,
    where ``info.to_numpy()`` costs about 55 us (Taichi 1.7, one core)."""
    return info[0], info[1], info[2], info[3], info[4], info[5]


@ti.func
def matvec(a_start, a_len, a_col, a_val, diag, v, out, n: ti.i32):
    """out = A v, row i's off-diagonals in a_col/a_val[a_start[i] : a_start[i] + a_len[i]]."""
    for i in range(n):
        s = diag[i] * v[i]
        for k in range(a_start[i], a_start[i] + a_len[i]):
            s += a_val[k] * v[a_col[k]]
        out[i] = s


@ti.func
def norm(v, n: ti.i32):
    """||v|| (serial sum, deterministic)."""
    s = ti.cast(0.0, ti.f64)
    for i in range(n):
        s += v[i] * v[i]
    return ti.sqrt(s)


@ti.func
def residual_norm(a_start, a_len, a_col, a_val, diag, b, x, q, n: ti.i32):
    """||b - A x||, with q = A x as scratch."""
    matvec(a_start, a_len, a_col, a_val, diag, x, q, n)
    s = ti.cast(0.0, ti.f64)
    for i in range(n):
        e = b[i] - q[i]
        s += e * e
    return ti.sqrt(s)


@ti.func
def ssor_goal(rh0, r0, b_norm, tol, tighten):
    """The transformed residual's stopping value: ||r^_0|| shrunk by the factor the true residual
    needs, tol ||b|| / ||r_0||, times ``tighten`` (1, then smaller after a miss).  The ratio of the
    two residuals drifts little over a solve: in 60 deflated solves of the paper preset (dt = 1.4e-4 s)
    the first goal met tol in 59, where the earlier ||r^|| <= tol ||(D/w + L)^-1 b|| met it in 46 (the
    others took a second pass, about 2.5 ms of fixed cost each), for 8.75 against 8.65 iterations."""
    out = ti.cast(0.0, ti.f64)
    if r0 > 0.0:
        out = tighten * rh0 * tol * b_norm / r0
    return out


@ti.func
def cg_update(x, r, z, d, q, diag, jacobi: ti.template(), inv_omega, rz, n: ti.i32):
    """One CG update once q = A d is known (Hestenes and Stiefel 1952):
    alpha = rz / (d.q), x += alpha d, r -= alpha q, z = M^-1 r (Jacobi: r / D;
    the SSOR-transformed system: r D / w), d = z + beta d.
    Returns (||r||^2, r.z, ok); ok = 0 on breakdown (d.q <= 0) with nothing changed."""
    dq = ti.cast(0.0, ti.f64)
    for i in range(n):
        dq += d[i] * q[i]
    rr = ti.cast(0.0, ti.f64)
    rz_new = rz
    ok = 0
    if dq > 0.0:
        ok = 1
        alpha = rz / dq
        rz_new = ti.cast(0.0, ti.f64)
        for i in range(n):
            x[i] += alpha * d[i]
            r[i] -= alpha * q[i]
            rr += r[i] * r[i]
            if ti.static(jacobi):
                z[i] = r[i] / diag[i]
            else:
                z[i] = diag[i] * inv_omega * r[i]
            rz_new += r[i] * z[i]
        beta = rz_new / rz
        for i in range(n):
            d[i] = z[i] + beta * d[i]
    return rr, rz_new, ok


@kernel
def pcg_jacobi(a_start: ti.template(), a_len: ti.template(), a_col: ti.template(), a_val: ti.template(),
               diag: ti.template(), b: ti.template(), x: ti.template(), r: ti.template(), z: ti.template(),
               d: ti.template(), q: ti.template(), tol: ti.f64, max_iter: ti.i32, info: ti.template()):
    """Jacobi-preconditioned CG: solve A x = b from the initial x.

    info = [iterations, true relative residual, ||b||, initial relative residual]."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        n = b.shape[0]
        b_norm = norm(b, n)
        matvec(a_start, a_len, a_col, a_val, diag, x, q, n)
        rz = ti.cast(0.0, ti.f64)
        rr = ti.cast(0.0, ti.f64)
        for i in range(n):
            r[i] = b[i] - q[i]
            rr += r[i] * r[i]
        for i in range(n):
            z[i] = r[i] / diag[i]
            d[i] = z[i]
            rz += r[i] * z[i]
        info[3] = ti.sqrt(rr) / b_norm if b_norm > 0.0 else 0.0
        it = 0
        if b_norm == 0.0:
            for i in range(n):
                x[i] = 0.0
            rr = ti.cast(0.0, ti.f64)
        while it < max_iter and ti.sqrt(rr) > tol * b_norm:
            matvec(a_start, a_len, a_col, a_val, diag, d, q, n)
            rr_new, rz_new, ok = cg_update(x, r, z, d, q, diag, True, 1.0, rz, n)
            if ok == 0:
                break  # breakdown: A not positive definite on this direction
            rr, rz = rr_new, rz_new
            it += 1
        # true residual
        tr = residual_norm(a_start, a_len, a_col, a_val, diag, b, x, q, n)
        info[0] = ti.cast(it, ti.f64)
        info[1] = tr / b_norm if b_norm > 0.0 else 0.0
        info[2] = b_norm


@ti.func
def upper_solve(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, v, t, n: ti.i32):
    """t = (D/w + U)^-1 v (backward sweep over the entries with j > i)."""
    for m in range(n):
        i = n - 1 - m
        s = v[i]
        for k in range(a_start[i] + a_lo[i], a_start[i] + a_len[i]):
            s -= a_val[k] * t[a_col[k]]
        t[i] = s / (diag[i] * inv_omega)


@ti.func
def lower_solve(a_start, a_lo, a_col, a_val, diag, inv_omega, v, t, n: ti.i32):
    """t = (D/w + L)^-1 v (forward sweep over the entries with j < i); v may be t itself (in place)."""
    for i in range(n):
        s = v[i]
        for k in range(a_start[i], a_start[i] + a_lo[i]):
            s -= a_val[k] * t[a_col[k]]
        t[i] = s / (diag[i] * inv_omega)


@ti.func
def eisenstat_product(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, v, t, q, n: ti.i32):
    """q = A^ v = t + (D/w + L)^-1 (v + (D - 2 D/w) t),  t = (D/w + U)^-1 v."""
    upper_solve(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, v, t, n)
    for i in range(n):  # q holds the forward sweep's right-hand side, then its solution
        q[i] = v[i] + diag[i] * (1.0 - 2.0 * inv_omega) * t[i]
    lower_solve(a_start, a_lo, a_col, a_val, diag, inv_omega, q, q, n)
    for i in range(n):
        q[i] += t[i]


@kernel
def pcg_ssor(a_start: ti.template(), a_lo: ti.template(), a_len: ti.template(), a_col: ti.template(),
             a_val: ti.template(), diag: ti.template(), b: ti.template(), x: ti.template(), xh: ti.template(),
             r: ti.template(), z: ti.template(), d: ti.template(), q: ti.template(), t: ti.template(),
             tol: ti.f64, max_iter: ti.i32, omega: ti.f64, info: ti.template()):
    """SSOR-preconditioned CG (Eisenstat's trick): solve A x = b from the initial x.

    info = [iterations, true relative residual, ||b||, initial relative residual]."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        n = b.shape[0]
        inv_omega = 1.0 / omega
        b_norm = norm(b, n)
        # initial true residual, for the report
        r0 = residual_norm(a_start, a_len, a_col, a_val, diag, b, x, q, n)
        info[3] = r0 / b_norm if b_norm > 0.0 else 0.0
        # xh = (D/w + U) x ;  r = (D/w + L)^-1 b - A^ xh
        for i in range(n):
            s = diag[i] * inv_omega * x[i]
            for k in range(a_start[i] + a_lo[i], a_start[i] + a_len[i]):
                s += a_val[k] * x[a_col[k]]
            xh[i] = s
        lower_solve(a_start, a_lo, a_col, a_val, diag, inv_omega, b, r, n)
        eisenstat_product(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, xh, t, q, n)
        rr = ti.cast(0.0, ti.f64)
        rz = ti.cast(0.0, ti.f64)
        for i in range(n):
            r[i] -= q[i]
            z[i] = diag[i] * inv_omega * r[i]
            d[i] = z[i]
            rr += r[i] * r[i]
            rz += r[i] * z[i]
        it = 0
        rh0 = ti.sqrt(rr)
        tighten = ti.cast(1.0, ti.f64)  # on the goal, until the true residual meets tol
        true_rel = ti.cast(0.0, ti.f64)
        while True:
            goal = ssor_goal(rh0, r0, b_norm, tol, tighten)
            while it < max_iter and ti.sqrt(rr) > goal and b_norm > 0.0:
                eisenstat_product(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, d, t, q, n)
                rr_new, rz_new, ok = cg_update(xh, r, z, d, q, diag, False, inv_omega, rz, n)
                if ok == 0:
                    break  # breakdown: A not positive definite on this direction
                rr, rz = rr_new, rz_new
                it += 1
            # back to x = (D/w + U)^-1 xh and its true residual
            upper_solve(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, xh, x, n)
            if b_norm == 0.0:
                for i in range(n):
                    x[i] = 0.0
            tr = residual_norm(a_start, a_len, a_col, a_val, diag, b, x, q, n)
            true_rel = tr / b_norm if b_norm > 0.0 else 0.0
            if true_rel <= tol or it >= max_iter or b_norm == 0.0 or ti.sqrt(rr) == 0.0:
                break
            tighten *= ti.max(0.05, 0.5 * tol / true_rel)
        info[0] = ti.cast(it, ti.f64)
        info[1] = true_rel
        info[2] = b_norm
