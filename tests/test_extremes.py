"""Stability at the extremes: each run either stays stable or stops with the
documented error, keeping its outputs."""

import json
import math

import numpy as np
import pytest

from tmps import geometry as geo
from tmps.kinds import DEACTIVATED
from tmps.kinds import FLUID as FLUID_KIND
from tmps.outputs.series import read_series
from tmps.outputs.snapshots import list_snapshots, load_snapshot
from tmps.params import COMMON, resolve
from tmps.runner import run
from tmps.scene import GeometryError, layout_for, load_scene, make_scene
from types import SimpleNamespace


def manifest(out):
    return json.loads((out / "manifest.json").read_text())


def fluid_inside(snap, x0, x1, y0, l0=0.0):
    """Every fluid disc (centre within l0/2 of the faces) is inside the walls x0, x1 and floor y0."""
    f = snap["pos"][snap["kind"] == geo.FLUID]
    h = 0.5 * l0
    return bool(np.all(f[:, 0] > x0 - h) and np.all(f[:, 0] < x1 + h) and np.all(f[:, 1] > y0 - h))


@pytest.mark.slow
def test_fixed_dt_far_above_cfl_stops_with_a_clear_error_and_keeps_outputs(scenes_dir, tmp_path):
    scene = load_scene(scenes_dir / "hydrostatic.py", overrides={"l0": 4e-3, "dt": 0.05, "t_end": 2.0})
    res = run(scene, tmp_path, progress=False)
    assert res.status == "failed"
    m = manifest(tmp_path)
    assert m["status"] == "failed" and "dt" in m["reason"]
    assert ("Courant" in m["reason"]) or ("NaN" in m["reason"]) or ("collapsed" in m["reason"])
    assert len(read_series(tmp_path / "series.csv")["t"]) >= 2  # flushed, incl. the failing step
    last = load_snapshot(list_snapshots(tmp_path)[-1])
    assert float(last["t"]) == pytest.approx(m["t"])  # final snapshot at the failure
    assert (tmp_path / "checkpoint" / "state.npz").exists()


@pytest.mark.slow
def test_adaptive_dt_at_courant_limit_through_first_rise_is_stable(scenes_dir, tmp_path):
    """Courant number 1 (the parameter's upper bound) through the pipe's first rise (0.25 s)."""
    scene = load_scene(scenes_dir / "pipe_in_tank.py",
                       overrides={"l0": 2e-3, "courant": 1.0, "t_end": 0.25, "snapshot_every": 0.25})
    res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    s = read_series(tmp_path / "series.csv")
    assert s["column_length"].max() > scene.info["column_length_eq"]  # it did rise past the tank level
    assert manifest(tmp_path)["warnings"]["left_domain"] == 0


@pytest.mark.slow
def test_zero_viscosity_still_tank_is_stable(scenes_dir, tmp_path):
    scene = load_scene(scenes_dir / "hydrostatic.py", overrides={"l0": 4e-3, "nu": 0.0, "t_end": 0.5})
    res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    s = read_series(tmp_path / "series.csv")
    # measured 0.0063 sqrt(g H); the limit 0.01 (the hydrostatic scene's figure) is 1.6x
    assert s["max_speed"][s["t"] > 0.2].max() < 0.01 * math.sqrt(9.81 * 0.07)


@pytest.mark.slow
def test_very_fine_l0_in_a_tiny_tank_runs(scenes_dir, tmp_path):
    """l0 = 0.1 mm in a 5 mm x 3 mm tank: 1,500 fluid particles, dt ~ 2e-5 s."""
    scene = load_scene(scenes_dir / "hydrostatic.py",
                       overrides={"l0": 1e-4, "width": 5e-3, "depth": 3e-3, "t_end": 2e-3})
    res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    assert fluid_inside(load_snapshot(list_snapshots(tmp_path)[-1]), 0.0, 5e-3, 0.0)


def test_two_or_three_particles_across_the_pipe_are_refused(scenes_dir):
    for across in (2, 3):
        with pytest.raises(GeometryError, match="particles across the pipe"):
            load_scene(scenes_dir / "pipe_in_tank.py",
                       overrides={"l0": 2e-3, "pipe_width": across * 2e-3})


def test_pipe_wall_thinner_than_interaction_radius_is_refused(scenes_dir):
    with pytest.raises(GeometryError, match="thinner than the largest interaction radius"):
        load_scene(scenes_dir / "pipe_in_tank.py", overrides={"l0": 2e-3, "pipe_wall": 3e-3})


