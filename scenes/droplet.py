"""Droplet: a 2D drop of water held together by surface tension, no gravity, no walls.

What is simulated: a drop of area pi R^2 (R = 5 mm, 20 particles across at
l0 = 0.5 mm), initially at rest, shaped as a circle, a square (side
sqrt(pi) R) or an ellipse (semi-axes a = R / sqrt(aspect) along x,
b = R sqrt(aspect) along y), in zero gravity, at water's viscosity
(nu = 1e-6 m^2/s).  Surface tension is the continuum surface force on the
particles' colour field (st_model = csf, tmps/surface_tension.py), every
fluid particle a pressure unknown (free_surface = spp, gradient = sum), and
dt an eighth of the capillary limit.  ``--preset paper`` runs the paper's
model instead (chord force, p = 0 on the surface, p_hat = min gradient),
which needs 100 times water's viscosity: at 1e-6 that drop heats up and
breaks apart within about 0.05 s (measured; FINDINGS_drop.md).  Even at 1e-4
it heats up slowly: a square drop at R = 10 l0 rounds off by 0.04 s in every
round-off twin of the list order, but by 0.15 s two of eight twins carry
1.2-3 times the rounding's peak kinetic energy
(benchmarks/list_order_twins.py; tests/test_surface_tension.py).

What to expect (measured, benchmarks/results/free_surface/FINDINGS_csf_drop.md):
    circle   stays round and still: no particle leaves R + 3 l0, kinetic
             energy below 1 % of the surface energy sigma 2 pi R; the mean
             interior pressure approaches the 2D Laplace pressure sigma / R
             (14.55 Pa for water at R = 5 mm) at first order: +14.8 % at
             R = 10 l0, +7.2 % at 20 l0;
    square   its corners round off and it relaxes toward a circle: the
             perimeter falls by about 11 % (4 sqrt(pi) R toward 2 pi R);
    ellipse  oscillates in the n = 2 mode (elongated along y, then along x,
             ...) with omega^2 = n (n^2 - 1) sigma / (rho R^3) = 6 sigma / (rho R^3)
             (Rayleigh 1879, Lamb 1932, 2D inviscid drop), a period of 0.106 s
             for water at R = 5 mm, decaying at 4 nu / R^2 (0.16 1/s for water);
             measured omega^2 +15.8 % at R = 10 l0, +1.6 % at 30 l0 (preset
             fine), decaying at 0.4-0.5 1/s.

Run (how long: docs/performance.md, "Run times"; --dt auto is
limited by an eighth of the capillary time step sqrt(rho l0^3 / (2 pi sigma))
= 0.52 ms at l0 = 0.5 mm):
    tmps run scenes/droplet.py
    tmps run scenes/droplet.py --set shape=square
    tmps run scenes/droplet.py --preset laplace
    tmps run scenes/droplet.py --preset fine
    tmps run scenes/droplet.py --preset paper
"""

import numpy as np

from tmps import geometry as geo
from tmps.params import Param, common, with_surface_tension
from tmps.scene import layout_for, make_scene

NAME = "droplet"

# -- Parameters ---------------------------------------------------------------
PARAMETERS = {
    # re_st = 1.5 l0 (chord only): between the first (l0) and second (2 l0) neighbours along the
    # surface; at 1.0 l0 a moving surface loses its partners (measured, tests/test_surface_tension.py)
    **with_surface_tension(common(g=0.0, nu=1.0e-6, t_end=0.3, l0=0.5e-3, snapshot_every=0.01,
                                  series_every=1.0e-3), re_st=1.5),
    "shape": Param("ellipse", "", "initial shape (all of area pi radius^2): circle, square or ellipse",
                   choices=("circle", "square", "ellipse")),
    "radius": Param(5.0e-3, "m", "radius R of the circle of equal area", (1.0e-4, 1.0)),
    "aspect": Param(1.15, "", "ellipse semi-axis ratio b/a (b along y); 1 = circle", (0.2, 5.0)),
    "domain_pad": Param(3.0, "R", "the domain extends this many radii beyond the drop", (0.5, 20.0)),
    "interior_depth": Param(3.0, "l0", "interior pressure: fluid farther than this inside the surface",
                            (0.0, 50.0)),
}
PRESETS = {
    "ci": {"radius": 0.02, "l0": 0.004, "t_end": 0.05},
    "laplace": {"shape": "circle"},
    "relax": {"shape": "square"},
    "fine": {"l0": 1.0e-3 / 6.0},  # R = 30 l0
    # the paper's model (III.2, eqs. 8-14, p = 0 on surface particles, p_hat = min): stable only at
    # 100 x water's viscosity; omega^2 +4 % and sigma/R +9 % at R = 30 l0 (nu = 5e-5 there)
    "paper": {"scheme": "paper2004", "nu": 1.0e-4},
}


