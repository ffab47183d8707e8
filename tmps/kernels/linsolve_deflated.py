"""Deflated SSOR-preconditioned CG: the CG of ``linsolve.pcg_ssor`` with a coarse space of
cell aggregates removed from its spectrum (``deflation``).

Why: SSOR-CG's iteration count grows with the system's size (like sqrt(N) for a Poisson
equation) because SSOR only smooths short wavelengths; the long, slow ones are what a
coarse space carries.  On one step's matrix of the paper preset (17,874 unknowns,
dt = 1.4e-4 s) SSOR-CG takes 63 iterations from zero and the deflated one 11-14.

The coarse space.  The unknowns are grouped by the square cell (side H >= r_lap) their
particle lies in; Z is the n x m indicator matrix of the m non-empty cells (Z_iI = 1 if
particle i is in cell I).  Because H >= r_lap, a row of A couples at most a 3 x 3 block of
cells, so A Z has at most 9 entries per row (``MAX_SLOTS``) and the coarse matrix
E = Z^T A Z, numbered row by row along the grid's shorter side, is banded with
half-bandwidth at most the shorter side's cell count + 1; it is factored by a banded
Cholesky (E is symmetric positive definite because A is and every aggregate is
non-empty).

The deflation (DEF1 of Tang, Nabben, Vuik and Erlangga 2009, J. Sci. Comput. 39, 340;
Vuik, Segal and Meijerink 1999, J. Comput. Phys. 152, 385), applied to the system CG
already solves with Eisenstat's trick (``linsolve``): A^ = Lw^-1 A Uw^-1, Lw = D/w + L,
Uw = D/w + U = Lw^T.  Its deflation space is Z^ = Uw Z, for which

    Z^T A^ Z^ = Z^T A Z = E,    A^ Z^ = Lw^-1 (A Z),    Z^^T A^ v = (A Z)^T Uw^-1 v,

so the projected product P^ A^ d = A^ d - Lw^-1 (A Z) E^-1 (A Z)^T t, t = Uw^-1 d, folds into
the Eisenstat product's own forward sweep (its right-hand side loses (A Z) e): one
deflated iteration costs one SSOR iteration plus about 2 (4-9) n multiply-adds and two banded
triangular solves.  The restriction (A Z)^T t is summed in the backward sweep as t is made
(``upper_solve_restrict``) and A Z e is formed in the forward sweep (``lower_solve_prolong``).
CG runs on the correction from the warm start x0; at the end

    x = x0 + y + Z E^-1 Z^T (r0 - A y),    y = Uw^-1 x~,    r0 = b - A x0,

and the true residual is checked as in ``pcg_ssor`` (restarted with a tighter goal if
it misses ``tol``).  If the coarse space cannot be built (a row touching more than 9
cells, a band wider than the storage, a pivot below 1e-10 of E's diagonal) the solve runs without it,
as the plain SSOR CG with that solver's relaxation factor (``omega_plain``), and says so in info[4]
(the run warns: ``tmps.health``).
"""

import taichi as ti

from .linsolve import cg_update, lower_solve, matvec, norm, ssor_goal
from .pressure import is_unknown
from .launch import kernel

MAX_SLOTS = 9  # coarse cells one row of A Z can touch when H >= r_lap: a 3 x 3 block
CODE_BITS = 16  # a cell code packs (slow << 16) | fast: a neighbour's offset decodes with shifts
FAST_MASK = (1 << CODE_BITS) - 1
HALF_CODE = 1 << (CODE_BITS - 1)
PIVOT_MIN = 1.0e-10  # smallest Cholesky pivot accepted, relative to E's own diagonal entry
MAX_PASSES = 20  # restarts with a tighter goal before the solve gives up on tol
# the phases of the solve's one loop: a pass's start, a CG iteration, the pass's end, its true residual
PHASE_START, PHASE_ITERATE, PHASE_END, PHASE_CHECK = range(4)


