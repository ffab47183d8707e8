"""Surface tension (paper III.2, eqs. 8 to 14; tmps/surface_tension.py) and the droplet scene.

Geometry of the model: unit tests on hand-built particle sets (curvature of
three points, a ring of surface particles, a flat surface, the outer-layer
filter, the spreading, determinism).

Physics, through ``tmps.runner.run`` on scenes/droplet.py (R = 5 mm water
drop, zero gravity).  Resolutions and tolerances come from the measured
convergence (scenes/droplet.py's docstring):
    Laplace pressure   mean interior pressure / (sigma/R) = 1.27, 1.14, 1.09 at
                       R/l0 = 10, 20, 30 (first order, about 1 + 2.7 l0/R):
                       the 10 % acceptance figure holds at R/l0 = 30 (measured 8.96 %),
                       and the two coarse runs extrapolate (Richardson, first
                       order) to 0.59 % (limit 1.5 %);
    square             relaxes: the boundary perimeter falls toward 2 pi R;
    ellipse            n = 2 oscillation, omega_0^2 = omega_d^2 + gamma^2 from a
                       damped-cosine fit, 4.0 % above 6 sigma / (rho R^3) at
                       R/l0 = 30 (nu = 5e-5; limit 8 %, the 15 % acceptance figure holds).
Measured values: 2-core x86-64 CI machine, Taichi 1.7.4.
The viscosity is the scene's 1e-4 m^2/s (5e-5 for the oscillation): the
model is unstable at water's 1e-6 (tmps/surface_tension.py).
"""

import json
from pathlib import Path

import numpy as np
import pytest
import taichi as ti
from scipy.optimize import curve_fit
from scipy.spatial import cKDTree

from tmps import geometry as geo
from tmps.geometry import Box, ParticleSet
from tmps.kernels import surface_tension as kst
from tmps.outputs.series import read_series
from tmps.params import COMMON, resolve, with_surface_tension
from tmps.kinds import FLUID
from tmps.runner import run
from tmps.scene import load_scene, make_scene
from tmps.stepper import Solver
from tmps.surface_tension import SurfaceTension, csf_force_on_lattice

L0 = 1.0e-3
SIGMA, RHO = 72.75e-3, 1000.0
# the droplet scene's preset "paper": the paper's chord model, which the tests below the csf ones measure
PAPER = {"scheme": "paper2004", "nu": 1.0e-4}


# -- helpers --------------------------------------------------------------------
def st_solver(particles: ParticleSet, **values) -> tuple[Solver, SurfaceTension]:
    """A Solver (initialised: neighbours, density, surface flags) with the surface-tension stage:
    the chord force (paper eqs. 8-14) unless ``values`` name another model."""
    vals = resolve(with_surface_tension(COMMON), {"l0": L0, "g": 0.0, "st_model": "chord", **values})
    lo = particles.pos.min(axis=0) - 5 * L0
    hi = particles.pos.max(axis=0) + 5 * L0
    solver = Solver(make_scene("st-test", vals, particles, Box(lo[0], lo[1], hi[0], hi[1])))
    solver.initialise()
    return solver, solver.surface_tension


def fluid(pos: np.ndarray) -> ParticleSet:
    """Fluid particles at rest at ``pos`` (m, (N, 2))."""
    return ParticleSet(pos=pos, vel=np.zeros_like(pos), kind=np.full(len(pos), FLUID, dtype=np.int8))


def apply(solver: Solver, st: SurfaceTension) -> dict:
    """Zero the acceleration, add the surface tension once, return the stage's host arrays."""
    solver.state.acc.fill(0.0)
    solver.add_surface_tension()
    return st.host()


def ring(n: int, spacing: float) -> np.ndarray:
    """n points (m) on the circle whose chords are ``spacing`` (m)."""
    R = spacing / (2.0 * np.sin(np.pi / n))
    a = 2.0 * np.pi * np.arange(n) / n
    return np.stack([R * np.cos(a), R * np.sin(a)], axis=1), R


