"""The pressure Poisson equation (paper eq. 7, garbled in the scan, restored to the
standard MPS form of Koshizuka and Oka 1996):

    <lap p>_i = -(gamma rho / dt^2) (n*_i - n0) / n0

with the MPS Laplacian (eq. 5) at re = re_lap,
    <lap p>_i = (2d / (lambda n0)) sum_j (p_j - p_i) w(r_ij),
written as the symmetric system A p = b over the unknowns (fluid and
pressure-wall particles not judged at the free surface):

    A_ii = c sum_{j non-dummy} w_ij + alpha rho / dt^2
    A_ij = -c w_ij                     (j an unknown)
    b_i  = gamma (rho / dt^2) (n*_i - n0) / n0              (source = pnd)
    b_i  = gamma (rho / dt^2) (n*_i - n0) / n0
           - (1 - gamma) (rho / dt) <div u*>_i              (source = mixed)

c = 2d/(lambda n0).  The free surface (``free_surface``):

    dirichlet  particles judged at the free surface are Dirichlet p = 0:
               they keep their w in the diagonal and drop out of the row
               (Koshizuka and Oka 1996; the paper).
    spp        space potential particles (Tsuruta, Khayyer and Gotoh 2015,
               Int. J. Comput. Fluid Dyn. 29, 100; OpenMPS): no particle is
               Dirichlet, every fluid and pressure-wall particle is an
               unknown; one whose weight sum at re_lap falls short of n0
               gets one virtual p = 0 neighbour of weight w_s = n0 - n_i
               (``fill_matrix``): A_ii += c w_s, and its number-density
               source uses max(n*_i, n0) (the virtual particle fills the
               missing density, so a surface particle is not sucked in).

The walls (``wall_pressure``):

    solve      pressure-wall particles are unknowns of the equation (Koshizuka's
               textbook MPS); the first step of a tank at rest carries only about
               half of gravity (benchmarks/results/free_surface/FINDINGS_slow_flows.md).
    neumann    walls are not unknowns.  In a fluid row a wall neighbour j carries
               p_j = p_i + G_i . x_ij, G_i = (rho/dt)(u*_i . n_i) n_i + rho (g - (g . n_i) n_i),
               the projection's Neumann condition dp/dn = (rho/dt) u* . n along the
               wall normal n_i (from i's wall and dummy neighbours) and hydrostatic
               along the wall, so its term c w (p_i - p_j) = -c w G_i . x_ij is a
               constant moved to b (``wall_neumann_rhs``); a fluid particle's
               divergence sees a wall neighbour moving with it (the wall enters
               through the condition, not the source); after the solve each wall
               particle takes p_w = sum_f w (p_f + G_f . x_fw) / sum_f w over the fluid
               within re_grad (``wall_pressure_from_fluid``; Adami, Hu and Adams 2012,
               J. Comput. Phys. 231, 7057, eq. 27, with the projection's normal term).
               The normal (``wall_normal``): fluid = n_i, the unit vector from fluid
               particle i toward its wall and dummy neighbours, one for all of i's wall
               pairs; wall = n_j, each wall particle's own normal, away from its wall
               and dummy neighbours (``wall_normals``, once: walls are fixed), so the
               pair i-j uses G_ij = G(u*_i, n_j), and the wall particle takes
               p_w = sum_f w (p_f + G(u*_f, n_w) . x_fw) / sum_f w.  In a channel two
               particles wide (the draining tank's slot, the U-tube's bend, the pipe's
               mouth) a fluid particle's walls lie on opposite sides, n_i is the
               normalised difference of two near-equal sums, and the Neumann run blew up
               (the draining tank at 0.025 s, the dam break at its impact on the far
               wall); the wall's own normal is defined wherever the wall has a face.

Dummy particles take no part
(Koshizuka's textbook MPS).  gamma is the source relaxation (``relax``,
textbook 0.2, for the pnd source; ``mixed_gamma`` for the mixed one) and alpha the artificial compressibility (``compressibility``,
Ikeda et al. 2001), both documented stabilisers.  alpha > 0 also keeps A
non-singular for a fluid cluster that touches no free surface.

Rows of non-unknowns are the identity with b = 0, so the solver can treat
every particle index as a row.  Off-diagonals are stored in the slots of the
neighbour list (a_col, a_val of the list's capacity, a_len entries per row).

Arguments in named bundles (tried, not applied yet).  Taichi 1.7 takes a ``@ti.data_oriented``
holder of fields as one ``ti.template()`` argument (read in the kernel through ``ti.static``
aliases), and the cached launch (``launch.py``) keys it by identity like any template argument.
``benchmarks/bundle_arguments.py`` runs ``divergence_and_matrix`` (22 arguments) against the same
body reading a bundle of its 14 fields, hydrostatic at l0 = 2 mm (3,139 particles): the outputs are
bit for bit the same, and the median call time did not differ beyond the noise of the shared
2-core machine it ran on (two runs; the bundle was not slower).  What stands in the way is not
speed: the neighbour list and the matrix storage are reallocated when the list grows
(``PressureSystem._fit_list``), and a kernel keyed by a bundle's identity would keep reading the
old fields; a bundle has to be rebuilt wherever a field it holds is, which the positional
arguments get for free.
"""