@kernel
def coarse_cells(pos: ti.template(), kind: ti.template(), surface: ti.template(), fs: ti.template(),
                 wall: ti.template(), origin: ti.math.vec2, inv_h: float, ncx: ti.i32, ncy: ti.i32,
                 x_fastest: ti.i32, cell: ti.template()):
    """cell[i] = the grid cell of unknown i as the code (slow << 16) | fast of its coordinates along
    the grid's longer (slow) and shorter (fast) side (``x_fastest``: x is the shorter one), clamped
    to the grid; -1 for rows that are not unknowns."""
    for i in cell:
        c = -1
        if is_unknown(kind, surface, i, fs, wall):
            cx = ti.math.clamp(ti.cast(ti.floor((pos[i][0] - origin[0]) * inv_h), ti.i32), 0, ncx - 1)
            cy = ti.math.clamp(ti.cast(ti.floor((pos[i][1] - origin[1]) * inv_h), ti.i32), 0, ncy - 1)
            c = (cy << CODE_BITS) | cx if x_fastest != 0 else (cx << CODE_BITS) | cy
        cell[i] = c


@ti.func
def coarse_setup(a_start, a_len, a_col, a_val, diag, cell, cell_map, agg, az_n, az_col, az_val, eb,
                 nf: ti.i32, n: ti.i32):
    """Number the non-empty cells (agg), build A Z (az_*, at most MAX_SLOTS per row; nf = the cell count
    along the grid's shorter side, the fastest of the numbering), E = Z^T A Z in
    lower band storage eb[I, k] = E[I, I - k] and factor it in place (banded Cholesky).
    Returns (m, bw, ok); ok = 0 if the coarse space cannot be used (module docstring)."""
    for c in range(cell_map.shape[0]):
        cell_map[c] = -1
    for i in range(n):
        if cell[i] >= 0:
            cell_map[(cell[i] >> CODE_BITS) * nf + (cell[i] & FAST_MASK)] = 0
    m = 0
    for c in range(cell_map.shape[0]):
        if cell_map[c] == 0:
            cell_map[c] = m
            m += 1
    for i in range(n):
        agg[i] = cell_map[(cell[i] >> CODE_BITS) * nf + (cell[i] & FAST_MASK)] if cell[i] >= 0 else -1
    ok = 1
    bw = 0
    for i in range(n):
        az_n[i] = 0
        if agg[i] >= 0 and ok == 1:
            # nine fixed slots, (slow, fast) offsets -1..1 of the 3 x 3 block; then compacted
            for s in range(MAX_SLOTS):
                az_col[i, s] = -1
                az_val[i, s] = 0.0
            az_col[i, 4] = agg[i]
            az_val[i, 4] = diag[i]
            for k in range(a_start[i], a_start[i] + a_len[i]):
                j = a_col[k]
                dc = cell[j] - cell[i]
                d_slow = (dc + HALF_CODE) >> CODE_BITS  # dc = d_slow 2^16 + d_fast, |d_fast| <= 1
                d_fast = dc - (d_slow << CODE_BITS)
                if cell[j] < 0 or d_slow < -1 or d_slow > 1 or d_fast < -1 or d_fast > 1:
                    ok = 0
                else:
                    slot = (d_slow + 1) * 3 + d_fast + 1
                    az_col[i, slot] = agg[j]
                    az_val[i, slot] += a_val[k]
            used = 0
            for s in range(MAX_SLOTS):
                if az_col[i, s] >= 0:
                    az_col[i, used] = az_col[i, s]
                    az_val[i, used] = az_val[i, s]
                    bw = ti.max(bw, agg[i] - az_col[i, s])
                    used += 1
            az_n[i] = used
    if bw >= eb.shape[1]:
        ok = 0
    if ok == 1:
        for I in range(m):
            for k in range(bw + 1):
                eb[I, k] = 0.0
        for i in range(n):  # E_IJ = sum over i in I of (A Z)_iJ, the lower band (J <= I)
            for s in range(az_n[i]):
                J = az_col[i, s]
                if J <= agg[i]:
                    eb[agg[i], agg[i] - J] += az_val[i, s]
        for I in range(m):  # banded Cholesky E = L L^T, L overwriting eb
            for kk in range(ti.min(bw, I) + 1):
                k = ti.min(bw, I) - kk  # J = I - k ascending
                J = I - k
                s = eb[I, k]
                for K in range(ti.max(0, I - bw), J):
                    s -= eb[I, I - K] * eb[J, J - K]
                if k > 0:
                    eb[I, k] = s / eb[J, 0]
                elif s > PIVOT_MIN * eb[I, 0]:
                    eb[I, 0] = ti.sqrt(s)
                else:
                    ok = 0  # E (numerically) singular: A is, on this coarse space (no Dirichlet row, alpha = 0)
                    eb[I, 0] = 1.0
    if ok == 0:  # run without the coarse space
        for i in range(n):
            az_n[i] = 0
            agg[i] = -1
        m = 0
    return m, bw, ok