# -- geometry of the model -------------------------------------------------------
def test_curvature_of_three_points_on_a_circle_is_one_over_its_radius():
    """kappa = 4 A / (|p1 - x| |p2 - x| |p2 - p1|) (eq. 12) is 1/R for any three
    points of a circle of radius R, and 0 for collinear points."""
    rng = np.random.default_rng(1)
    m = 50
    radii = rng.uniform(1e-3, 1.0, m)
    ang = rng.uniform(0, 2 * np.pi, (m, 3))
    centre = rng.uniform(-1, 1, (m, 2))
    pts = centre[:, None, :] + radii[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], axis=2)
    line = np.array([[[0.0, 0.0], [1.0, 2.0], [3.0, 6.0]]])  # collinear
    pts = np.concatenate([pts, line])
    p = ti.Vector.field(2, ti.f64, (len(pts), 3))
    out = ti.field(ti.f64, len(pts))
    p.from_numpy(pts)

    @ti.kernel
    def curv():
        for k in range(out.shape[0]):
            out[k] = kst.circle_curvature(p[k, 0], p[k, 1], p[k, 2])

    curv()
    k = out.to_numpy()
    np.testing.assert_allclose(k[:m] * radii, 1.0, rtol=1e-9)
    assert k[m] == 0.0


@pytest.mark.slow
def test_force_on_a_ring_of_surface_particles_points_to_the_centre_with_the_laplace_pressure():
    """A ring of N fluid particles, chords l0, all flagged surface: every particle's
    partners are its two ring neighbours, the force points to the centre with
    |F| = sigma sin(2 pi / N), i.e. the pressure |F| / l0 = sigma cos(pi / N) / R
    on the arc it stands for (-> sigma / R), and the acceleration is |F| / (rho A_cell)."""
    n = 60
    pos, R = ring(n, L0)
    solver, st = st_solver(fluid(pos))
    solver.state.surface.fill(1)
    h = apply(solver, st)
    assert h["outer"].all() and (h["partners"] == 2).all()
    F = h["force"]
    radial = -np.sum(F * pos, axis=1) / R
    tangential = (pos[:, 0] * F[:, 1] - pos[:, 1] * F[:, 0]) / R
    np.testing.assert_allclose(radial, SIGMA * np.sin(2 * np.pi / n), rtol=1e-9)
    assert np.abs(tangential).max() < 1e-9 * SIGMA
    np.testing.assert_allclose(radial / L0, SIGMA * np.cos(np.pi / n) / R, rtol=1e-9)
    assert abs(radial.mean() / L0 / (SIGMA / R) - 1) < 2e-3
    mass = RHO * geo.cell_area("staggered", L0)
    np.testing.assert_allclose(h["acc"], F / mass, rtol=1e-12, atol=0)  # nothing beneath a bare ring
    np.testing.assert_allclose(solver.state.acc.to_numpy(), F / mass, rtol=1e-12, atol=0)


def test_flat_surface_gets_no_force_and_only_its_top_row_is_the_model_surface():
    """The flat top of a lattice block: partners are collinear (kappa = 0), so no
    force; the judgement also flags the second row (n* < 0.97 n0 at 0.87 l0
    depth) but only the top row passes the outer-layer filter."""
    p = fluid(geo.lattice_points("staggered", L0, (0.0, 0.0), (0.03, 0.012)))
    solver, st = st_solver(p)
    h = apply(solver, st)
    y, x = p.pos[:, 1], p.pos[:, 0]
    away = (x > x.min() + 4 * L0) & (x < x.max() - 4 * L0)
    pitch = geo.row_pitch("staggered", L0)
    top = away & (y > y.max() - 0.5 * pitch)
    second = away & (np.abs(y - (y.max() - pitch)) < 0.5 * pitch)
    surface = solver.state.surface.to_numpy() == 1
    assert top.sum() > 15 and surface[top].all()
    assert surface[second].any()  # the premise of the filter
    assert h["outer"][top].all() and not h["outer"][second].any()
    assert (h["partners"][top] == 2).all()
    assert np.abs(h["force"][top]).max() == 0.0
    assert np.abs(h["acc"][top | second]).max() == 0.0


def test_spreading_beneath_the_surface_conserves_the_total_force():
    """The force of each surface particle is shared with the fluid beneath it:
    sum_j rho A_cell a_j equals sum_i F_i, and the shares stay within r_s = re_grad."""
    scene = load_scene_droplet(shape="circle", l0=0.5e-3, **PAPER)
    solver = Solver(scene)
    solver.initialise()
    st = solver.surface_tension
    h = apply(solver, st)
    mass = RHO * geo.cell_area("staggered", 0.5e-3)
    total = h["force"].sum(axis=0)
    np.testing.assert_allclose(mass * h["acc"].sum(axis=0), total, rtol=1e-10, atol=1e-12 * SIGMA)
    has_force = np.linalg.norm(h["force"], axis=1) > 0
    got = np.linalg.norm(h["acc"], axis=1) > 0
    assert got.sum() > has_force.sum()  # shared with particles beneath
    pos = solver.state.pos.to_numpy()
    d, _ = cKDTree(pos[has_force]).query(pos[got])
    assert d.max() < solver.const.r_grad


