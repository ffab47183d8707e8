"""Surface tension (paper III.2, eqs. 8 to 14, after Himeno and Watanabe 1999;
the scan of eqs. 10 to 14 is garbled, so their forms below are [our reading
of paper III.2]), in three kernels.

1. ``outer_layer``: the surface particles of the model.  A particle takes part
   ("outer") if it is a fluid or pressure-wall particle judged at the free
   surface (flag 1) AND lies on the outermost layer: no active particle
   within r_cone of it inside the cone of half-angle 45 degrees around its
   outward normal n_out = -sum_j x_ij w(r_ij) / r_ij (number-density gradient
   reversed, re = re_pnd).  [our reading, tmps] The density/quadrant
   judgement flags about two layers of a free surface (n* < 0.97 n0 still
   holds at 0.87 l0 depth on the staggered lattice); second-layer "surface"
   particles pick partners on both sides of them, get forces of up to
   0.87 sigma pointing out of the fluid and leave it.  On the staggered
   lattice the particle above a second-layer particle sits 30 degrees off its
   normal and the chain neighbours of an outer particle 60 degrees or more:
   45 degrees is the widest margin (a scan region in the spirit of Marrone et
   al. 2010, J. Comput. Phys. 229, 3652).

2. ``surface_tension_force``: the paper's force on every FLUID outer particle i

    partners   the other outer particles j with |x_ij| <= r_st (r_st = re_st l0;
               paper: one diameter).  Fewer than two partners: no force.
    p1, p2     the two partners farthest apart from each other (with exactly
               two partners, those two).  Ties keep the first pair in
               neighbour-list order (the list order is deterministic).
    m          = (p1 + p2) / 2, their midpoint (eq. 9)
    n          = (m - x_i) / |m - x_i|, the unit normal toward m (eqs. 10, 11)
    kappa      = 4 A(p1, x_i, p2) / (|p1 - x_i| |p2 - x_i| |p2 - p1|), the
               curvature of the circle through the three points (1/m; 0 when
               they are collinear) (eq. 12)
    F_i        = sigma kappa (|p2 - p1| / 2) n, per unit depth (N/m) (eq. 8)

   so |F_i| = sigma sin(angle p1 x_i p2): on a circle of radius R with
   surface spacing s it is sigma s / R, the Laplace pressure sigma / R on the
   arc s the particle stands for.  The cos(theta) projection of eqs. 13 and
   14 (a wall contact angle) is not applied [our reading of paper III.2].

3. ``spread_force``: F_i is shared, total conserved, between i and the fluid
   particles j beneath it (|x_ij| < r_s and x_ij within 60 degrees of the
   inward normal -n_out_i), with weights w_s(r) = 1 - r^2 / r_s^2 (1 for i
   itself), and a_j = sum_i F_i w_s(r_ij) / (W_i rho A_cell), W_i = sum of i's
   weights.  [our reading, tmps] The MPS pressure gradient (eq. 4) resolves
   the pressure jump at a free surface over its radius re_grad, so a force
   on the outer particle alone is balanced by nothing but the second layer,
   itself at p = 0: the surface layer is squeezed onto it (measured: 0.5 l0,
   the collision distance), the surface judgement flickers and the interior
   pressure swings between 0.2 and 0.9 sigma/R.  Spread over r_s = re_grad
   the force meets the pressure gradient where it acts.  r_s = 0 applies the
   force to i only (the paper's wording).

Every particle writes only itself (gathers): no atomics, deterministic.
"""

import taichi as ti

from .weight import w

from ..kinds import DEACTIVATED, FLUID, WALL
from .launch import kernel
COS_CONE = 0.7071067811865476  # cos 45 deg: half-angle of the outer-layer scan cone
# csf: a correction matrix A with |det A| below DET_MIN (tr A / 2)^2 is singular, and kappa = 0 there
DET_MIN = 1.0e-3


@ti.func
def circle_curvature(p1, x, p2):
    """Curvature (1/m) of the circle through the points p1, x, p2 (m).

    kappa = 4 A / (|p1 - x| |p2 - x| |p2 - p1|) with A the triangle's area
    (paper eq. 12, garbled in the scan [our reading of paper III.2]); 0 for
    collinear or coincident points.
    """
    u = p1 - x
    v = p2 - x
    twice_area = ti.abs(u[0] * v[1] - u[1] * v[0])
    den = u.norm() * v.norm() * (p2 - p1).norm()
    kappa = 0.0
    if den > 0.0:
        kappa = 2.0 * twice_area / den
    return kappa


@ti.func
def w_spread(r, r_s):
    """Spreading weight (dimensionless): 1 - r^2 / r_s^2 for r < r_s (m), else 0."""
    out = 0.0
    if r < r_s:
        out = 1.0 - r * r / (r_s * r_s)
    return out


@ti.func
def beneath(x_ij, r_ij, normal_i, cos_in):
    """True if x_ij (m, length r_ij) lies within acos(cos_in) of the inward normal -normal_i."""
    return -x_ij.dot(normal_i) >= cos_in * r_ij


