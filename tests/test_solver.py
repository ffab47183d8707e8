"""The pressure equation and its conjugate-gradient solve."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from tmps import geometry as geo
from tmps.scene import layout_for, make_scene
from tmps.params import COMMON, resolve
from tmps.stepper import Solver
from tmps.kinds import DUMMY, FLUID, WALL
from types import SimpleNamespace


def small_tank(closed=False, **values):
    """A 30 x 20 mm tank of water, l0 = 1 mm; ``closed`` adds a lid (no free surface)."""
    vals = resolve(COMMON, {"l0": 1e-3, **values})
    p = SimpleNamespace(**vals)
    lay = layout_for(p)
    t = lay.wall_thickness
    inner = geo.tank(lay, 0.030, 0.020, t)
    if closed:
        lay.solid.append(geo.Box(-t, 0.020, 0.030 + t, 0.020 + t))
    lay.fluid.append(geo.Box(0.0, 0.0, 0.030, 0.020))
    return make_scene("tank", vals, lay.build(), inner)


def stepped_solver(scene, steps=2, dt=2e-4):
    solver = Solver(scene)
    solver.initialise()
    for _ in range(steps):
        solver.step(dt)
    return solver


def unknown_system(solver):
    A, b = solver.pressure.scipy()
    unk = solver.pressure.unknowns(solver.state)
    return A[unk][:, unk].tocsc(), b[unk], unk


@pytest.mark.slow
def test_pressure_matrix_is_symmetric():
    solver = stepped_solver(small_tank())
    A, _, _ = unknown_system(solver)
    assert A.shape[0] > 500
    asym = abs(A - A.T).max()
    assert asym <= 1e-12 * abs(A).max()


def test_unknowns_are_the_kernels_rule_and_leave_neumann_walls_out():
    """``PressureSystem.unknowns`` is ``pressure.is_unknown`` on the host: pressure-wall particles
    are unknowns with wall_pressure = solve and not with neumann (which needs the spp surface);
    dummies never are; with the Dirichlet surface no particle judged at the surface is."""
    for wall, surface_rule, walls_in in (("solve", "dirichlet", True), ("neumann", "spp", False)):
        solver = Solver(small_tank(wall_pressure=wall, free_surface=surface_rule))
        solver.initialise()
        unk = solver.pressure.unknowns(solver.state)
        kind, surface = solver.state.kind.to_numpy(), solver.state.surface.to_numpy() != 0
        if surface_rule == "spp":  # no particle is Dirichlet
            surface[:] = False
        assert unk.dtype == bool and not unk[kind == DUMMY].any() and not unk[surface].any()
        assert unk[(kind == FLUID) & ~surface].all()
        assert unk[(kind == WALL) & ~surface].all() if walls_in else not unk[kind == WALL].any()


# the three serial solvers: Jacobi, SSOR, and SSOR deflated by cell aggregates (the default)
SOLVERS = {"jacobi": dict(precond="jacobi"), "ssor": dict(precond="ssor", deflation=False),
           "deflated": dict(precond="ssor", deflation=True)}
PRECONDS = pytest.mark.parametrize("precond", list(SOLVERS))


@PRECONDS
@pytest.mark.slow
def test_cg_matches_spsolve_to_1e8(precond):
    solver = stepped_solver(small_tank(cg_tol=1e-12, **SOLVERS[precond]))
    A, b, unk = unknown_system(solver)
    x_ref = spla.spsolve(A, b)
    x = solver.pressure.p_solve.to_numpy()[unk]
    assert np.linalg.norm(x - x_ref) <= 1e-8 * np.linalg.norm(x_ref)
    assert solver.last.cg_residual <= 1e-11


@PRECONDS
@pytest.mark.slow
def test_cg_reports_iterations_and_true_residual(precond):
    solver = stepped_solver(small_tank(cg_tol=1e-6, **SOLVERS[precond]))
    A, b, unk = unknown_system(solver)
    x = solver.pressure.p_solve.to_numpy()[unk]
    true_res = np.linalg.norm(b - A @ x) / np.linalg.norm(b)
    assert 0 < solver.last.cg_iterations < solver.num.solver.cg_max_iter
    assert abs(true_res - solver.last.cg_residual) <= 1e-9
    assert true_res <= 1e-6 * 1.01


@PRECONDS
@pytest.mark.slow
def test_cg_stops_at_iteration_cap(precond):
    solver = stepped_solver(small_tank(cg_tol=1e-14, cg_max_iter=5, **SOLVERS[precond]), steps=1)
    assert solver.last.cg_iterations == 5
    assert solver.last.cg_residual > 1e-14


@pytest.mark.slow
def test_ssor_and_jacobi_reach_the_same_solution():
    """Both preconditioners solve the same system to the same x within the tolerance."""
    ref = stepped_solver(small_tank(cg_tol=1e-12, precond="jacobi"), steps=1)
    other = stepped_solver(small_tank(cg_tol=1e-12, precond="ssor", deflation=False), steps=1)
    x_ref, x = ref.pressure.p_solve.to_numpy(), other.pressure.p_solve.to_numpy()
    # two different iterations (measured 70 jacobi, 30 ssor): fails if precond=ssor fell back to jacobi
    assert ref.last.cg_iterations != other.last.cg_iterations
    assert max(ref.last.cg_residual, other.last.cg_residual) <= 1e-12
    # measured 2.2e-14.  Limit: the tolerance both solves were asked for (cg_tol = 1e-12),
    # 45x the measured value
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.norm(x_ref)


@pytest.mark.slow
def test_deflation_coarse_matrix_is_z_transpose_a_z():
    """The deflated solve's coarse space (kernels/linsolve_deflated.py): every unknown lies in one
    cell aggregate of side r_lap (no other row in one), A Z as stored equals the host's A Z, the
    factored band is the Cholesky factor of Z^T A Z, and the coarse cells were used (info[4])."""
    import scipy.sparse as sp

    solver = stepped_solver(small_tank(cg_tol=1e-6), steps=2)
    ps = solver.pressure
    assert ps.deflated and ps.info.to_numpy()[4] > 0
    A, _ = ps.scipy()
    unk = ps.unknowns(solver.state)
    agg = ps.coarse_agg.to_numpy()
    assert np.all(agg[unk] >= 0) and np.all(agg[~unk] == -1)
    m = int(ps.info.to_numpy()[4])
    assert agg.max() + 1 == m and len(np.unique(agg[unk])) == m  # no empty aggregate
    rows = np.flatnonzero(unk)
    Z = sp.csr_matrix((np.ones(len(rows)), (rows, agg[rows])), shape=(A.shape[0], m))
    AZ = (A @ Z).toarray()
    n_slots, cols, vals = ps.coarse_az_n.to_numpy(), ps.coarse_az_col.to_numpy(), ps.coarse_az_val.to_numpy()
    stored = np.zeros_like(AZ)
    for i in rows:
        stored[i, cols[i, :n_slots[i]]] = vals[i, :n_slots[i]]
    assert np.abs(stored - AZ).max() <= 1e-12 * np.abs(AZ).max()
    E = Z.T @ AZ
    bw = int(ps.info.to_numpy()[5])
    band = ps.coarse_band.to_numpy()[:m, :bw + 1]
    L = np.zeros((m, m))
    for k in range(bw + 1):
        L[np.arange(k, m), np.arange(0, m - k)] = band[k:, k]
    assert np.abs(L @ L.T - E).max() <= 1e-10 * np.abs(E).max()


def _pipe_on_a_shifted_grid(scenes_dir, shift=0.5):
    """The pipe at its default 1.38 mm with its domain, and so the neighbour and coarse grids,
    moved down-left by ``shift`` list cells: its fixed wall particles 4 l0 = r_lap apart then sit
    on coarse cell boundaries (found by benchmarks/list_order_twins.py)."""
    from tmps.constants import Constants
    from tmps.scene import load_scene

    scene = load_scene(scenes_dir / "pipe_in_tank.py")
    h, d = Constants.from_scene(scene).r_list, scene.domain
    scene.domain = geo.Box(d.x0 - shift * h, d.y0 - shift * h, d.x1, d.y1)
    return scene


@pytest.mark.slow
def test_coarse_cells_hold_every_matrix_pair_on_a_shifted_grid(scenes_dir, monkeypatch):
    """Every pair of the pressure matrix lies in adjacent coarse cells, so the deflation keeps its
    coarse space, also where lattice pairs exactly r_lap apart (kept by round-off, r^2 < r_lap^2)
    sit on the cells' boundaries.  With cells exactly r_lap wide (COARSE_MARGIN = 0) such a grid
    dropped the coarse space at every step (the solve took 51 iterations instead of 8.7), and then
    ran as the plain SSOR CG (with SSOR's own omega, not the deflated one's), which the step reports
    for the health check."""
    import tmps.constants
    from tmps.kernels.linsolve_deflated import CODE_BITS, FAST_MASK

    default_margin = tmps.constants.COARSE_MARGIN

    def solve_once(margin):
        monkeypatch.setattr(tmps.constants, "COARSE_MARGIN", margin)
        solver = stepped_solver(_pipe_on_a_shifted_grid(scenes_dir), steps=1, dt=2.8e-4)
        return solver, solver.pressure

    bare, ps0 = solve_once(0.0)
    assert ps0.info.to_numpy()[4] == 0 and bare.last.coarse_dropped  # the case the margin is for
    assert bare.last.cg_residual <= bare.num.solver.cg_tol  # the fallback still meets the tolerance
    # ... in the plain SSOR CG's iterations (measured: 38 both, 45 with the deflated omega 1.0; one
    # more allowed, since the two start from the warm start in other arithmetic)
    plain = stepped_solver(replace(_pipe_on_a_shifted_grid(scenes_dir),
                                   numerics=replace(bare.num, solver=replace(bare.num.solver, deflation=False))),
                           steps=1, dt=2.8e-4)
    assert bare.last.cg_iterations <= plain.last.cg_iterations + 1

    solver, ps = solve_once(default_margin)
    assert ps.info.to_numpy()[4] > 0 and not solver.last.coarse_dropped
    assert solver.last.cg_iterations < bare.last.cg_iterations / 2
    cell = ps.coarse_cell.to_numpy()
    start, n_len, cols = solver.nl.start.to_numpy(), ps.a_len.to_numpy(), ps.a_col.to_numpy()
    rows = np.flatnonzero(cell >= 0)
    i = np.repeat(rows, n_len[rows])
    j = np.concatenate([cols[start[r]:start[r] + n_len[r]] for r in rows])
    slow, fast = lambda c: c >> CODE_BITS, lambda c: c & FAST_MASK  # noqa: E731  (the coarse cell code)
    assert np.all(cell[j] >= 0)
    assert np.abs(slow(cell[j]) - slow(cell[i])).max() <= 1 and np.abs(fast(cell[j]) - fast(cell[i])).max() <= 1


def test_health_warns_once_when_the_coarse_space_is_dropped():
    """A deflated solve without its coarse space is correct but slow: the run warns once and counts
    every such step (manifest: warnings.coarse_dropped)."""
    from tmps.health import Health
    from tmps.stepper import StepStats

    health = Health(small_tank().numerics)
    with pytest.warns(RuntimeWarning, match="coarse space"):
        health.check(StepStats(coarse_dropped=True), 1e-4, "at step 1, t = 0.0001 s")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the second one only counts
        health.check(StepStats(coarse_dropped=True), 1e-4, "at step 2, t = 0.0002 s")
        health.check(StepStats(), 1e-4, "at step 3, t = 0.0003 s")
    assert health.warned["coarse_dropped"] == 2


@pytest.mark.slow
def test_deflation_cuts_the_iterations_and_keeps_the_solution():
    """Deflation removes the coarse, slow error from the SSOR CG: on the small tank's second
    step (600 unknowns) it needs under 2/3 of the iterations of SSOR alone (measured 12 against
    23; the gain grows with the size: 9 against 53 on the paper preset's 17,900 unknowns) for the
    same solution within the tolerance."""
    tol = 1e-8
    plain = stepped_solver(small_tank(cg_tol=tol, deflation=False))
    defl = stepped_solver(small_tank(cg_tol=tol, deflation=True))
    assert defl.last.cg_residual <= tol
    assert defl.last.cg_iterations < 2 / 3 * plain.last.cg_iterations
    # both solved the same system (same first step to within the tolerance): solutions within
    # a few tol of each other (the error follows the residual here, the scipy test above)
    x_a, x_b = plain.pressure.p_solve.to_numpy(), defl.pressure.p_solve.to_numpy()
    assert np.linalg.norm(x_a - x_b) <= 100 * tol * np.linalg.norm(x_a)


@pytest.mark.slow
def test_auto_omega_relaxes_less_with_the_deflation():
    """omega = 0 (the default) picks 1.0 for the deflated CG and 1.4 for SSOR alone, because
    each is where that solver needs fewer iterations: over 20 steps of the small tank the deflated
    CG took 137 iterations at omega 1.0 against 154 at 1.4 (11 % fewer; 2 mm pipe 9 %, paper
    preset 11 %), SSOR alone 400 against 338.  Asserted with half the measured margin (5 %).
    One solver, rewound to its initial state for each setting (a new one would recompile)."""
    solver = Solver(small_tank())
    assert solver.pressure.deflated and solver.pressure.omega == 1.0
    solver.initialise()
    start = solver.dump_state()

    def iterations(deflated, omega):
        solver.restore_state(start)
        ps = solver.pressure
        ps.deflated, ps.settings = deflated, replace(ps.settings, omega=omega)
        total = 0
        for _ in range(20):
            solver.step(2e-4)
            total += solver.last.cg_iterations
        return total

    assert iterations(True, 1.0) <= 0.95 * iterations(True, 1.4)
    assert iterations(False, 1.4) <= 0.95 * iterations(False, 1.0)
    assert Solver(small_tank(deflation=False)).pressure.omega == 1.4


@pytest.mark.parametrize("tol", [1e-6, 1e-12])
@pytest.mark.slow
def test_parallel_cg_reaches_the_serial_solution_within_the_tolerance(tol):
    """The parallel path (kernels/linsolve_parallel.py), what GPU backends run, here on the CPU.
    The parallel Jacobi CG solves the same system as the serial Jacobi CG: the same
    iteration in exact arithmetic, so within the tolerance of each other (and the
    iteration counts agree to round-off, here +-1)."""
    ser = stepped_solver(small_tank(cg_tol=tol, precond="jacobi", cg_path="serial"), steps=1)
    par = stepped_solver(small_tank(cg_tol=tol, precond="jacobi", cg_path="parallel"), steps=1)
    assert par.pressure.path == "parallel" and ser.pressure.path == "serial"
    x_ser, x_par = ser.pressure.p_solve.to_numpy(), par.pressure.p_solve.to_numpy()
    assert par.last.cg_residual <= tol
    assert abs(par.last.cg_iterations - ser.last.cg_iterations) <= 1
    # the difference of two solutions each within tol of the exact one (A is well enough
    # conditioned here that the error follows the residual: measured in the scipy test above)
    assert np.linalg.norm(x_par - x_ser) <= 10 * tol * np.linalg.norm(x_ser)
    A, b, unk = unknown_system(par)
    x = x_par[unk]
    assert abs(np.linalg.norm(b - A @ x) / np.linalg.norm(b) - par.last.cg_residual) <= 1e-9


@pytest.mark.slow
def test_parallel_cg_is_deterministic():
    """Fixed-order reductions: two runs of three steps agree bit for bit."""
    a = stepped_solver(small_tank(cg_path="parallel"), steps=3)
    b = stepped_solver(small_tank(cg_path="parallel"), steps=3)
    assert np.array_equal(a.state.p.to_numpy(), b.state.p.to_numpy())
    assert np.array_equal(a.state.pos.to_numpy(), b.state.pos.to_numpy())


@pytest.mark.slow
def test_parallel_cg_stops_at_iteration_cap():
    solver = stepped_solver(small_tank(cg_tol=1e-14, cg_max_iter=5, cg_path="parallel"), steps=1)
    assert solver.last.cg_iterations == 5
    assert solver.last.cg_residual > 1e-14


@pytest.mark.slow
def test_fluid_without_free_surface_neither_fails_nor_hangs():
    """A lidded, full tank: no Dirichlet row anywhere.  The compressibility term
    keeps A definite and the solve converges; without it (alpha = 0, A singular)
    the iteration cap ends the solve, which reports that it did not converge,
    with finite values (measured: |p| up to 1e13 Pa, the drift along A's null
    space; finite, not useful)."""
    scene = small_tank(closed=True, cg_max_iter=400)
    solver = stepped_solver(scene, steps=3)
    s = solver.state
    fluid = s.kind.to_numpy() == FLUID
    assert not s.surface.to_numpy()[fluid].any()
    assert solver.last.nonfinite == 0
    assert solver.last.cg_residual <= scene.numerics.solver.cg_tol

    # with the paper's Dirichlet surface (here: none) and no compressibility, A is singular
    singular = stepped_solver(small_tank(closed=True, compressibility=0.0, cg_max_iter=400,
                                         free_surface="dirichlet", gradient="pmin"), steps=1)
    # the solve cannot converge and says so (measured: 400 iterations, residual 2.0e-3), which is
    # what the health check counts (warnings.cg_cap; a streak of such steps stops the run)
    assert singular.last.cg_iterations == 400
    assert singular.last.cg_residual > scene.numerics.solver.cg_tol
    assert singular.last.nonfinite == 0
    # space potential particles complete the outer wall layers' weight sums, which makes A
    # definite without the compressibility term (measured: 24 iterations to cg_tol)
    spp = stepped_solver(small_tank(closed=True, compressibility=0.0, cg_max_iter=400, free_surface="spp"),
                         steps=1)
    assert spp.last.cg_residual <= scene.numerics.solver.cg_tol
    assert np.isfinite(singular.last.cg_residual)
    assert np.all(np.isfinite(singular.state.p.to_numpy()))