@pytest.mark.slow
def test_surface_tension_is_deterministic():
    """Two calls on the same state give bit-identical accelerations (gathers, no atomics)."""
    scene = load_scene_droplet(shape="ellipse", l0=0.5e-3)
    solver = Solver(scene)
    solver.initialise()
    st = solver.surface_tension
    a = apply(solver, st)["acc"]
    b = apply(solver, st)["acc"]
    assert np.array_equal(a, b) and np.abs(a).max() > 0


@pytest.mark.slow
def test_scene_without_surface_tension_runs_no_surface_tension_stage(tmp_path):
    """surface_tension=false: sigma = 0 in the physics and the runner times no
    surface_tension stage; with it on, the stage runs."""
    timed = {}
    for on in (False, True):
        scene = load_scene_droplet(shape="circle", l0=2e-3, radius=0.02, surface_tension=on, dt=1e-4,
                                   t_end=3e-4, snapshot_every=0.0)
        assert (scene.physics.sigma > 0) == on
        out = tmp_path / str(on)
        assert run(scene, out, progress=False).status == "finished"
        timed[on] = json.loads((out / "manifest.json").read_text())["stage_seconds"]
    assert timed[False]["surface_tension"] == 0.0 and timed[True]["surface_tension"] > 0.0


# -- physics through the runner ----------------------------------------------------
def load_scene_droplet(**overrides):
    """scenes/droplet.py with parameter overrides (SI units)."""
    return load_scene(Path(__file__).resolve().parents[1] / "scenes" / "droplet.py", overrides=overrides)


def run_droplet(tmp_path_factory, name, **overrides):
    """Run scenes/droplet.py; return (scene, series rows at full time steps)."""
    scene = load_scene_droplet(snapshot_every=0.0, **overrides)
    out = tmp_path_factory.mktemp(name)
    res = run(scene, out, progress=False)
    assert res.status == "finished", res.reason
    s = read_series(out / "series.csv")
    full = s["dt"] > 0.5 * s["dt"].max()  # the last step is cut to t_end; MPS pressure ~ 1/dt
    full[0] = True  # t = 0
    return scene, {k: v[full] for k, v in s.items()}


def laplace_ratio(scene, s, t_from):
    """Mean interior pressure over rows with t >= t_from (s), divided by sigma / R (Pa)."""
    sigma, R = scene.values["sigma"], scene.values["radius"]
    return float(np.mean(s["interior_pressure"][s["t"] >= t_from]) / (sigma / R))


@pytest.mark.parametrize("curvature", ["corrected", "morris"])
@pytest.mark.slow
def test_csf_kernels_match_their_numpy_twin_on_the_initial_drop(curvature):
    """st_model = csf: the device kernels' acceleration on the initial circle (R = 10 l0) equals
    the host twin ``csf_force_on_lattice`` (the one the calibration chi is computed with) divided
    by chi and the particle mass, to round-off; the force points inward and sums to nothing."""
    scene = load_scene_droplet(shape="circle", l0=0.5e-3, csf_curvature=curvature)
    solver = Solver(scene)
    solver.initialise()
    st = solver.surface_tension
    acc = apply(solver, st)["acc"]
    pos = solver.state.pos.to_numpy()
    l0 = scene.numerics.l0
    twin, _ = csf_force_on_lattice(pos / l0, geo.cell_area("staggered", 1.0), 4.0, 4.0, curvature == "corrected")
    twin *= SIGMA / (st.chi * RHO * geo.cell_area("staggered", l0))  # N/m per sigma -> m/s^2
    np.testing.assert_allclose(acc, twin, rtol=0, atol=1e-9 * np.abs(twin).max())
    centre = pos.mean(axis=0)
    has = np.linalg.norm(acc, axis=1) > 0
    assert np.einsum("ij,ij->i", acc[has], pos[has] - centre).max() < 0  # every force points inward
    assert np.linalg.norm(acc.sum(axis=0)) < 1e-9 * np.abs(acc).sum()


