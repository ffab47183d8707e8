"""Hydrostatic tank (scenes/hydrostatic.py): pressure rho g (H - y), water at rest.

l0 = 2 mm, 0.5 s simulated, averaged over t >= 0.2 s (after the lattice has
settled under gravity).  Limits: the value measured on the 2-core x86-64 CI
machine (Taichi 1.7.4) with the margin stated next to each; the first
acceptance figures (RMS 5 %, bottom row 3 %) are far looser.
"""

import numpy as np
import pytest

from tmps import geometry as geo
from tmps.outputs.series import read_series
from tmps.outputs.snapshots import list_snapshots, load_snapshot
from tmps.runner import run
from tmps.scene import load_scene

T_AVG = 0.2


def run_tank(tmp_path_factory, scenes_dir, lattice):
    scene = load_scene(scenes_dir / "hydrostatic.py",
                       overrides={"l0": 2e-3, "lattice": lattice, "t_end": 0.5, "snapshot_every": 0.02})
    out = tmp_path_factory.mktemp(f"hydro_{lattice}")
    res = run(scene, out, progress=False)
    assert res.status == "finished", res.reason
    snaps = [load_snapshot(f) for f in list_snapshots(out)]
    return scene, out, snaps


@pytest.fixture(scope="module")
def staggered(tmp_path_factory, scenes_dir):
    return run_tank(tmp_path_factory, scenes_dir, "staggered")


@pytest.fixture(scope="module")
def square(tmp_path_factory, scenes_dir):
    return run_tank(tmp_path_factory, scenes_dir, "square")


def late(snaps):
    return [s for s in snaps if s["t"] >= T_AVG - 1e-9]


@pytest.mark.slow
def test_hydrostatic_pressure_matches_rho_g_h(staggered):
    scene, _, snaps = staggered
    rho_g_H = scene.info["rho_g_H"]
    fluid = snaps[0]["kind"] == geo.FLUID
    p_mean = np.mean([s["p"][fluid] for s in late(snaps)], axis=0)
    pos_mean = np.mean([s["pos"][fluid] for s in late(snaps)], axis=0)
    exact = scene.exact_pressure(pos_mean)
    rms = np.sqrt(np.mean((p_mean - exact) ** 2))
    print(f"\nRMS error {rms / rho_g_H:.3%} of rho g H")
    # measured 0.57 % (spp, sum; 0.73 % with the paper's dirichlet, pmin); 2x for platform and
    # run-to-run spread
    assert rms < 0.012 * rho_g_H, f"RMS error {rms:.2f} Pa = {rms / rho_g_H:.3%} of rho g H"
    bottom = pos_mean[:, 1] < pos_mean[:, 1].min() + 0.5 * scene.numerics.l0
    assert bottom.sum() > 30
    rel = abs(p_mean[bottom].mean() - exact[bottom].mean()) / exact[bottom].mean()
    print(f"bottom-row mean off by {rel:.3%}")
    # measured 0.79 % (free_surface = spp, gradient = sum; against rho g (H_fill - y), H_fill the
    # filled depth): a systematic offset, the height at which the model's p = 0 effectively sits;
    # 2x for platform and run-to-run spread
    assert rel < 0.016, f"bottom-row mean off by {rel:.2%}"


@pytest.mark.slow
def test_hydrostatic_water_stays_at_rest(staggered):
    scene, out, snaps = staggered
    s = read_series(out / "series.csv")
    H, g = scene.values["depth"], scene.values["g"]
    settled = s["t"] >= T_AVG
    # measured 0.0062 sqrt(g H): the limit 0.01 (the scene's documented figure) is 1.6x
    assert s["max_speed"][settled].max() < 0.01 * np.sqrt(g * H)


@pytest.mark.slow
def test_hydrostatic_keeps_every_particle_in_the_tank(staggered):
    scene, _, snaps = staggered
    first, last = snaps[0], snaps[-1]
    assert len(last["kind"]) == len(first["kind"])
    assert np.array_equal(last["kind"], first["kind"])  # nobody deactivated
    fluid = last["pos"][last["kind"] == geo.FLUID]
    W = scene.values["width"]
    assert fluid[:, 0].min() > 0 and fluid[:, 0].max() < W and fluid[:, 1].min() > 0


@pytest.mark.slow
def test_paper_rule_flags_no_interior_particle_in_still_water(staggered):
    scene, _, snaps = staggered
    l0, H = scene.numerics.l0, scene.values["depth"]
    for s in late(snaps):
        fluid = s["kind"] == geo.FLUID
        deep = fluid & (s["pos"][:, 1] < H - 4 * l0)
        assert not s["surface"][deep].any()