import taichi as ti

from .launch import kernel
from .weight import w, w_over_r2

from ..kinds import DUMMY, FLUID, WALL


FREE_SURFACES = {"dirichlet": 0, "spp": 1}
WALL_PRESSURES = {"solve": 0, "neumann": 1}


@ti.func
def is_unknown(kind, surface, i, fs: ti.template(), wall: ti.template()):
    """Fluid and pressure-wall particles (fluid only with wall = neumann); with the Dirichlet
    surface, not those judged at it."""
    out = kind[i] == FLUID
    if ti.static(wall == WALL_PRESSURES["solve"]):
        out = out or kind[i] == WALL
    if ti.static(fs == FREE_SURFACES["dirichlet"]):
        out = out and surface[i] == 0
    return out


@ti.func
def divergence_pair(vel, kind, i, j, x_ij, f, wall: ti.template()):
    """One pair's term (u_j - u_i) . x_ij f of <div u>_i, f = w_ij / r_ij^2; with wall = neumann a fluid
    particle's wall and dummy neighbours count as moving with it (module docstring)."""
    u_j = vel[j]
    if ti.static(wall == WALL_PRESSURES["neumann"]):
        if kind[i] == FLUID and kind[j] != FLUID:
            u_j = vel[i]
    return (u_j - vel[i]).dot(x_ij) * f


@kernel
def velocity_divergence(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                        nbr: ti.template(), re: float, wk: ti.template(), c_div: float, wall: ti.template(),
                        div: ti.template()):
    """<div u>_i = (d/n0) sum_j (u_j - u_i) . x_ij w_ij / r_ij^2 over all neighbours (1/s).

    c_div = d/n0 at re.  The MPS divergence (Koshizuka and Oka 1996), used by
    the mixed source term.  wall = WALL_PRESSURES[name]: with neumann a fluid particle's wall
    and dummy neighbours count as moving with it (module docstring).  Where the pair cache is
    kept, ``divergence_and_matrix`` computes the same sums in the matrix's walk."""
    for i in pos:
        s = 0.0
        if kind[i] == FLUID or kind[i] == WALL:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                s += divergence_pair(vel, kind, i, j, x_ij, w_over_r2(x_ij.dot(x_ij), re, wk), wall)  # 0 at r = 0
        div[i] = c_div * s


@kernel
def source_term(kind: ti.template(), surface: ti.template(), nd: ti.template(), div: ti.template(), n0: float,
                coef_pnd: ti.f64, coef_div: ti.f64, fs: ti.template(), wall: ti.template(), b: ti.template()):
    """b_i = coef_pnd (n*_i - n0)/n0 - coef_div <div u*>_i  (Pa/m^2); with the spp
    surface, n*_i is replaced by max(n*_i, n0) (fs = FREE_SURFACES[name]).

    pnd source (paper eq. 7 with relaxation): coef_pnd = gamma rho/dt^2, coef_div = 0.
    mixed source (Tanaka and Masunaga 2010, J. Comput. Phys. 229, 4279):
    coef_pnd = gamma rho/dt^2, coef_div = (1 - gamma) rho/dt."""
    for i in b:
        v = 0.0
        if is_unknown(kind, surface, i, fs, wall):
            n = ti.cast(nd[i], ti.f64)
            if ti.static(fs == FREE_SURFACES["spp"]):
                n = ti.max(n, n0)
            v = coef_pnd * (n - n0) / n0 - coef_div * ti.cast(div[i], ti.f64)
        b[i] = v