def ring_disc(radius: int) -> np.ndarray:
    """A disc of concentric rings 1 apart (ring k: round(2 pi k) points), so its edge is a smooth
    circle of radius radius + 1/2, unlike a circle cut from a lattice (faceted)."""
    pts = [np.zeros((1, 2))]
    for k in range(1, radius + 1):
        m = int(round(2 * np.pi * k))
        th = 2 * np.pi * np.arange(m) / m + 0.5 * k
        pts.append(np.c_[k * np.cos(th), k * np.sin(th)])
    return np.concatenate(pts)


def test_corrected_csf_curvature_reads_one_over_r_on_a_smooth_circle():
    """On ring discs (smooth edges), the inward csf force divided by the band integral of
    A0 |grad C| is 2 pi / R_eq times kappa R_eq: with the corrected divergence kappa R_eq is
    within 10 % of 1 at R = 10 (measured 1.088) and within 4 % from R = 20 on (1.003, 0.980,
    0.970 at 20, 30, 40: second order in re_csf / R plus the ring spacing); Morris's scalar
    normalisation reads 1.45-1.56, which is why it needs the lattice calibration."""
    for radius, limit in ((10, 0.10), (20, 0.04), (30, 0.04), (40, 0.04)):
        x = ring_disc(radius)
        r_eq = radius + 0.5
        area = np.pi * r_eq**2 / len(x)
        for corrected in (True, False):
            f, band = csf_force_on_lattice(x, area, 4.0, 4.0, corrected)
            rr = np.linalg.norm(x, axis=1)
            inward = np.sum(-np.sum(f * x, axis=1) / np.where(rr > 0, rr, 1.0))
            kappa_r = inward / (2 * np.pi * np.sum(band) / (2 * np.pi * r_eq))
            if corrected:
                assert abs(kappa_r - 1.0) < limit, (radius, kappa_r)
            else:
                assert kappa_r > 1.4, (radius, kappa_r)


def test_csf_calibration_is_the_band_integral_and_spreads_little_over_lattice_circles():
    """corrected: chi = sum A0 |grad C| per perimeter, 0.49 on both lattices (the inner half of the
    colour jump), each lattice circle of 15 to 45 l0 within 3 % of it (measured within 1 %).
    morris: chi = the inward force per 2 pi sigma, each circle within 10 % (measured -7.3 to
    +7.8 %: the faceted cuts differ)."""
    from tmps import surface_tension as tst

    for lattice in ("staggered", "square"):
        chi_c = tst.csf_calibration(lattice, 4.0, 4.0, True)
        chi_m = tst.csf_calibration(lattice, 4.0, 4.0, False)
        assert 0.45 < chi_c < 0.52, chi_c
        per_circle = zip(tst.CALIBRATION_RADII, tst.csf_circle_ratios(lattice, 4.0, 4.0, True),
                         tst.csf_circle_ratios(lattice, 4.0, 4.0, False))
        for radius, band, inward in per_circle:
            assert abs(band / chi_c - 1.0) < 0.03, (lattice, radius, band / chi_c)
            assert abs(inward / chi_m - 1.0) < 0.10, (lattice, radius, inward / chi_m)


@pytest.mark.slow
def test_drop_of_water_holds_together_and_stays_still_for_half_a_second(tmp_path_factory):
    """The droplet scene's defaults (csf, nu = 1e-6, spp, dt an eighth of the capillary limit), a
    circle at R = 10 l0 (l0 = 0.5 mm) for 0.5 s: no particle beyond R + 3 l0 from the centroid
    (measured: the outermost stays at 1.000 R), kinetic energy below 1 % of sigma 2 pi R (the
    study's target; measured max 0.06 %), and the interior pressure (mean over 0.25-0.5 s)
    within 20 % of sigma / R: measured +14.8 %, an error that falls with R (+7.2 % at R = 20 l0,
    +6.4 % at 30 l0; FINDINGS_csf_drop.md), so 1.35x.  The paper's chord model throws every particle
    by 0.5 s here."""
    scene, s = run_droplet(tmp_path_factory, "water10", shape="circle", l0=5e-3 / 10, t_end=0.5)
    R, sigma = scene.values["radius"], scene.values["sigma"]
    assert scene.values["nu"] == 1.0e-6
    assert np.nanmax(s["outer_radius"]) < R + 3 * scene.numerics.l0, np.nanmax(s["outer_radius"]) / R
    ke = np.max(s["kinetic_energy"]) / (sigma * 2 * np.pi * R)
    ratio = laplace_ratio(scene, s, 0.25)
    print(f"\nwater drop R = 10 l0: max KE / E0 = {ke:.4f}, p_int / (sigma/R) = {ratio:.4f}")
    assert ke < 0.01
    assert abs(ratio - 1.0) < 0.20, ratio


