"""Pressure gradient and the velocity / position correction (paper eq. 4 and the
correction that ends the semi-implicit step, paper section III).

    <grad p>_i = (d / n0) sum_j P_ij x_ij w(r_ij) / r_ij^2             (paper eq. 4)

at re = re_grad over non-dummy neighbours, with the pair term P_ij chosen by
the ``gradient`` parameter:

    pmin  P_ij = p_j - p_hat_i, p_hat_i = min(p_i, p_j) over the same
          neighbours (Koshizuka and Oka 1996; the paper's eq. 4).  Not
          antisymmetric: within re_grad of a p = 0 particle the pair forces
          have no reaction, and a still tank gains energy at its surface.
          Summed in one walk as sum_j p_j f_ij - p_hat_i sum_j f_ij,
          f_ij = x_ij w_ij / r_ij^2 (the same sum to round-off; the min, then
          the sum, in two walks took 7.1 against 4.5 ms on the paper preset).
    sum   P_ij = p_i + p_j: antisymmetric (the pair forces of i on j and of
          j on i are opposite, so momentum is conserved; OpenMPS's midpoint
          gradient; Khayyer and Gotoh 2008 build CMPS on it).  Not exact for
          a constant field on an incomplete neighbourhood: a dummy neighbour
          (no pressure of its own) therefore counts as p_j = p_i (a mirror,
          zero normal gradient); leaving it out would mean p_j = -p_i, a pull
          of 2 p_i toward every wall (measured: the dam break blows up at the
          far-wall impact).

    corrected  the consistent gradient with the correction matrix (Khayyer and
          Gotoh 2011, Appl. Ocean Res. 33, 313; Duan et al. 2018, Int. J. Numer.
          Meth. Engng 115, 1287):
              <grad p>_i = C_i (d/n0) sum_j (p_j - p_i) x_ij w_ij / r_ij^2,
              C_i = [ (d/n0) sum_j w_ij x_ij x_ij^T / r_ij^2 ]^-1,
          both sums over the same neighbours, so a linear field's gradient is
          exact on any stencil that spans the plane (a wall's edge, the free
          surface): at uniform p it is 0, so there is no pair potential and no
          yield stress (the sum form's 2 p_i sum x_ij w / r^2), and it is not
          momentum-conserving by itself (particle order needs a regulariser:
          ``kernels/shifting.py``).  In the bulk of a perfect lattice
          A_i = (d/n0) sum w x x^T / r^2 is the identity, so there C_i = I and
          the form is the matrix-free (p_j - p_i) gradient.
          Dummies (``gradient_dummies``): exclude = left out of both sums (they
          have no pressure; the correction completes the truncated stencil);
          mirror = in the matrix with p_j = p_i (zero normal gradient, as the
          sum form; the gradient next to the dummies is then under-corrected).
          Pressure-wall particles count with their solved pressure
          (``wall_pressure = solve``) or the one they take from the fluid
          (``neumann``).  Ill-conditioned A_i (free surface, splashes, few
          neighbours): the eigenvalues of A_i below lambda_c
          (``gradient_lambda_min``; A_i's are about 0.5 at a flat surface, 0 for
          a particle with one neighbour) are raised to lambda_c before the
          inverse, so |C_i| <= 1/lambda_c and C_i is continuous in the positions
          (lambda_c = 1 leaves the bulk and a half-space surface uncorrected).
          The centre of the differences (``gradient_centre``): particle =
          p_j - p_i (above); min = p_j - p_hat_i, p_hat_i = min(p_i, p_j) over
          the same neighbours (Khayyer and Gotoh 2011 correct Koshizuka's
          form: every pair term repulsive, a pair potential of the strength of
          the local pressure variation, not of p); mean = p_j - p_bar_i about
          x_bar_i, the weighted means of the neighbours (the slope of their
          weighted least-squares plane; p_i does not enter).  A particle whose
          smaller eigenvalue of A_i is below ``gradient_lambda_sum`` takes the
          sum form instead (0 = never).
          Measured (benchmarks/results/scheme/FINDINGS_candidates.md): with
          the particle and mean centres a particle with excess pressure is
          drawn toward its denser side (the p_j - p_i form is anti-diffusive,
          Khayyer and Gotoh's tensile instability) and the still tank blows up
          at the walls and the wall-surface corners within 0.05-0.3 s.

Stiffness (``gradient_stiffness`` beta > 0, with ``sum``; the tmps scheme's): the sum form
is the consistent gradient plus 2 p_i sum_j x_ij w_ij / r_ij^2, a pair potential of
strength p.  With the singular weight re/r - 1 that potential is stiff enough to hold
the lattice still, but it is a yield stress of about 0.1 p that freezes slow flows; with
the smooth weight 1 - r^2/re^2 slow flows swing but still water convects.  The two jobs
are split by giving the pressure two shares:

    P_ij x_ij f_ij  ->  x_ij [ (p_i - s_i + p_j - s_j) f_ij + (s_i + s_j) (n0 / n0_c) f^c_ij ],
    s = min(beta p, cap)

with f = w / r^2 of the gradient's weight (normalised by its n0) and f^c that of
re/r - 1 (normalised by its own n0_c).  Each share is a sum form, so the gradient stays
consistent on the lattice and every pair force stays equal and opposite (momentum
conserved); the classic share acts between fluid particles only (at a wall the Neumann
condition's extrapolated pressure, tens of kPa at an impact, made the steep classic pair
factor blow the dam break up at 0.14 s), and, capped at ``stiffness_cap`` (Pa), it is a
regulariser of particle order whose strength does not grow with depth (about rho g l0 at 2 mm): the
literature's separation of a consistent pressure force from a regulariser that does not
scale with p (Tsuruta, Khayyer and Gotoh 2013; Sun et al. 2017 do it with a repulsion or a
shift).  Without a cap, s = beta p blends the two weights.  Measured on the still tank
(2 mm, 5 s, the smooth weight, Neumann walls): u_max 17.6 mm/s without, 1.3-1.9 mm/s with
beta = 1 and a cap of 10-40 Pa, 13 mm/s at 5 Pa (benchmarks/results/scheme/).

The share at walls (``stiffness_walls``): none = between fluid particles only (above); all = on
fluid-wall pairs too, the wall particle's share min(beta p_j, cap) of its own (Neumann) pressure, a
dummy's that of p_i, each wall pair's share capped apart at ``stiffness_wall_cap`` (Pa): the share's
lattice sum is then complete at a wall as in the bulk (a fluid-only share pushes a particle next to
a wall toward it with s sum over its fluid neighbours of x f_c, which only the wall's pressure
balances); normal = the wall pairs' share force along the wall particle's own normal n_j
(``pressure.wall_normals``), x_ij -> (x_ij . n_j) n_j, a wall potential without the tangential
corrugation of its particles.  Measured (FINDINGS_candidates.md, fourth pass; soft, 2 mm): all holds
the still tank (1.2 mm/s over 5 s, KE falls 100-fold) and doubles the slosh's decay (0.61 against
0.37 1/s) and the U-tube's (0.97 against 0.57); at a wall cap of 5 Pa, 2.7 mm/s and 0.48 1/s; normal
keeps the slosh (0.34 1/s) and shakes the still tank's wall-surface corners (15 mm/s).  With
``stiffness_wall_repel`` (all or normal) each wall pair's share is clipped at 0: a Neumann wall particle's extrapolated pressure can be
negative (the draining tank's outlet), and its share min(beta p_j, cap) on the steep classic factor
then draws fluid onto it; clipped, the pair's whole pressure P_ij is unchanged and its negative part
stays on the bounded factor (FINDINGS_candidates.md, sixth pass).

Singular core (``gradient_core`` r_c > 0, in l0, with ``sum``): the pair factor f of the gradient's
weight gets, for pairs closer than r_c,

    f  ->  f + (n0 / n0_c) [f_c(r) - f_c(r_c)]_+ ,   f_c(r) = (re / r - 1) / r^2

the classic weight's pair factor (Koshizuka and Oka 1996) above its value at r_c, on the
gradient weight's normalisation (n0 / n0_c, as the stiffness share).  Why: the Wendland weight's
pair force x f = r (1 - q)^3 / re^2 is largest at q = 1/4, r = l0 at re = 4 l0, and falls to 0 as
r -> 0, so two particles driven together (the draining tank's outlet slot) are repelled ever less
and collapse onto each other (n*/n0 > 3 at 0.21 s); the core restores a repulsion that grows
without bound as r -> 0 (re / r^3), as the singular weights have, while pairs at r >= r_c (the
lattice's l0 and the 0.87 l0 of one row slipping over the next at r_c < 0.87 l0) see the bounded
factor alone.  The core term is continuous at r_c (zero there), is multiplied by the same
P_ij = p_i + p_j clipped at 0 (so it never attracts: a Neumann wall particle's extrapolated pressure
can be negative), on fluid and wall pairs alike, and keeps every pair force antisymmetric.  Measured
(benchmarks/results/scheme/FINDINGS_candidates.md, fourth pass): the draining tank's collapse is a
fluid particle driven to 0.2 l0 of a wall particle of the outlet's strips, which the bounded factor
does not repel.

All forms take w_ij / r_ij^2 from ``weight.w_over_r2`` (one division).
Then for fluid particles u' = -(dt / rho) <grad p>_i, u = u* + u', x = x* + dt u'.
"""