def falling_drop_scene(speed):
    """A 20 mm disc of water 10 mm above the floor of a 60 mm tank, thrown down at ``speed`` m/s."""
    vals = resolve(COMMON, {"l0": 2e-3, "t_end": 0.06, "snapshot_every": 0.01})
    p = SimpleNamespace(**vals)
    lay = layout_for(p)
    geo.tank(lay, 0.06, 0.06, lay.wall_thickness)
    lay.fluid.append(geo.Ellipse(0.03, 0.02, 0.01, 0.01))
    parts = lay.build()
    parts.vel[parts.kind == geo.FLUID] = (0.0, -speed)
    return make_scene("falling_drop", vals, parts, geo.Box(0.0, 0.0, 0.06, 0.12), u_ref=speed)


@pytest.mark.slow
def test_drop_hitting_the_floor_at_high_speed_does_not_pass_through(tmp_path):
    """5 m/s onto the floor: the splash may leave over the walls' top (y = 60 mm),
    never through a wall or the floor."""
    scene = falling_drop_scene(speed=5.0)
    res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    for f in list_snapshots(tmp_path):
        z = load_snapshot(f)
        assert fluid_inside(z, 0.0, 0.06, 0.0, l0=2e-3)
        gone = z["pos"][z["kind"] == DEACTIVATED]
        assert np.all(gone[:, 1] > 0.06)  # departures went over the top
    # (the loop above passes when nothing left the domain; the deactivation itself
    # is checked by test_fluid_leaving_the_domain_is_deactivated_counted_and_frozen)


# -- deactivation (stage 7) ---------------------------------------------------------
THROW_L0 = 1e-3
THROW_DT = 1e-4  # s; 4 m/s moves 0.4 l0 per step (Courant 0.4)


def thrown_particle_scene(**values):
    """A still 10 x 6 mm block, no gravity, whose top-middle particle is thrown up at 4 m/s.

    The domain is the block's bounding box plus 2 l0 (tests/helpers.py), so the
    particle crosses its top plus l0/2 after about 7 steps."""
    from helpers import lattice_block, scene_from_particles

    p = lattice_block("staggered", THROW_L0, 0.010, 0.006)
    top = int(np.argmax(p.pos[:, 1] - 1e-3 * np.abs(p.pos[:, 0] - 0.005)))
    p.vel[top] = (0.0, 4.0)
    return scene_from_particles(p, l0=THROW_L0, g=0.0, dt=THROW_DT, **values), top


@pytest.mark.slow
def test_fluid_leaving_the_domain_is_deactivated_counted_and_frozen():
    """The thrown particle becomes DEACTIVATED on the step that takes it past the
    domain (plus l0/2), that step's StepStats.left_domain counts it (and no other
    step's), and from then on no stage moves it: position and velocity stay
    bit for bit, and it no longer counts in max_speed."""
    from tmps.stepper import Solver

    scene, top = thrown_particle_scene()
    solver = Solver(scene)
    solver.initialise()
    d, h = scene.domain, 0.5 * THROW_L0
    left, frozen = [], None
    for step in range(20):
        stats = solver.step(THROW_DT)
        z = solver.state.host()
        left.append(stats.left_domain)
        y = z["pos"][top, 1]
        if frozen is None:
            if z["kind"][top] == DEACTIVATED:
                assert stats.left_domain == 1 and y > d.y1 + h  # deactivated outside, on this step
                assert stats.max_speed < 0.01  # the rest of the block is (nearly) still; 4 m/s no longer counts
                frozen = (z["pos"][top].copy(), z["vel"][top].copy(), step)
            else:
                assert z["kind"][top] == FLUID_KIND and y <= d.y1 + h
                assert stats.max_speed > 3.9  # the thrown particle, still fluid
        else:
            assert z["kind"][top] == DEACTIVATED
            assert np.array_equal(z["pos"][top], frozen[0]) and np.array_equal(z["vel"][top], frozen[1])
    assert frozen is not None, "the particle never left the domain"
    assert 5 <= frozen[2] <= 8  # ~2.5 l0 at 0.4 l0 per step
    assert sum(left) == 1  # counted once, on its step
    others = np.arange(len(z["kind"])) != top
    assert np.array_equal(z["kind"][others], scene.particles.kind[others])  # nobody else changed kind