@ti.func
def coarse_solve(eb, c, m: ti.i32, bw: ti.i32):
    """c = E^-1 c in place, with E = L L^T factored in eb (forward, then backward substitution)."""
    for I in range(m):
        s = c[I]
        for k in range(1, ti.min(bw, I) + 1):
            s -= eb[I, k] * c[I - k]
        c[I] = s / eb[I, 0]
    for mm in range(m):
        I = m - 1 - mm
        s = c[I]
        for k in range(1, ti.min(bw, m - 1 - I) + 1):
            s -= eb[I + k, k] * c[I + k]
        c[I] = s / eb[I, 0]


@ti.func
def az_times(az_n, az_col, az_val, e, i):
    """(A Z e)_i."""
    s = ti.cast(0.0, ti.f64)
    for k in range(az_n[i]):
        s += az_val[i, k] * e[az_col[i, k]]
    return s


@ti.func
def upper_solve_restrict(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, v, w, use_v, t, az_n, az_col,
                         az_val, c, m: ti.i32, n: ti.i32):
    """t = (D/w + U)^-1 v (``linsolve.upper_solve``) and c = (A Z)^T t in one
    backward pass: each t_i goes into c as it is computed (c summed in descending i), so the
    restriction's loads and updates overlap the sweep's instead of taking a pass of their own (the
    paper preset: an iteration 1.29 -> 1.19 ms with ``lower_solve_prolong``).  The right-hand side is
    v where ``use_v``, else w (a run-time choice: the sweep's code is compiled once)."""
    for I in range(m):
        c[I] = 0.0
    for mm in range(n):
        i = n - 1 - mm
        s = v[i] if use_v else w[i]
        for k in range(a_start[i] + a_lo[i], a_start[i] + a_len[i]):
            s -= a_val[k] * t[a_col[k]]
        t_i = s / (diag[i] * inv_omega)
        t[i] = t_i
        for sl in range(az_n[i]):
            c[az_col[i, sl]] += az_val[i, sl] * t_i


@ti.func
def lower_solve_prolong(a_start, a_lo, a_col, a_val, diag, inv_omega, d, t, az_n, az_col, az_val, e, q,
                        n: ti.i32):
    """q = (D/w + L)^-1 (d + (D - 2D/w) t - A Z e): the Eisenstat product's forward sweep
    (``linsolve.lower_solve``) with its deflated right-hand side formed row by row."""
    for i in range(n):
        s = d[i] + diag[i] * (1.0 - 2.0 * inv_omega) * t[i] - az_times(az_n, az_col, az_val, e, i)
        for k in range(a_start[i], a_start[i] + a_lo[i]):
            s -= a_val[k] * q[a_col[k]]
        q[i] = s / (diag[i] * inv_omega)