import taichi as ti

from .weight import w_over_r2

from ..kinds import DUMMY, FLUID, WALL
from .launch import kernel

GRADIENTS = {"pmin": 0, "sum": 1, "corrected": 2}
GRADIENT_DUMMIES = {"exclude": 0, "mirror": 1}
GRADIENT_CENTRES = {"particle": 0, "mean": 1, "min": 2}
STIFFNESS_WALLS = {"none": 0, "all": 1, "normal": 2}


@ti.func
def pair_factor(r2, re, wk: ti.template(), cached: ti.template(), pair_f, k):
    """w / r^2 of list slot k: from the pair cache, or computed (``weight.w_over_r2``)."""
    out = 0.0
    if ti.static(cached):
        out = pair_f[k]
    else:
        out = w_over_r2(r2, re, wk)
    return out


@kernel
def pressure_gradient(pos: ti.template(), p: ti.template(), kind: ti.template(), start: ti.template(),
                      nbr: ti.template(), re: float, wk: ti.template(), form: ti.template(), c_grad: float,
                      dvel: ti.template(), cached: ti.template(), pair_f: ti.template(), stiff: ti.template(),
                      beta: float, cap: float, stiff_share: float, stiff_walls: ti.template(), n_w: ti.template(),
                      wall_cap: float, core: ti.template(), fc_core: float, wall_repel: ti.template()):
    """dvel_i = -c_grad sum_j P_ij x_ij w_ij / r_ij^2;  c_grad = (dt/rho) d/n0;
    form = GRADIENTS[name] (module docstring).  With ``cached`` w_ij / r_ij^2 is the pair cache's
    pair_f[k] (``pressure.divergence_and_matrix``, same list, positions, radius and weight)."""
    for i in pos:
        du = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            g = ti.Vector([0.0, 0.0])
            if ti.static(form == GRADIENTS["pmin"]):
                # one walk: sum_j (p_j - p_hat) f_ij = sum_j p_j f_ij - p_hat sum_j f_ij, f_ij = x_ij w_ij / r_ij^2,
                # p_hat = the min of p_i and the p_j within re, taken in the same walk; a slot beyond re or
                # a dummy is selected away rather than branched over (``weight.w``: paper preset late in
                # its run 3.8 -> 3.5 ms a step, at 2 mm 0.40 -> 0.30 ms, the same bits)
                p_hat = p[i]
                f_sum = ti.Vector([0.0, 0.0])
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r2 = x_ij.dot(x_ij)
                    valid = (kind[j] != DUMMY) & (r2 < re * re)
                    p_hat = ti.select(valid, ti.min(p_hat, p[j]), p_hat)
                    f = x_ij * ti.select(valid, pair_factor(r2, re, wk, cached, pair_f, k), 0.0)
                    g += p[j] * f  # f = 0 for a pair that does not count: it adds exactly 0 (p is finite)
                    f_sum += f
                g -= p_hat * f_sum
            else:
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r2 = x_ij.dot(x_ij)
                    if r2 > 0.0:
                        p_j = p[i] if kind[j] == DUMMY else p[j]  # a dummy mirrors p_i
                        f = pair_factor(r2, re, wk, cached, pair_f, k)
                        if ti.static(core):
                            # the singular core (module docstring): the classic pair factor above its value
                            # at r_c, fc_core, zero for r >= r_c, on the gradient weight's normalisation, with
                            # the pair's pressure clipped at 0 (a repulsion only)
                            g += ti.max(p[i] + p_j, 0.0) * stiff_share * ti.max(w_over_r2(r2, re, 1) - fc_core,
                                                                               0.0) * x_ij
                        if ti.static(stiff):
                            # s = min(beta p, cap) of the pressure on the classic weight, p - s on the
                            # gradient weight (module docstring, stiffness)
                            s_i, s_j = ti.min(beta * p[i], cap), ti.min(beta * p_j, cap)
                            if ti.static(stiff_walls == STIFFNESS_WALLS["none"]):
                                if kind[j] != FLUID:  # fluid pairs only: the walls hold the fluid by the pressure
                                    s_i, s_j = 0.0, 0.0
                            else:
                                if kind[j] != FLUID:  # a wall pair's share capped at wall_cap
                                    s_i, s_j = ti.min(s_i, wall_cap), ti.min(s_j, wall_cap)
                                    if ti.static(wall_repel):
                                        # never below 0: a Neumann wall particle's negative pressure
                                        # stays on the bounded factor (module docstring)
                                        s_i, s_j = ti.max(s_i, 0.0), ti.max(s_j, 0.0)
                            if ti.static(stiff_walls == STIFFNESS_WALLS["normal"]):
                                x_s = x_ij  # the share's direction: along a wall particle's own normal
                                if kind[j] == WALL:  # (a dummy's whole: it completes the lattice behind the wall)
                                    x_s = x_ij.dot(n_w[j]) * n_w[j]
                                g += (p[i] - s_i + p_j - s_j) * f * x_ij + (s_i + s_j) * stiff_share * \
                                    w_over_r2(r2, re, 1) * x_s
                            else:
                                g += x_ij * ((p[i] - s_i + p_j - s_j) * f + (s_i + s_j) * stiff_share
                                             * w_over_r2(r2, re, 1))
                        else:
                            g += (p[i] + p_j) * x_ij * f
            du = -c_grad * g
        dvel[i] = du