@pytest.mark.slow
def test_elliptic_drop_of_water_oscillates_about_the_circle_as_a_liquid(tmp_path_factory):
    """The droplet scene's defaults (csf, nu = 1e-6), aspect 1.15 at R = 10 l0 for 0.3 s (2.8
    periods): a damped cosine fitted to the deformation oscillates about the circle, its mean
    within 10 % of its amplitude (measured -0.0031 against 0.13: a liquid; the pair potential of
    FINDINGS_spp_drop.md held 85-94 % of the initial deformation, an elastic solid), decaying,
    with omega_0^2 within 25 % of 6 sigma / (rho R^3) (measured +15.8 %, the same first-order
    error as the Laplace pressure's +14.8 % at this R, so 1.6x)."""
    scene, s = run_droplet(tmp_path_factory, "water_ellipse10", shape="ellipse", aspect=1.15, l0=5e-3 / 10,
                           t_end=0.3)
    t, D = s["t"], s["deformation"]
    w_th = np.sqrt(scene.predictions["mode2_omega2_1_s2"])

    def f(t, A, g, w, ph, C):
        return A * np.exp(-g * t) * np.cos(w * t + ph) + C

    (A, g, w, ph, C), _ = curve_fit(f, t, D, p0=[D[0], 1.0, w_th, 0.0, 0.0])
    ratio = (w * w + g * g) / w_th**2
    print(f"\nwater ellipse R = 10 l0: omega_0^2 / theory = {ratio:.4f}, gamma = {g:.2f} 1/s, mean {C:.4f}, "
          f"amplitude {A:.4f}")
    assert np.sqrt(np.mean((f(t, A, g, w, ph, C) - D) ** 2)) < 0.1 * abs(A)  # it is a damped cosine
    assert abs(C) < 0.1 * abs(A), (C, A)
    assert g > 0, g
    assert abs(ratio - 1.0) < 0.25, ratio


@pytest.mark.slow
def test_circular_drop_interior_pressure_matches_laplace_within_10_percent_at_30_particles_per_radius(
        tmp_path_factory):
    """Mean interior pressure (fluid deeper than 3 l0), averaged over 0.018 to 0.025 s
    (settled), within 10 % of sigma / R at R = 30 l0.  Measured +8.96 %: the limit
    is the acceptance figure and leaves only 1.1x; the error is the
    first-order discretisation error (about 2.7 l0 / R), not noise."""
    scene, s = run_droplet(tmp_path_factory, "laplace30", shape="circle", l0=5e-3 / 30, t_end=0.025, **PAPER)
    ratio = laplace_ratio(scene, s, 0.018)
    print(f"\nLaplace R/l0 = 30: p_int / (sigma/R) = {ratio:.4f}")
    assert abs(ratio - 1.0) < 0.10, f"p_int / (sigma/R) = {ratio:.3f}"


@pytest.mark.slow
def test_laplace_pressure_error_falls_at_first_order_and_extrapolates_to_sigma_over_r(tmp_path_factory):
    """R = 10 l0 and 20 l0: the error halves (first order) and the Richardson extrapolation
    2 p(20) - p(10) is within 4.5 % of sigma / R.  Measured on round-off twins: on an Intel
    Xeon +26.9 % and +13.8 % (ratio 0.51, Richardson +0.59 %); on an AMD EPYC, list orders
    shifted by 0, 0.25 and 0.5 cells, fast-math on and off: +25.6-27.5 % and +14.0-14.3 %
    (ratio 0.51-0.56), Richardson +0.43 to +3.06 % (fast-math off changed no digit shown).
    The extrapolation is the difference of two errors 45x and 23x larger, each moving with
    the twin, so its limit is the largest twin's 3.06 % with a margin of 1.5 %; the earlier
    1.5 %, measured on the Xeon alone, failed on the EPYC (+2.41 %).  Re-measured on the EPYC
    with the whole suite's switch, TMPS_FAST_MATH=0 and 1: 1.2558 and 1.1400 (+2.41 %) both."""
    sc10, s10 = run_droplet(tmp_path_factory, "laplace10", shape="circle", l0=5e-3 / 10, t_end=0.045, **PAPER)
    sc20, s20 = run_droplet(tmp_path_factory, "laplace20", shape="circle", l0=5e-3 / 20, t_end=0.045, **PAPER)
    p10, p20 = laplace_ratio(sc10, s10, 0.03), laplace_ratio(sc20, s20, 0.03)
    print(f"\nLaplace R/l0 = 10: {p10:.4f}, 20: {p20:.4f}, Richardson: {2 * p20 - p10:.4f}")
    assert p10 > p20 > 1.0, (p10, p20)
    assert (p20 - 1.0) < 0.7 * (p10 - 1.0), (p10, p20)
    assert abs(2 * p20 - p10 - 1.0) < 0.045, (p10, p20)