@kernel
def pcg_ssor_deflated(a_start: ti.template(), a_lo: ti.template(), a_len: ti.template(), a_col: ti.template(),
                      a_val: ti.template(), diag: ti.template(), b: ti.template(), x: ti.template(),
                      xh: ti.template(), r: ti.template(), z: ti.template(), d: ti.template(), q: ti.template(),
                      t: ti.template(), tol: ti.f64, max_iter: ti.i32, omega: ti.f64, omega_plain: ti.f64,
                      nf: ti.i32, cell: ti.template(),
                      cell_map: ti.template(), agg: ti.template(), az_n: ti.template(), az_col: ti.template(),
                      az_val: ti.template(), eb: ti.template(), c0: ti.template(), ce: ti.template(),
                      info: ti.template()):
    """Deflated SSOR-CG (module docstring): solve A x = b from the initial x.

    info = [iterations, true relative residual, ||b||, initial relative residual,
    coarse cells used (0: the coarse space could not be built), coarse half-bandwidth].
    omega relaxes the deflated sweeps, omega_plain those of the plain SSOR CG this becomes
    without its coarse space."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        n = b.shape[0]
        b_norm = norm(b, n)
        m, bw, ok = coarse_setup(a_start, a_len, a_col, a_val, diag, cell, cell_map, agg, az_n, az_col, az_val,
                                 eb, nf, n)
        inv_omega = 1.0 / omega if ok == 1 else 1.0 / omega_plain
        info[3] = 0.0
        it = 0
        tighten = ti.cast(1.0, ti.f64)  # on the goal (``ssor_goal``), until the true residual meets tol
        true_rel = ti.cast(0.0, ti.f64)
        passes = 0
        r0 = ti.cast(0.0, ti.f64)
        rr = ti.cast(0.0, ti.f64)
        rz = ti.cast(0.0, ti.f64)
        goal = ti.cast(0.0, ti.f64)
        if b_norm == 0.0:
            for i in range(n):
                x[i] = 0.0
        # One loop over the phases, so that each sweep and the banded solve appear once in the code
        # LLVM compiles (``PHASE_*``, module docstring); the arithmetic and its order are the three
        # nested loops' of the earlier version, bit for bit.
        phase = PHASE_START
        while b_norm > 0.0:
            if phase == PHASE_START or phase == PHASE_CHECK:
                matvec(a_start, a_len, a_col, a_val, diag, x, q, n)  # q = A x (the pass's r0, the true residual)
            if phase == PHASE_CHECK:
                s = ti.cast(0.0, ti.f64)
                for i in range(n):
                    e = b[i] - q[i]
                    s += e * e
                true_rel = ti.sqrt(s) / b_norm
                passes += 1
                if true_rel <= tol or it >= max_iter or ti.sqrt(rr) == 0.0 or passes >= MAX_PASSES:
                    break
                tighten *= ti.max(0.05, 0.5 * tol / true_rel)
                phase = PHASE_START  # the next pass starts from this x: q = A x is already made
            if phase == PHASE_START:
                # r0 = b - A x0 (in q); c0 = Z^T r0; r^ = Lw^-1 (r0 - A Z E^-1 c0), the projected start
                for I in range(m):
                    c0[I] = 0.0
                r0 = ti.cast(0.0, ti.f64)
                for i in range(n):
                    q[i] = b[i] - q[i]
                    r0 += q[i] * q[i]
                    if agg[i] >= 0:
                        c0[agg[i]] += q[i]
                if passes == 0:
                    info[3] = ti.sqrt(r0) / b_norm  # the warm start's relative residual
                for I in range(m):
                    ce[I] = c0[I]
            else:
                # a CG iteration: t = Uw^-1 d; e = E^-1 (A Z)^T t; the pass's end: y = Uw^-1 x~ (in t),
                # e = E^-1 (c0 - (A Z)^T y)
                upper_solve_restrict(a_start, a_lo, a_len, a_col, a_val, diag, inv_omega, d, xh,
                                     phase == PHASE_ITERATE, t, az_n, az_col, az_val, ce, m, n)
                if phase == PHASE_END:
                    for I in range(m):
                        ce[I] = c0[I] - ce[I]
            coarse_solve(eb, ce, m, bw)
            if phase == PHASE_START:
                rr = ti.cast(0.0, ti.f64)
                rz = ti.cast(0.0, ti.f64)
                for i in range(n):
                    q[i] -= az_times(az_n, az_col, az_val, ce, i)
                lower_solve(a_start, a_lo, a_col, a_val, diag, inv_omega, q, r, n)
                for i in range(n):
                    xh[i] = 0.0
                    z[i] = diag[i] * inv_omega * r[i]
                    d[i] = z[i]
                    rr += r[i] * r[i]
                    rz += r[i] * z[i]
                goal = ssor_goal(ti.sqrt(rr), ti.sqrt(r0), b_norm, tol, tighten)
            elif phase == PHASE_ITERATE:
                # q = P^ A^ d = t + Lw^-1 (d + (D - 2D/w) t - A Z e)
                lower_solve_prolong(a_start, a_lo, a_col, a_val, diag, inv_omega, d, t, az_n, az_col, az_val, ce,
                                    q, n)
                for i in range(n):
                    q[i] += t[i]
                rr_new, rz_new, good = cg_update(xh, r, z, d, q, diag, False, inv_omega, rz, n)
                if good == 1:
                    rr, rz = rr_new, rz_new
                    it += 1
                else:
                    phase = PHASE_END  # breakdown: A not positive definite on this direction
            else:
                # x = x0 + y + Z e
                for i in range(n):
                    x[i] += t[i]
                    if agg[i] >= 0:
                        x[i] += ce[agg[i]]
                phase = PHASE_CHECK
            if phase == PHASE_START or phase == PHASE_ITERATE:
                phase = PHASE_ITERATE if it < max_iter and ti.sqrt(rr) > goal else PHASE_END
        info[0] = ti.cast(it, ti.f64)
        info[1] = true_rel
        info[2] = b_norm
        info[4] = ti.cast(m, ti.f64) if ok == 1 else 0.0
        info[5] = ti.cast(bw, ti.f64)