@kernel
def outer_layer(pos: ti.template(), kind: ti.template(), surface: ti.template(), start: ti.template(),
                nbr: ti.template(), re_n: float, wk: ti.template(), r_cone: float, outer: ti.template(),
                normal: ti.template()):
    """outer_i = 1 for fluid and pressure-wall particles with surface flag 1 on the outermost layer.

    re_n: radius (m) of the outward normal n_out = -sum_j x_ij w(r_ij, re_n) / r_ij
    over active neighbours; r_cone: reach (m) of the scan cone.  Outer: n_out != 0
    and no active neighbour j with r_ij < r_cone and x_ij . n_out > cos(45 deg)
    r_ij |n_out|.  normal_i = n_out / |n_out| (unit) for outer particles, else 0.
    """
    for i in pos:
        flag = 0
        unit = ti.Vector([0.0, 0.0])
        if (kind[i] == FLUID or kind[i] == WALL) and surface[i] == 1:
            g = ti.Vector([0.0, 0.0])
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r_ij = x_ij.norm()
                if kind[j] != DEACTIVATED and r_ij > 0.0:
                    g += x_ij * (w(r_ij, re_n, wk) / r_ij)
            g_norm = g.norm()
            if g_norm > 0.0:
                n_out = -g / g_norm
                flag = 1
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r_ij = x_ij.norm()
                    if kind[j] != DEACTIVATED and r_ij < r_cone and x_ij.dot(n_out) > COS_CONE * r_ij:
                        flag = 0
                if flag == 1:
                    unit = n_out
        outer[i] = flag
        normal[i] = unit


@kernel
def surface_tension_force(pos: ti.template(), kind: ti.template(), outer: ti.template(), start: ti.template(),
                          nbr: ti.template(), r_st: float, sigma: float, force: ti.template(),
                          partners: ti.template()):
    """force_i = sigma kappa_i (|p2 - p1| / 2) n_i (N/m, per unit depth) for fluid outer particles.

    outer: the flags of ``outer_layer``; r_st: partner search radius (m);
    sigma: N/m.  partners_i = the number of partners found (-1 for particles
    that are not fluid outer particles).  Paper eqs. 8 to 12 ([our reading of
    paper III.2]; Himeno and Watanabe 1999).
    """
    for i in pos:
        f = ti.Vector([0.0, 0.0])
        count = -1
        if kind[i] == FLUID and outer[i] == 1:
            count = 0
            r2_st = r_st * r_st
            best = -1.0
            j1, j2 = -1, -1
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                if outer[j] == 1 and x_ij.dot(x_ij) <= r2_st:
                    count += 1
                    # pair j with every later partner q: keep the farthest pair,
                    # the first one in list order on ties (strict >)
                    for kq in range(k + 1, start[i + 1]):
                        q = nbr[kq]
                        x_iq = pos[q] - pos[i]
                        if outer[q] == 1 and x_iq.dot(x_iq) <= r2_st:
                            x_jq = pos[q] - pos[j]
                            d2 = x_jq.dot(x_jq)
                            if d2 > best:
                                best = d2
                                j1, j2 = j, q
            if count >= 2:
                p1, p2 = pos[j1], pos[j2]
                x_im = 0.5 * (p1 + p2) - pos[i]
                dist = x_im.norm()
                if dist > 0.0:
                    kappa = circle_curvature(p1, pos[i], p2)
                    f = (sigma * kappa * 0.5 * (p2 - p1).norm() / dist) * x_im
        force[i] = f
        partners[i] = count


@kernel
def spread_weights(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(),
                   force: ti.template(), normal: ti.template(), r_s: float, cos_in: float,
                   wsum: ti.template()):
    """wsum_i = 1 + sum_j w_s(r_ij) over fluid j beneath i, for particles with a force; else 0.

    r_s: spreading radius (m); cos_in: cosine of the half-angle of the inward cone."""
    for i in pos:
        ws = 0.0
        if kind[i] == FLUID and force[i].norm() > 0.0:
            ws = 1.0
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r_ij = x_ij.norm()
                if kind[j] == FLUID and beneath(x_ij, r_ij, normal[i], cos_in):
                    ws += w_spread(r_ij, r_s)
        wsum[i] = ws


@kernel
def spread_force(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(),
                 force: ti.template(), normal: ti.template(), wsum: ti.template(), r_s: float, cos_in: float,
                 inv_mass: float, st_acc: ti.template()):
    """st_acc_j = sum_i force_i w_s(r_ij) / (wsum_i rho A_cell) over i = j and i beneath-related (m/s^2).

    Gathers, for every fluid particle j, its own share (weight 1) and the
    shares of the neighbours i it lies beneath.  inv_mass = 1/(rho A_cell)
    (m/kg, per unit depth)."""
    for j in pos:
        a = ti.Vector([0.0, 0.0])
        if kind[j] == FLUID:
            if wsum[j] > 0.0:
                a += force[j] / wsum[j]
            for k in range(start[j], start[j + 1]):
                i = nbr[k]
                if wsum[i] > 0.0:
                    x_ij = pos[j] - pos[i]
                    r_ij = x_ij.norm()
                    if beneath(x_ij, r_ij, normal[i], cos_in):
                        a += force[i] * (w_spread(r_ij, r_s) / wsum[i])
            a *= inv_mass
        st_acc[j] = a


