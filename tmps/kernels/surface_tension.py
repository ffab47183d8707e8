"""Surface tension (paper III.2, eqs. 8 to 14 as restored in NOTES.md; after
Himeno and Watanabe 1999).

For every FLUID particle i judged at the free surface:

    partners   the other surface particles j (fluid or pressure wall, surface
               flag 1) with |x_ij| <= r_st (r_st = re_st l0; paper: one
               diameter).  Fewer than two partners: no force.
    p1, p2     the two partners farthest apart from each other (eq. 9; with
               exactly two partners, those two).  Ties keep the first pair in
               neighbour-list order (the list order is deterministic).
    m          = (p1 + p2) / 2, their midpoint (eq. 10)
    n          = (m - x_i) / |m - x_i|, the unit normal toward m (eq. 11)
    kappa      = 4 A(p1, x_i, p2) / (|p1 - x_i| |p2 - x_i| |p2 - p1|), the
               curvature of the circle through the three points (1/m; 0 when
               they are collinear) (eq. 12)
    F_i        = sigma kappa (|p2 - p1| / 2) n, per unit depth (N/m) (eqs. 8, 13)
    a_i        = F_i / (rho A_cell), A_cell the area one particle stands for

so |F_i| = sigma sin(angle p1 x_i p2): on a circle of radius R with surface
spacing s it is sigma s / R, the Laplace pressure sigma / R on the arc s the
particle stands for.  The cos(theta) projection of eqs. 13 and 14 (a wall
contact angle) is not applied [our reading, NOTES.md].

The partner test includes a relative round-off allowance of 1e-6 so that
lattice neighbours at exactly r_st (re_st = 1 on the initial lattice) count.
Every particle writes only itself: no atomics, the result is deterministic.
"""

import taichi as ti

FLUID, WALL = 0, 1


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


@ti.func
def is_partner(kind_j, surface_j):
    """A surface particle that can be a partner: fluid or pressure wall with surface flag 1."""
    return (kind_j == FLUID or kind_j == WALL) and surface_j == 1


@ti.kernel
def surface_tension_acceleration(pos: ti.template(), kind: ti.template(), surface: ti.template(),
                                 start: ti.template(), nbr: ti.template(), r_st: float, sigma: float,
                                 inv_mass: float, acc: ti.template(), st_acc: ti.template(),
                                 partners: ti.template()):
    """acc_i += a_i = sigma kappa_i (|p2 - p1|/2) n_i / (rho A_cell) for fluid surface particles.

    r_st: partner search radius (m); sigma: N/m; inv_mass = 1/(rho A_cell)
    (m/kg, per unit depth).  Also writes st_acc_i = a_i (m/s^2) and
    partners_i = the number of partners found (-1 for particles that are not
    fluid surface particles).  Paper eqs. 8 to 14 (NOTES.md; Himeno and
    Watanabe 1999).
    """
    for i in pos:
        a = ti.Vector([0.0, 0.0])
        count = -1
        if kind[i] == FLUID and surface[i] == 1:
            count = 0
            r2_st = r_st * r_st
            best = -1.0
            j1, j2 = -1, -1
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                x_ij = pos[j] - pos[i]
                if is_partner(kind[j], surface[j]) and x_ij.dot(x_ij) <= r2_st:
                    count += 1
                    # pair j with every later partner q: keep the farthest pair,
                    # the first one in list order on ties (strict >)
                    for kq in range(k + 1, start[i + 1]):
                        q = nbr[kq]
                        x_iq = pos[q] - pos[i]
                        if is_partner(kind[q], surface[q]) and x_iq.dot(x_iq) <= r2_st:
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
                    a = (sigma * kappa * 0.5 * (p2 - p1).norm() * inv_mass / dist) * x_im
        st_acc[i] = a
        partners[i] = count
        acc[i] += a