@ti.func
def clipped_inverse(a, lam_min):
    """Inverse of the symmetric 2x2 matrix a with its eigenvalues raised to at least lam_min
    (closed-form eigen decomposition); returns (inverse, the smaller eigenvalue before the clip)."""
    tr = 0.5 * (a[0, 0] + a[1, 1])
    dd = 0.5 * (a[0, 0] - a[1, 1])
    rad = ti.sqrt(dd * dd + a[0, 1] * a[0, 1])
    l1 = tr + rad  # larger
    l2 = tr - rad  # smaller
    # unit eigenvector of l1: (cos t, sin t), 2t = atan2(2 a01, a00 - a11)
    th = 0.5 * ti.atan2(a[0, 1], dd)
    c, s = ti.cos(th), ti.sin(th)
    i1 = 1.0 / ti.max(l1, lam_min)
    i2 = 1.0 / ti.max(l2, lam_min)
    inv = ti.Matrix([[i1 * c * c + i2 * s * s, (i1 - i2) * c * s], [(i1 - i2) * c * s, i1 * s * s + i2 * c * c]])
    return inv, l2


@kernel
def corrected_pressure_gradient(pos: ti.template(), p: ti.template(), kind: ti.template(), start: ti.template(),
                                nbr: ti.template(), re: float, wk: ti.template(), c_grad: float, c_moment: float,
                                lam_min: float, dummies: ti.template(), centre: ti.template(), lam_sum: float,
                                dvel: ti.template(), cached: ti.template(), pair_f: ti.template()):
    """dvel_i = -c_grad C_i sum_j (p_j - p_c) (x_ij - x_c) w_ij / r_ij^2 with C_i the clipped inverse of
    A_i = c_moment sum_j w_ij (x_ij - x_c)(x_ij - x_c)^T / r_ij^2 (module docstring, ``corrected``);
    c_grad = (dt/rho) d/n0, c_moment = d/n0; dummies = GRADIENT_DUMMIES[name]; centre =
    GRADIENT_CENTRES[name]: (p_c, x_c) = (p_i, 0), (p_hat_i, 0) with p_hat_i the min of p_i and the p_j
    (Khayyer and Gotoh 2011's corrected Koshizuka gradient), or the weighted means of the neighbours (the
    slope of their weighted least-squares plane).  Where A_i's smaller eigenvalue is below lam_sum the particle
    takes the sum form instead.  One walk gathers the sums."""
    for i in pos:
        du = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            s0 = 0.0
            s1 = ti.Vector([0.0, 0.0])
            p0 = 0.0
            p1 = ti.Vector([0.0, 0.0])
            g_sum = ti.Vector([0.0, 0.0])
            p_min = p[i]
            a = ti.Matrix([[0.0, 0.0], [0.0, 0.0]])
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r2 = x_ij.dot(x_ij)
                dummy = kind[j] == DUMMY
                valid = (r2 > 0.0) & (r2 < re * re)
                if ti.static(dummies == GRADIENT_DUMMIES["exclude"]):
                    valid = valid & (kind[j] != DUMMY)
                f = ti.select(valid, pair_factor(r2, re, wk, cached, pair_f, k), 0.0)
                p_j = ti.select(dummy, p[i], p[j])
                p_min = ti.select(valid, ti.min(p_min, p_j), p_min)
                s0 += f
                s1 += f * x_ij
                p0 += f * p_j
                p1 += f * p_j * x_ij
                a += f * x_ij.outer_product(x_ij)
                g_sum += (p[i] + ti.select(dummy, p[i], p[j])) * f * x_ij
            g = ti.Vector([0.0, 0.0])
            if ti.static(centre == GRADIENT_CENTRES["particle"]):
                g = p1 - p[i] * s1
            elif ti.static(centre == GRADIENT_CENTRES["min"]):
                g = p1 - p_min * s1
            else:
                if s0 > 0.0:
                    g = p1 - (p0 / s0) * s1
                    a -= s1.outer_product(s1) / s0
            inv, lam = clipped_inverse(c_moment * a, lam_min)
            du = -c_grad * (inv @ g)
            if lam < lam_sum:
                du = -c_grad * g_sum
        dvel[i] = du


@kernel
def apply_velocity_change(pos: ti.template(), vel: ti.template(), kind: ti.template(), dvel: ti.template(),
                          dt: float):
    """u += du, x += dt du for fluid particles (pressure correction and collisions)."""
    for i in pos:
        if kind[i] == FLUID:
            vel[i] += dvel[i]
            pos[i] += dt * dvel[i]