def build(p):
    # -- Geometry -------------------------------------------------------------
    # centred on a lattice point, so the initial drop is mirror-symmetric in x and y
    h = geo.row_pitch(p.lattice, p.l0)
    xc, yc = (0.25 * p.l0 if p.lattice == "staggered" else 0.5 * p.l0), 0.5 * h
    R = p.radius
    if p.shape == "circle":
        ax, ay = R, R
        region = geo.Ellipse(xc, yc, ax, ay)
    elif p.shape == "ellipse":
        ax, ay = R / np.sqrt(p.aspect), R * np.sqrt(p.aspect)
        region = geo.Ellipse(xc, yc, ax, ay)
    else:  # square of side sqrt(pi) R
        ax = ay = 0.5 * np.sqrt(np.pi) * R
        region = geo.Box(xc - ax, yc - ay, xc + ax, yc + ay)
    lay = layout_for(p)
    lay.fluid.append(region)
    particles = lay.build()
    pad = max(ax, ay) + p.domain_pad * R
    domain = geo.Box(xc - pad, yc - pad, xc + pad, yc + pad)

    # -- Physics --------------------------------------------------------------
    rho, sigma = p.rho, p.sigma
    omega2 = 6.0 * sigma / (rho * R**3)  # 1/s^2, n = 2 capillary mode (Rayleigh, Lamb)
    def laplace_pressure(pos):
        """sigma / R (Pa): the 2D Laplace pressure inside a circular drop (interior value)."""
        return np.full(len(pos), sigma / R)

    exact_pressure = laplace_pressure if p.shape == "circle" else None

    # -- Numerics -------------------------------------------------------------
    # velocity scale for the Courant floor: the capillary velocity sqrt(sigma / (rho R)) (m/s)
    u_ref = float(np.sqrt(sigma / (rho * R))) if sigma > 0 else 0.0
    n_sectors = max(8, int(round(2.0 * np.pi * R / p.l0)))

    # -- Outputs --------------------------------------------------------------
    def boundary(x):
        """Boundary polygon (m, (K, 2), counter-clockwise) of fluid positions x (m).

        The plane around the centroid is cut into n_sectors = 2 pi R / l0 equal
        angular sectors; each non-empty sector contributes its farthest particle.
        Independent of the surface flags; valid for star-shaped drops."""
        d = x - x.mean(axis=0)
        th = np.arctan2(d[:, 1], d[:, 0])
        r2 = np.einsum("ij,ij->i", d, d)
        sector = np.minimum((th + np.pi) / (2 * np.pi) * n_sectors, n_sectors - 1).astype(int)
        order = np.lexsort((r2, sector))  # by sector, then by radius: last of each sector is farthest
        last = np.r_[sector[order][1:] != sector[order][:-1], True]
        return x[order[last]]

    def observables(s):
        """Drop diagnostics from the host state (SI units), one series.csv column each:
        interior_pressure (Pa): mean p of fluid farther than interior_depth l0 from
            the boundary polygon's vertices;
        perimeter (m): length of the closed boundary polygon (see ``boundary``);
        deformation: (<x'^2> - <y'^2>) / (<x'^2> + <y'^2>), x' = x - centroid,
            signed n = 2 mode (about (a - b) / R for an ellipse close to a circle);
        mode2_amplitude (m): R_eq deformation / 2 with R_eq = sqrt(2 (<x'^2> + <y'^2>)),
            about (a - b) / 2 (positive when elongated along x);
        outer_radius (m): the largest fluid distance from the centroid (a drop that
            throws particles shows it; one that leaves the domain passed 3 R first)."""
        fluid = s["kind"] == geo.FLUID
        x, pr = s["pos"][fluid], s["p"][fluid]
        if len(x) < 3:  # the drop has left the domain (a broken-up run): nothing to measure
            return {k: float("nan") for k in ("interior_pressure", "perimeter", "deformation", "mode2_amplitude",
                                              "outer_radius")}
        b = boundary(x)
        perimeter = float(np.sum(np.linalg.norm(np.roll(b, -1, axis=0) - b, axis=1)))
        from scipy.spatial import cKDTree

        depth, _ = cKDTree(b).query(x)
        inner = depth > p.interior_depth * p.l0
        d = x - x.mean(axis=0)
        ixx, iyy = np.mean(d[:, 0] ** 2), np.mean(d[:, 1] ** 2)
        deformation = float((ixx - iyy) / (ixx + iyy))
        return {"interior_pressure": float(np.mean(pr[inner])) if inner.any() else float("nan"),
                "perimeter": perimeter,
                "deformation": deformation,
                "mode2_amplitude": float(0.5 * np.sqrt(2.0 * (ixx + iyy)) * deformation),
                "outer_radius": float(np.sqrt(np.max(np.einsum("ij,ij->i", d, d))))}

    def error_metric(series, ref):
        """tmps bench's metric.  circle: |mean interior pressure over the second half
        of the run - sigma/R| / (sigma/R); other shapes: RMS difference of the n = 2
        amplitude to the reference run, relative to the reference's largest amplitude."""
        t = series["t"]
        if p.shape == "circle":
            late = t >= 0.5 * t[-1]
            return {"error": float(abs(np.nanmean(series["interior_pressure"][late]) - sigma / R) / (sigma / R))}
        tr, ar = ref["t"], ref["mode2_amplitude"]
        m = tr <= t[-1] + 1e-12
        diff = np.interp(tr[m], t, series["mode2_amplitude"]) - ar[m]
        return {"error": float(np.sqrt(np.mean(diff**2)) / np.max(np.abs(ar)))}

    predictions = {"laplace_pressure_pa": sigma / R,  # 2D Laplace pressure of a circular drop
                   "mode2_omega2_1_s2": omega2,  # n = 2 capillary mode, inviscid
                   "mode2_period_s": float(2.0 * np.pi / np.sqrt(omega2)) if omega2 > 0 else float("inf"),
                   "mode2_damping_rate_1_s": 4.0 * p.nu / R**2}  # 2 n (n - 1) nu / R^2 (Lamb 1932, 2D)
    return make_scene(NAME, vars(p), particles, domain=domain, observables=observables,
                      exact_pressure=exact_pressure, u_ref=u_ref, predictions=predictions,
                      error_metric=error_metric,
                      info={"semi_axes": [ax, ay], "centre": [xc, yc],
                            # frames: 0 to 2 sigma/R rounded up to 5 Pa (30 Pa for water at R = 5 mm)
                            "p_range_pa": [0.0, float(5.0 * np.ceil(2.0 * sigma / R / 5.0)) if sigma > 0 else 100.0]})