@pytest.mark.slow
def test_a_deactivated_particle_is_in_no_neighbour_list_after_its_step():
    from tmps.stepper import Solver

    scene, top = thrown_particle_scene()
    solver = Solver(scene)
    solver.initialise()
    for _ in range(12):  # deactivated at step 7 (above), then 5 more steps of a still block
        solver.step(THROW_DT)
    assert solver.state.kind.to_numpy()[top] == DEACTIVATED
    kind = solver.state.kind.to_numpy()
    holders = [i for i, lst in enumerate(solver.nl.host_lists()) if kind[i] != DEACTIVATED and top in lst]
    assert holders == []


@pytest.mark.slow
def test_run_manifest_counts_the_particles_that_left_the_domain(tmp_path):
    """Through the runner: a RuntimeWarning names the departure, the run finishes,
    and manifest.json's warnings.left_domain is 1; the last snapshot has it DEACTIVATED."""
    scene, top = thrown_particle_scene(t_end=1.5e-3, snapshot_every=0.0)
    with pytest.warns(RuntimeWarning, match="1 particles left the domain"):
        res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    assert manifest(tmp_path)["warnings"]["left_domain"] == 1
    last = load_snapshot(list_snapshots(tmp_path)[-1])
    assert last["kind"][top] == DEACTIVATED and np.sum(last["kind"] == DEACTIVATED) == 1


@pytest.mark.slow
def test_dam_break_hitting_the_corner_does_not_pass_through(scenes_dir, tmp_path):
    scene = load_scene(scenes_dir / "dam_break.py", overrides={"l0": 4e-3, "t_end": 0.35, "snapshot_every": 0.05})
    res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    assert manifest(tmp_path)["warnings"]["left_domain"] == 0
    L = scene.values["tank_length"]
    for f in list_snapshots(tmp_path):
        assert fluid_inside(load_snapshot(f), 0.0, L, 0.0, l0=4e-3)
    assert read_series(tmp_path / "series.csv")["surge_front"].max() > 0.98 * L  # it did reach the corner


@pytest.mark.slow
def test_still_tank_for_5_s_stays_still_gains_no_energy_and_keeps_its_pressure(scenes_dir, tmp_path):
    """The free-surface study's still-tank targets at the CI resolution l0 = 4 mm (the
    study at 2 and 1 mm is benchmarks/free_surface_study.py): u_max after 0.2 s below
    0.01 sqrt(g H), the kinetic energy at 5 s at most 10 times its value at 0.25 s,
    no particle lost, and the total energy never above its initial value."""
    scene = load_scene(scenes_dir / "hydrostatic.py", overrides={"l0": 4e-3, "t_end": 5.0, "snapshot_every": 1.0})
    res = run(scene, tmp_path, progress=False)
    assert res.status == "finished", res.reason
    rho, g = scene.values["rho"], scene.values["g"]
    area = geo.cell_area(scene.values["lattice"], scene.values["l0"])
    energies = []
    for f in list_snapshots(tmp_path):
        z = load_snapshot(f)
        fl = z["kind"] == geo.FLUID
        energies.append(0.5 * rho * area * np.sum(z["vel"][fl] ** 2) + rho * g * area * np.sum(z["pos"][fl, 1]))
        assert fluid_inside(z, 0.0, scene.values["width"], 0.0)
        assert fl.sum() == scene.particles.counts()["fluid"]
    energies = np.array(energies)
    # no net energy input: the settling lattice releases potential energy
    assert np.all(energies[1:] < energies[0])
    s = read_series(tmp_path / "series.csv")
    t, ke = s["t"], s["kinetic_energy"]
    H = scene.info["filled_depth"]
    # measured 0.0079 m/s against 0.0082 (free_surface = spp, gradient = sum; 0.1 m/s with the
    # paper's dirichlet and pmin): the acceptance limit itself
    assert s["max_speed"][t > 0.2].max() < 0.01 * np.sqrt(g * H)
    # measured KE 5.8e-6 J/m at 0.25 s and 1.8e-9 J/m at 5 s: it decays (the paper's model grew to 6e-4)
    assert ke[-1] <= 10 * ke[np.searchsorted(t, 0.25)]
    # pressure RMS error over the last second: measured 1.26 % of rho g H at this resolution
    # (0.58 % at 2 mm); 1.6x for platform spread
    assert np.mean(s["pressure_rms_error"][t >= t[-1] - 1.0]) < 0.02 * rho * g * H