def interior_noise(scene, snaps):
    """Time-averaged std over interior particles of p - rho g (H - y) (Pa)."""
    l0, H, W = scene.numerics.l0, scene.values["depth"], scene.values["width"]
    stds = []
    for s in late(snaps):
        x, y = s["pos"][:, 0], s["pos"][:, 1]
        inner = (s["kind"] == geo.FLUID) & (y < H - 4 * l0) & (x > 4 * l0) & (x < W - 4 * l0)
        stds.append(np.std(s["p"][inner] - scene.exact_pressure(s["pos"][inner])))
    return float(np.mean(stds))


@pytest.mark.slow
def test_staggered_lattice_is_quieter_than_square(staggered, square):
    """Paper III.3: the square lattice lets particles shift into denser packings,
    so its pressure is noisier than the staggered lattice's."""
    stag, sq = interior_noise(*staggered[::2]), interior_noise(*square[::2])
    print(f"interior pressure noise: staggered {stag:.2f} Pa, square {sq:.2f} Pa")
    assert sq > stag


def first_step_sinking(scenes_dir, **values):
    """Mean downward speed after one step from rest, over the fluid deeper than 3 l0 below the
    top row, as a fraction of g dt (free fall: 1)."""
    from tmps.stepper import Solver
    from tmps.timestep import Clock

    scene = load_scene(scenes_dir / "hydrostatic.py", overrides={"l0": 2e-3, **values})
    solver = Solver(scene)
    solver.initialise()
    dt = Clock(scene).next_dt(0.0)
    solver.step(dt)
    h = solver.state.host()
    fluid = h["kind"] == geo.FLUID
    y = h["pos"][fluid, 1]
    deep = y < y.max() - 3 * scene.values["l0"]
    return -h["vel"][fluid][deep, 1].mean() / (scene.values["g"] * dt)


@pytest.mark.slow
def test_neumann_walls_carry_the_whole_weight_in_the_first_step(scenes_dir):
    """With the walls as unknowns (wall_pressure = solve) the first step's pressure carries about
    half of gravity (measured: 0.49 g dt of sinking left); with the projection's Neumann
    condition at the walls it carries it (measured -0.003, a slight rise; FINDINGS_slow_flows.md).
    Limit 0.05: the band means at every depth and distance from the walls stay below 0.015."""
    assert abs(first_step_sinking(scenes_dir, wall_pressure="neumann")) < 0.05


def test_neumann_wall_normals_point_from_each_wall_face_into_the_fluid(scenes_dir):
    """wall_normal = wall (the tmps scheme's): each wall particle's own normal, away from its solid
    neighbours.  In the draining tank's outlet slot (a channel in the side wall) the lips' face
    particles point into the slot, the lower lip up and the upper lip down, where a fluid
    particle's single normal toward all its wall neighbours is the difference of two near-equal
    sums; the floor's face points up.  The floor's middle is mirror-symmetric, so its normal is
    exact to round-off (1e-6); the lips are shorter than two Laplacian radii, so theirs lean
    toward the open ends and are checked for pointing into the slot (|n_y| > 0.7)."""
    from tmps.kernels import pressure
    from tmps.stepper import Solver

    scene = load_scene(scenes_dir / "draining_tank.py", preset="ci", overrides={"scheme": "regularised"})
    solver = Solver(scene)
    solver.initialise()
    ps = solver.pressure
    assert ps.n_w is not None
    pressure.wall_normals(solver.state.pos, solver.state.kind, solver.nl.start, solver.nl.nbr,
                          solver.const.r_lap, ps.wk, ps.n_w)
    h, n = solver.state.host(), ps.n_w.to_numpy()
    wall = h["kind"] == geo.WALL
    x, y = h["pos"][:, 0], h["pos"][:, 1]
    v, l0 = scene.values, scene.values["l0"]
    y0, y1, xw = v["outlet_bottom"], v["outlet_bottom"] + v["outlet"], v["width"]
    in_wall = wall & (x > xw + 1.5 * l0) & (x < xw + 2.5 * l0)  # a column inside the side wall, off its faces
    lower = in_wall & (y < y0) & (y > y0 - l0)  # the lower lip's face row
    upper = in_wall & (y > y1) & (y < y1 + l0)  # the upper lip's face row
    floor = wall & (y < 0) & (y > -l0) & (x > 0.3 * xw) & (x < 0.7 * xw)
    assert lower.sum() >= 1 and upper.sum() >= 1 and floor.sum() >= 3
    assert np.all(n[lower, 1] > 0.7), n[lower]
    assert np.all(n[upper, 1] < -0.7), n[upper]
    np.testing.assert_allclose(n[floor], np.tile([0.0, 1.0], (floor.sum(), 1)), atol=1e-6)