# -- st_model = csf: continuum surface force on the colour field (Brackbill et al. 1992; Morris 2000) -----

@ti.func
def w_csf(r, h):
    """Wendland C2 shape (dimensionless), (1 - q)^4 (1 + 4 q) for q = r / h < 1 (r, h in m); the 2D kernel
    is 7 / (pi h^2) times it (unit integral; Wendland 1995)."""
    out = 0.0
    q = r / h
    if q < 1.0:
        out = (1.0 - q) ** 4 * (1.0 + 4.0 * q)
    return out


@ti.func
def dw_csf(r, h):
    """d w_csf / dr (1/m): -20 q (1 - q)^3 / h for q = r / h < 1."""
    out = 0.0
    q = r / h
    if q < 1.0:
        out = -20.0 * q * (1.0 - q) ** 3 / h
    return out


@kernel
def csf_colour_gradient(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(),
                        h: float, area: float, g_min: float, grad_c: ti.template(), normal: ti.template()):
    """grad_c_i = sum_j A0 grad_i W(x_i - x_j) (1/m; W = Wendland C2 of support h, unit integral), pointing
    into the fluid; normal_i = -grad_c_i / |grad_c_i| (outward) where |grad_c_i| > g_min (1/m), else 0."""
    alpha = 7.0 / (3.141592653589793 * h * h)
    for i in pos:
        g = ti.Vector([0.0, 0.0])
        unit = ti.Vector([0.0, 0.0])
        if kind[i] == FLUID:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                if kind[j] != DEACTIVATED:
                    x_ji = pos[i] - pos[j]
                    r = x_ji.norm()
                    if r > 0.0:
                        g += (area * alpha * dw_csf(r, h) / r) * x_ji
            if g.norm() > g_min:
                unit = -g / g.norm()
        grad_c[i] = g
        normal[i] = unit


@kernel
def csf_curvature(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(), h: float,
                  corrected: ti.template(), normal: ti.template(), kappa: ti.template()):
    """kappa_i = div n (1/m) over the neighbours with a normal; 0 where i has no normal.

    corrected = 1: the trace of grad n = A^-1 B, A = sum_j grad_i W (x_j - x_i)^T, B = sum_j grad_i W
    (n_j - n_i)^T (the kernel-gradient correction of Bonet and Lok 1999), exact for a linear n
    on any truncated stencil; corrected = 0: 2 sum_j (n_j - n_i) . grad_i W / sum_j (x_j - x_i) . grad_i W
    (Morris 2000, eq. 21), a scalar normalisation."""
    for i in pos:
        kap = 0.0
        if kind[i] == FLUID and normal[i].norm() > 0.0:
            a = ti.Matrix.zero(float, 2, 2)
            b = ti.Matrix.zero(float, 2, 2)
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                if kind[j] == FLUID and normal[j].norm() > 0.0:
                    x_ji = pos[i] - pos[j]
                    r = x_ji.norm()
                    if r > 0.0:
                        gw = (dw_csf(r, h) / r) * x_ji
                        a += gw.outer_product(-x_ji)
                        b += gw.outer_product(normal[j] - normal[i])
            if ti.static(corrected):
                det = a.determinant()
                scale = 0.5 * (a[0, 0] + a[1, 1])
                if ti.abs(det) > DET_MIN * scale * scale:
                    g = a.inverse() @ b
                    kap = g[0, 0] + g[1, 1]
            else:
                den = a[0, 0] + a[1, 1]
                if den > 0.0:
                    kap = 2.0 * (b[0, 0] + b[1, 1]) / den
        kappa[i] = kap


@kernel
def csf_force(pos: ti.template(), kind: ti.template(), start: ti.template(), nbr: ti.template(), h_s: float,
              coef: float, grad_c: ti.template(), normal: ti.template(), kappa: ti.template(),
              kappa_s: ti.template(), st_acc: ti.template()):
    """kappa_s_i = sum_j kappa_j |grad_c_j| w(r_ij, h_s) / sum_j |grad_c_j| w (1/m; j = i and the neighbours
    with a normal: the band's curvature smoothed over h_s, m); st_acc_i = coef kappa_s_i grad_c_i (m/s^2),
    coef = sigma A0 / (chi m_i)."""
    for i in pos:
        a = ti.Vector([0.0, 0.0])
        ks = 0.0
        if kind[i] == FLUID and normal[i].norm() > 0.0:
            num = kappa[i] * grad_c[i].norm()
            den = grad_c[i].norm()
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                if h_s > 0.0 and kind[j] == FLUID and normal[j].norm() > 0.0:
                    r = (pos[j] - pos[i]).norm()
                    if r > 0.0:
                        wt = grad_c[j].norm() * w_csf(r, h_s)
                        num += kappa[j] * wt
                        den += wt
            ks = num / den
            a = (coef * ks) * grad_c[i]
        kappa_s[i] = ks
        st_acc[i] = a