@ti.func
def matrix_pair(kind, surface, i, j, r2, w_ij, re, c_lap, fs: ti.template(), wall: ti.template(), d, lo, hi,
                a_col, a_val):
    """Row i's entry for its neighbour j at r_ij^2 = r2 of weight w_ij (``fill_matrix``): a non-dummy
    within re adds c_lap w_ij to the diagonal d and, if j is an unknown, -c_lap w_ij at slot lo
    (j < i, filled upward) or hi - 1 (j > i, filled downward).  Returns the new (d, lo, hi)."""
    if kind[j] != DUMMY:
        a_ij = c_lap * ti.cast(w_ij, ti.f64)
        mirrored = False  # a wall neighbour under wall = neumann: a constant, in b
        if ti.static(wall == WALL_PRESSURES["neumann"]):
            mirrored = kind[j] == WALL
        if r2 < re * re and not mirrored:
            d += a_ij
            if is_unknown(kind, surface, j, fs, wall):
                if j < i:
                    a_col[lo] = j
                    a_val[lo] = -a_ij
                    lo += 1
                else:
                    hi -= 1
                    a_col[hi] = j
                    a_val[hi] = -a_ij
    return d, lo, hi


@ti.func
def close_row(i, unknown, d, n_all, c_lap, n0, fs: ti.template(), start, lo, hi, spp_w, a_lo, a_len, a_col, a_val,
              diag):
    """Row i's diagonal (d, plus the space potential particle's c_lap w_s with spp; 1 for a
    non-unknown), and its upper entries moved down to follow the lower ones."""
    if unknown:
        if ti.static(fs == FREE_SURFACES["spp"]):
            ws = ti.max(n0 - n_all, 0.0)
            spp_w[i] = ws
            d += c_lap * ti.cast(ws, ti.f64)
        diag[i] = d
    else:
        diag[i] = 1.0
        if ti.static(fs == FREE_SURFACES["spp"]):
            spp_w[i] = 0.0
    n_lo = lo - start[i]
    n_up = start[i + 1] - hi
    for m in range(n_up):
        a_col[lo + m] = a_col[hi + m]
        a_val[lo + m] = a_val[hi + m]
    a_lo[i] = n_lo
    a_len[i] = n_lo + n_up


@kernel
def fill_matrix(pos: ti.template(), kind: ti.template(), surface: ti.template(), start: ti.template(),
                nbr: ti.template(), re: float, wk: ti.template(), c_lap: ti.f64, diag_extra: ti.f64,
                fs: ti.template(), wall: ti.template(), n0: float, spp_w: ti.template(), a_lo: ti.template(),
                a_len: ti.template(), a_col: ti.template(), a_val: ti.template(), diag: ti.template()):
    """The off-diagonals of A and its diagonal ``diag``.

    Row i's off-diagonals sit in the slots of its neighbour list: the a_lo[i]
    entries with j < i first, then those with j > i, a_len[i] in all, at
    a_col/a_val[start[i] : start[i] + a_len[i]], so no counting pass or prefix
    sum is needed and a triangular sweep reads only its half (``matrix_pair``, ``close_row``).
    c_lap = 2d/(lambda n0) (1/m^2); diag_extra = alpha rho / dt^2 (1/m^2).
    fs = FREE_SURFACES[name].  With spp the same walk also sums the full geometric
    neighbourhood n_i = sum_j w(r_ij, re) over every active neighbour (fluid, wall and
    dummy: a particle beside a wall gets no virtual particle), and i's space potential
    particle (p = 0) of weight spp_w[i] = max(n0 - n_i, 0) adds c_lap spp_w[i] to the
    diagonal only (module docstring; Tsuruta, Khayyer and Gotoh 2015).  Its u_s = u_i,
    so it drops out of the viscosity and the divergence; it is left out of the pressure
    gradient, where its w_s / r_s stands in for a missing sum of w / r and over-pushes
    (measured: the still tank blows up).  n0 is n0 at re.  Where the pair cache is kept,
    ``divergence_and_matrix`` builds the same matrix in the divergence's walk."""
    for i in pos:
        lo = start[i]  # next lower slot, filled upward
        hi = start[i + 1]  # one past the next upper slot, filled downward
        unknown = is_unknown(kind, surface, i, fs, wall)
        d = diag_extra
        n_all = 0.0
        if unknown:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r2 = x_ij.dot(x_ij)
                w_ij = 0.0
                if ti.static(fs == FREE_SURFACES["spp"]):
                    w_ij = w(ti.sqrt(r2), re, wk)  # every neighbour: the space potential's n_i
                    n_all += w_ij  # every active neighbour, dummies included
                elif kind[j] != DUMMY:
                    w_ij = w(ti.sqrt(r2), re, wk)  # dummies take no part in A
                d, lo, hi = matrix_pair(kind, surface, i, j, r2, w_ij, re, c_lap, fs, wall, d, lo, hi, a_col, a_val)
        close_row(i, unknown, d, n_all, c_lap, n0, fs, start, lo, hi, spp_w, a_lo, a_len, a_col, a_val, diag)


