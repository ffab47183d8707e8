"""Surface tension (paper III.2, eqs. 8 to 14 as restored in NOTES.md; after
Himeno and Watanabe 1999).

Surface particles of the model ("outer" particles, kernel ``outer_layer``):
particles judged at the free surface (flag 1, fluid or pressure wall) that
are also on the OUTERMOST layer: no active particle lies within r_cone of i
inside the cone of half-angle 45 degrees around i's outward normal
n_out = -sum_j x_ij w(r_ij) / |x_ij| (the number-density gradient, reversed;
re = re_pnd).  [our reading, tmps] The density/quadrant judgement flags about
two layers of a free surface (n* < 0.97 n0 holds at 0.87 l0 depth on the
staggered lattice); the model needs the one chain of particles that forms
the interface, and second-layer "surface" particles would otherwise pick
partners on both sides of them and push themselves out of the fluid.  On the
staggered lattice the particle above a second-layer particle sits 30 degrees
off its normal and the chain neighbours of an outer particle 60 degrees or
more, so 45 degrees is the widest margin (a scan region in the spirit of
Marrone et al. 2010, J. Comput. Phys. 229, 3652).

Force on every FLUID outer particle i (kernel ``surface_tension_acceleration``):

    partners   the other outer particles j with |x_ij| <= r_st (r_st = re_st
               l0; paper: one diameter).  Fewer than two partners: no force.
    p1, p2     the two partners farthest apart from each other (with exactly
               two partners, those two).  Ties keep the first pair in
               neighbour-list order (the list order is deterministic).
    m          = (p1 + p2) / 2, their midpoint (eq. 9)
    n          = (m - x_i) / |m - x_i|, the unit normal toward m (eqs. 10, 11)
    kappa      = 4 A(p1, x_i, p2) / (|p1 - x_i| |p2 - x_i| |p2 - p1|), the
               curvature of the circle through the three points (1/m; 0 when
               they are collinear) (eq. 12)
    F_i        = sigma kappa (|p2 - p1| / 2) n, per unit depth (N/m) (eq. 8)
    a_i        = F_i / (rho A_cell), A_cell the area one particle stands for

so |F_i| = sigma sin(angle p1 x_i p2): on a circle of radius R with surface
spacing s it is sigma s / R, the Laplace pressure sigma / R on the arc s the
particle stands for, and summed over a closed drop the inward forces give
sigma / R.  The cos(theta) projection of eqs. 13 and 14 (a wall contact
angle) is not applied [our reading, NOTES.md].

The host passes r_st with a relative round-off allowance so that lattice
neighbours at exactly re_st l0 count.  Every particle writes only itself: no
atomics, the result is deterministic.
"""

import taichi as ti

from .weight import w

FLUID, WALL, GHOST = 0, 1, 3
COS_CONE = 0.7071067811865476  # cos 45 degrees: half-angle of the outer-layer scan cone


@ti.func
def circle_curvature(p1, x, p2):
    """Curvature (1/m) of the circle through the points p1, x, p2 (m).

    kappa = 4 A / (|p1 - x| |p2 - x| |p2 - p1|) with A the triangle's area
    (paper eq. 12 as restored in NOTES.md); 0 for collinear or coincident points.
    """
    u = p1 - x
    v = p2 - x
    twice_area = ti.abs(u[0] * v[1] - u[1] * v[0])
    den = u.norm() * v.norm() * (p2 - p1).norm()
    kappa = 0.0
    if den > 0.0:
        kappa = 2.0 * twice_area / den
    return kappa


@ti.kernel
def outer_layer(pos: ti.template(), kind: ti.template(), surface: ti.template(), start: ti.template(),
                nbr: ti.template(), re_n: float, wk: ti.template(), r_cone: float, outer: ti.template()):
    """outer_i = 1 for fluid and pressure-wall particles with surface flag 1 on the outermost layer.

    re_n: radius of the normal estimate n_out = -sum_j x_ij w(r_ij, re_n) / r_ij (m);
    r_cone: reach of the scan cone (m).  Outer: n_out != 0 and no active
    neighbour j (any kind but ghost) with r_ij < r_cone and x_ij . n_out >
    cos(45 deg) r_ij |n_out|.
    """
    for i in pos:
        flag = 0
        if (kind[i] == FLUID or kind[i] == WALL) and surface[i] == 1:
            g = ti.Vector([0.0, 0.0])
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                r_ij = x_ij.norm()
                if kind[j] != GHOST and r_ij > 0.0:
                    g += x_ij * (w(r_ij, re_n, wk) / r_ij)
            n_out = -g
            n_norm = n_out.norm()
            if n_norm > 0.0:
                flag = 1
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r_ij = x_ij.norm()
                    if kind[j] != GHOST and r_ij < r_cone and x_ij.dot(n_out) > COS_CONE * r_ij * n_norm:
                        flag = 0
        outer[i] = flag


@ti.kernel
def surface_tension_acceleration(pos: ti.template(), kind: ti.template(), outer: ti.template(),
                                 start: ti.template(), nbr: ti.template(), r_st: float, sigma: float,
                                 inv_mass: float, acc: ti.template(), st_acc: ti.template(),
                                 partners: ti.template(), mode: ti.template()):
    """acc_i += a_i = sigma kappa_i (|p2 - p1|/2) n_i / (rho A_cell) for fluid outer particles.

    outer: the flags of ``outer_layer``; r_st: partner search radius (m);
    sigma: N/m; inv_mass = 1/(rho A_cell) (m/kg, per unit depth).  Also writes
    st_acc_i = a_i (m/s^2) and partners_i = the number of partners found (-1
    for particles that are not fluid outer particles).  Paper eqs. 8 to 12
    (NOTES.md; Himeno and Watanabe 1999).
    """
    for i in pos:
        a = ti.Vector([0.0, 0.0])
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
                if ti.static(mode == 1):
                    a = sigma * inv_mass * ((p1 - pos[i]).normalized() + (p2 - pos[i]).normalized())
                elif dist > 0.0:
                    kappa = circle_curvature(p1, pos[i], p2)
                    a = (sigma * kappa * 0.5 * (p2 - p1).norm() * inv_mass / dist) * x_im
        st_acc[i] = a
        partners[i] = count
        acc[i] += a