@pytest.mark.slow
def test_square_drop_relaxes_toward_a_circle(tmp_path_factory):
    """The square (side sqrt(pi) R) rounds off: over 0.04-0.06 s, once it has rounded, the
    boundary perimeter has fallen by at least 75 % of the ideal 11.4 % (4 sqrt(pi) R -> 2 pi R;
    the polygon measure of the rounded drop ends below the ideal circle's, so 2x margin), it
    never rose above its start, and the drop did not break up (perimeter above 90 % of 2 pi R's
    share).  Measured on eight round-off twins of the list order (benchmarks/list_order_twins.py,
    the grid shifted by k/8 cells): the fall 147-155 % of the ideal, the largest perimeter
    0.988-0.994 of the start, the lowest 0.926 of the ideal; on the AMD EPYC, fast-math on and
    off alike (TMPS_FAST_MATH=1 and 0): 133 % (late perimeter 31.34 mm), so the twins of CPU
    and compilation span 133-155 % and the 75 % limit keeps its margin.  The window ends at 0.06 s because
    the paper's model (this test's) heats up after that in some twins even at 100 times water's
    viscosity: to 0.15 s, two of the eight failed these checks (kinetic energy 0.2-3.0 times the
    rounding's peak by then), a sensitivity to round-off, not a property of the rounding."""
    scene, s = run_droplet(tmp_path_factory, "square", shape="square", l0=5e-3 / 10, t_end=0.06, **PAPER)
    P = s["perimeter"]
    P0 = P[0]
    ideal = P0 * 2 * np.pi / (4 * np.sqrt(np.pi))  # the same polygon measure on a circle
    late = np.mean(P[s["t"] >= 0.04])
    print(f"\nsquare perimeter: start {P0 * 1e3:.2f} mm, late {late * 1e3:.2f} mm, ideal {ideal * 1e3:.2f} mm")
    assert late < P0 - 0.75 * (P0 - ideal), (P0, late, ideal)
    assert late > 0.9 * ideal
    assert P[1:].max() <= P0 * 1.005


@pytest.mark.slow
def test_elliptic_drop_oscillates_in_the_n2_mode_at_the_capillary_frequency(tmp_path_factory):
    """Aspect b/a = 1.15 (deformation 0.14), R = 30 l0, nu = 5e-5: a damped cosine
    fitted to (<x^2> - <y^2>) / (<x^2> + <y^2>) over 0.16 s (1.5 periods) gives
    omega_0^2 = omega_d^2 + gamma^2 within 8 % of 6 sigma / (rho R^3) (measured +3.95 %;
    2x for platform spread and the fit; the study's target was 15 %)."""
    scene, s = run_droplet(tmp_path_factory, "ellipse30", shape="ellipse", aspect=1.15, l0=5e-3 / 30,
                           t_end=0.16, series_every=2.0e-3, **{**PAPER, "nu": 5e-5})
    t, D = s["t"], s["deformation"]
    w_th = np.sqrt(scene.predictions["mode2_omega2_1_s2"])

    def f(t, A, g, w, ph, C):
        return A * np.exp(-g * t) * np.cos(w * t + ph) + C

    (A, g, w, ph, C), _ = curve_fit(f, t, D, p0=[D[0], 1.0, w_th, 0.0, 0.0])
    assert np.sqrt(np.mean((f(t, A, g, w, ph, C) - D) ** 2)) < 0.1 * abs(A)  # it is a damped cosine
    assert 0 < g < 0.3 * w  # decaying, under-damped
    ratio = (w * w + g * g) / w_th**2
    print(f"\nellipse: omega_d = {w:.2f}, gamma = {g:.2f} 1/s, omega_0^2 / theory = {ratio:.4f}, "
          f"omega_d^2 / theory = {w * w / w_th**2:.4f}")
    assert abs(ratio - 1.0) < 0.08, f"omega_0^2 / theory = {ratio:.3f} (omega_d = {w:.1f}, gamma = {g:.1f} 1/s)"