@kernel
def divergence_and_matrix(pos: ti.template(), vel: ti.template(), kind: ti.template(), surface: ti.template(),
                          start: ti.template(), nbr: ti.template(), re: float, wk: ti.template(), c_div: float,
                          c_lap: ti.f64, diag_extra: ti.f64, fs: ti.template(), wall: ti.template(), n0: float,
                          div: ti.template(), pair_f: ti.template(), spp_w: ti.template(), a_lo: ti.template(),
                          a_len: ti.template(), a_col: ti.template(), a_val: ti.template(), diag: ti.template()):
    """``velocity_divergence`` and ``fill_matrix`` in one walk of the list, for the mixed source with
    the divergence and the Laplacian at the same radius and weight (``PressureSystem``'s pair cache):
    each slot's x_ij, r_ij^2 and f = w_ij / r_ij^2 are computed once, f is kept in pair_f[k] for the
    pressure gradient, and the matrix takes w_ij = f r_ij^2.  The same sums as the two kernels, to
    round-off (tests/test_operators.py); one walk instead of two (the paper preset: 7.3 -> 5.6 ms)."""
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
                f = w_over_r2(r2, re, wk)  # 0 at r = 0 and from re on
                pair_f[k] = f
                s += divergence_pair(vel, kind, i, j, x_ij, f, wall)
                if unknown:
                    w_ij = f * r2
                    if ti.static(fs == FREE_SURFACES["spp"]):
                        n_all += w_ij
                    d, lo, hi = matrix_pair(kind, surface, i, j, r2, w_ij, re, c_lap, fs, wall, d, lo, hi, a_col,
                                            a_val)
        div[i] = c_div * s
        close_row(i, unknown, d, n_all, c_lap, n0, fs, start, lo, hi, spp_w, a_lo, a_len, a_col, a_val, diag)


@ti.func
def wall_gradient(u, n, rho_dt, rho_g):
    """G = (rho/dt)(u* . n) n + rho (g - (g . n) n) (Pa/m): the pressure gradient a wall imposes on
    a fluid particle with predicted velocity u and wall normal n (module docstring, wall = neumann)."""
    return rho_dt * u.dot(n) * n + (rho_g - rho_g.dot(n) * n)


@ti.func
def solid_sums(pos, kind, start, nbr, i, re, wk: ti.template(), c_lap):
    """Over i's wall and dummy neighbours within re: (sum x_ij w_ij / r_ij, the direction toward
    them; sum w_ij; sum over the wall neighbours alone of c_lap w_ij x_ij in f64), one walk
    (``wall_normals``, ``wall_neumann_rhs``)."""
    toward = ti.Vector([0.0, 0.0])
    wsum = 0.0
    moment = ti.Vector([0.0, 0.0], dt=ti.f64)
    for k in range(start[i], start[i + 1]):
        j = nbr[k]
        if kind[j] == WALL or kind[j] == DUMMY:
            x_ij = pos[j] - pos[i]
            r_ij = x_ij.norm()
            if r_ij < re and r_ij > 0.0:
                w_ij = w(r_ij, re, wk)
                toward += x_ij * w_ij / r_ij
                wsum += w_ij
                if kind[j] == WALL:
                    moment += c_lap * ti.cast(w_ij, ti.f64) * ti.cast(x_ij, ti.f64)
    return toward, wsum, moment


@kernel
def wall_normals(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(), re: float,
                 wk: ti.template(), n_w: ti.template()):
    """n_w = for each wall particle the unit vector away from its wall and dummy neighbours within re
    (-sum x_ij w_ij / r_ij, normalised: toward the fluid side of the wall's face); 0 for other
    particles and inside a wall whose sides cancel (module docstring, ``wall_normal = wall``)."""
    for i in pos:
        nv = ti.Vector([0.0, 0.0])
        if kind[i] == WALL:
            toward, wsum, _ = solid_sums(pos, kind, start, nbr, i, re, wk, 0.0)
            nv = -toward
            # sides that cancel leave round-off, whose direction would differ from one list order to
            # the next: below 1e-6 of the weight sum there is no face and no normal
            if nv.norm() > 1.0e-6 * wsum:
                nv = nv / nv.norm()
            else:
                nv = ti.Vector([0.0, 0.0])
        n_w[i] = nv


@kernel
def wall_neumann_rhs_wall_normals(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                                  nbr: ti.template(), re: float, wk: ti.template(), c_lap: ti.f64, rho_dt: float,
                                  rho_g: ti.math.vec2, n_w: ti.template(), b: ti.template()):
    """wall = neumann with wall_normal = wall, fluid rows: b_i += sum over wall neighbours j of
    c w_ij G(u*_i, n_j) . x_ij, with each wall particle's own normal n_j (``wall_normals``)."""
    for i in pos:
        if kind[i] == FLUID:
            acc = ti.cast(0.0, ti.f64)
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                if kind[j] == WALL:
                    x_ij = pos[j] - pos[i]
                    r_ij = x_ij.norm()
                    if r_ij < re and r_ij > 0.0:
                        gp = wall_gradient(vel[i], n_w[j], rho_dt, rho_g)
                        acc += c_lap * ti.cast(w(r_ij, re, wk), ti.f64) * ti.cast(gp.dot(x_ij), ti.f64)
            b[i] += acc


@kernel
def wall_neumann_rhs(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                     nbr: ti.template(), re: float, wk: ti.template(), c_lap: ti.f64, rho_dt: float,
                     rho_g: ti.math.vec2, grad_w: ti.template(), b: ti.template()):
    """wall = neumann, fluid rows: n = the unit vector toward i's wall and dummy neighbours
    (sum of x_ij w / r; 0 without any), grad_w_i = G_i = ``wall_gradient`` (kept for
    ``wall_pressure_from_fluid``), and b_i += sum over wall neighbours j of c w_ij G_i . x_ij
    = G_i . sum_j c w_ij x_ij, one walk of the list (module docstring)."""
    for i in pos:
        nv = ti.Vector([0.0, 0.0])
        gp = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            # nv: toward i's wall and dummy neighbours; moment: sum over wall neighbours of c w_ij x_ij (m)
            nv, _, moment = solid_sums(pos, kind, start, nbr, i, re, wk, c_lap)
            if nv.norm() > 0.0:
                nv = nv / nv.norm()
            gp = wall_gradient(vel[i], nv, rho_dt, rho_g)
            b[i] += ti.cast(gp, ti.f64).dot(moment)  # 0 away from the walls
        grad_w[i] = gp


@kernel
def wall_pressure_from_fluid(pos: ti.template(), vel: ti.template(), kind: ti.template(), start: ti.template(),
                             nbr: ti.template(), re: float, wk: ti.template(), rho_dt: float, rho_g: ti.math.vec2,
                             grad_w: ti.template(), n_w: ti.template(), per_wall: ti.template(), p: ti.template()):
    """wall = neumann, after the solve: p_w = sum_f w (p_f + G . x_fw) / sum_f w over the fluid within
    re; 0 with no fluid near (Adami, Hu and Adams 2012).  G = grad_w_f (from ``wall_neumann_rhs``,
    the fluid particle's normal), or with ``per_wall`` (wall_normal = wall) G(u*_f, n_w), the wall
    particle's own normal (``wall_normals``; n_w unused otherwise)."""
    for i in pos:
        if kind[i] == WALL:
            sw = 0.0
            sp = 0.0
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                if kind[j] == FLUID:
                    x_ji = pos[i] - pos[j]
                    r = x_ji.norm()
                    if r < re:
                        ww = w(r, re, wk)
                        sw += ww
                        g = grad_w[j]
                        if ti.static(per_wall):
                            g = wall_gradient(vel[j], n_w[i], rho_dt, rho_g)
                        sp += ww * (p[j] + g.dot(x_ji))
            p[i] = sp / sw if sw > 0.0 else 0.0


@kernel
def mask_unknowns(kind: ti.template(), surface: ti.template(), fs: ti.template(), wall: ti.template(),
                  x: ti.template()):
    """x_i = 0 where i is not an unknown (Dirichlet p = 0, dummies, deactivated particles; walls
    with wall = neumann)."""
    for i in x:
        if not is_unknown(kind, surface, i, fs, wall):
            x[i] = 0.0


@kernel
def unknown_mask(kind: ti.template(), surface: ti.template(), fs: ti.template(), wall: ti.template(),
                 out: ti.types.ndarray(dtype=ti.i8, ndim=1)):
    """out_i = 1 where i is an unknown (``is_unknown``), else 0: the host's view of the same rule
    (``PressureSystem.unknowns``)."""
    for i in kind:
        out[i] = ti.i8(1) if is_unknown(kind, surface, i, fs, wall) else ti.i8(0)


@kernel
def store_pressure(x: ti.template(), kind: ti.template(), clamp_negative: ti.i32, p: ti.template()):
    """p_i = x_i, or max(x_i, 0) with the negative-pressure clamp (textbook MPS)."""
    for i in p:
        v = x[i]
        if clamp_negative != 0 and v < 0.0:
            v = 0.0
        p[i] = ti.cast(v, p.dtype)
