"""MPS operators on a perfect lattice (paper eqs. 2, 4, 5).

On a perfect lattice with n0 and lambda taken from the same lattice, an
interior particle (full support) has n = n0, the Laplacian of a quadratic is
exact and the gradient of a linear field is exact: both lattices have at
least four-fold symmetry, which makes the second moments of w isotropic.
Tolerances are round-off (1e-9 relative).
"""

import numpy as np
import pytest
import taichi as ti
from helpers import interior, lattice_block, scene_from_particles

from tmps.kernels import correction, explicit, pressure
from tmps.kernels.weight import WEIGHTS, w, w_host, w_over_r2
from tmps.kinds import FLUID
from tmps.stepper import Solver

L0 = 1e-3
CASES = [(lat, wt) for lat in ("staggered", "square") for wt in ("classic", "paper")]


def make(lattice, weight, **values):
    p = lattice_block(lattice, L0, 0.024, 0.024)
    solver = Solver(scene_from_particles(p, l0=L0, lattice=lattice, weight=weight, **values))
    solver.initialise()
    inner = interior(p.pos, (solver.num.re_max + 0.5) * L0)
    assert inner.sum() > 20
    return solver, p.pos, inner


@pytest.mark.parametrize("lattice,weight", CASES)
@pytest.mark.slow
def test_number_density_interior_equals_n0(lattice, weight):
    solver, pos, inner = make(lattice, weight)
    n = solver.state.pnd.to_numpy()
    np.testing.assert_allclose(n[inner], solver.const.n0_pnd, rtol=1e-12)


@pytest.mark.parametrize("lattice,weight", CASES)
@pytest.mark.slow
def test_pressure_laplacian_of_quadratic_is_exact(lattice, weight):
    """-A phi = <lap phi> with phi = x^2 + 3 y^2 gives 2 + 6 = 8 (1/m^2 units of phi)."""
    solver, pos, inner = make(lattice, weight, compressibility=0.0)
    solver.state.surface.fill(0)  # every particle an unknown: A = -lap exactly
    solver.build_pressure_equation(dt=1e-3)
    A, _ = solver.pressure.scipy()
    phi = pos[:, 0] ** 2 + 3 * pos[:, 1] ** 2
    lap = -(A @ phi)
    np.testing.assert_allclose(lap[inner], 8.0, rtol=1e-9)


@pytest.mark.parametrize("lattice,weight", CASES)
@pytest.mark.slow
def test_viscosity_laplacian_of_quadratic_is_exact(lattice, weight):
    """acc = nu <lap u> with u = (x^2, -2 y^2), nu = 1: exact (2, -4)."""
    solver, pos, inner = make(lattice, weight, nu=1.0, g=0.0)
    s, nl, k = solver.state, solver.nl, solver.const
    s.vel.from_numpy(np.stack([pos[:, 0] ** 2, -2 * pos[:, 1] ** 2], axis=1))
    explicit.explicit_acceleration(s.pos, s.vel, s.kind, nl.start, nl.nbr, k.r_visc, solver.wk, k.c_visc,
                                   ti.math.vec2(0.0, 0.0), s.acc)
    acc = s.acc.to_numpy()
    np.testing.assert_allclose(acc[inner], np.tile([2.0, -4.0], (inner.sum(), 1)), rtol=1e-9)


@pytest.mark.parametrize("gradient", sorted(correction.GRADIENTS))
@pytest.mark.parametrize("lattice,weight", CASES)
@pytest.mark.slow
def test_pressure_gradient_of_linear_is_exact(lattice, weight, gradient):
    """grad (5 x - 7 y + 100) = (5, -7) in the interior, for the p_hat = min shift of
    eq. 4 and for the antisymmetric sum form (exact there since sum_j x_ij w / r^2 = 0
    on a complete lattice neighbourhood), with either weight as the gradient's own
    (``gradient_weight``; n0 of that weight normalises it)."""
    solver, pos, inner = make(lattice, "classic", gradient_weight=weight)
    s, nl, k = solver.state, solver.nl, solver.const
    s.p.from_numpy(5 * pos[:, 0] - 7 * pos[:, 1] + 100.0)
    # c_grad = d/n0 makes dvel = -<grad p>
    correction.pressure_gradient(s.pos, s.p, s.kind, nl.start, nl.nbr, k.r_grad, solver.wk_grad,
                                 correction.GRADIENTS[gradient], 2.0 / k.n0_grad_force, s.dvel, False, s.p, False, 0.0,
                                 0.0, 0.0, 0, s.vel, 0.0, False, 0.0, False)
    grad = -s.dvel.to_numpy()
    np.testing.assert_allclose(grad[inner], np.tile([5.0, -7.0], (inner.sum(), 1)), rtol=1e-9)


@pytest.mark.parametrize("cap", [0.0, 30.0])
@pytest.mark.parametrize("lattice", ["staggered", "square"])
@pytest.mark.slow
def test_stiffness_share_keeps_the_sum_gradient_of_linear_exact(lattice, cap):
    """The tmps scheme's gradient (``gradient_stiffness``): the pressure split into s = min(p, cap)
    through re/r - 1 and p - s through 1 - r^2/re^2, each normalised by its own n0, is still exact
    on grad (5 x - 7 y + 100) = (5, -7) in the interior, with a cap of 30 Pa (below the field's
    99.8-100.2 Pa, so s = 30 Pa everywhere: a constant share, a pure pair potential that cancels
    on a complete neighbourhood) and without one (s = p: the classic weight alone)."""
    solver, pos, inner = make(lattice, "classic", gradient_weight="paper", gradient_stiffness=1.0,
                              stiffness_cap=cap)
    s, nl, k = solver.state, solver.nl, solver.const
    s.p.from_numpy(5 * pos[:, 0] - 7 * pos[:, 1] + 100.0)
    correction.pressure_gradient(s.pos, s.p, s.kind, nl.start, nl.nbr, k.r_grad, solver.wk_grad,
                                 correction.GRADIENTS["sum"], 2.0 / k.n0_grad_force, s.dvel, False, s.p, True, 1.0,
                                 cap if cap > 0 else 1.0e300, k.stiff_share, 0, s.vel, 0.0, False, 0.0, False)
    grad = -s.dvel.to_numpy()
    np.testing.assert_allclose(grad[inner], np.tile([5.0, -7.0], (inner.sum(), 1)), rtol=1e-9)


@pytest.mark.parametrize("repel", [False, True])
def test_wall_share_of_a_negative_wall_pressure_is_clipped_at_zero_with_stiffness_wall_repel(repel):
    """``stiffness_walls = all`` on one fluid-wall pair, p_i = 50 Pa, the wall's p_j = -10 Pa, share
    s = min(p, 20 Pa), a wall pair's capped at 2 Pa: the gradient is x_ij [(p_i - s_i + p_j - s_j) f +
    (s_i + s_j) c f_c] (kernels/correction.py), with s_j = -10 Pa on the steep classic factor f_c (a
    pull toward the wall particle), or, with ``stiffness_wall_repel``, s_j = 0: the whole pair
    pressure unchanged, its negative part on the gradient's weight f."""
    from tmps.kinds import WALL

    re, c_grad, share = 4.0 * L0, 1.0, 0.7
    pos = np.array([[0.0, 0.0], [0.6 * L0, 0.8 * L0]])
    p_i, p_j = 50.0, -10.0
    fields = {name: ti.Vector.field(2, ti.f64, 2) for name in ("pos", "dvel", "n_w")}
    f_p, kind = ti.field(ti.f64, 2), ti.field(ti.i32, 2)
    start, nbr, pair_f = ti.field(ti.i32, 3), ti.field(ti.i32, 2), ti.field(ti.f64, 2)
    fields["pos"].from_numpy(pos)
    f_p.from_numpy(np.array([p_i, p_j]))
    kind.from_numpy(np.array([FLUID, WALL], dtype=np.int32))
    start.from_numpy(np.array([0, 1, 2], dtype=np.int32))
    nbr.from_numpy(np.array([1, 0], dtype=np.int32))
    correction.pressure_gradient(fields["pos"], f_p, kind, start, nbr, re, WEIGHTS["wendland"],
                                 correction.GRADIENTS["sum"], c_grad, fields["dvel"], False, pair_f, True, 1.0, 20.0,
                                 share, correction.STIFFNESS_WALLS["all"], fields["n_w"], 2.0, False, 0.0, repel)
    x = pos[1] - pos[0]
    r = np.linalg.norm(x)
    f, f_c = (w_host(np.array([r]), re, name)[0] / r**2 for name in ("wendland", "classic"))
    s_i, s_j = 2.0, (0.0 if repel else p_j)
    expected = -c_grad * x * ((p_i - s_i + p_j - s_j) * f + (s_i + s_j) * share * f_c)
    np.testing.assert_allclose(fields["dvel"].to_numpy()[0], expected, rtol=1e-12)
    # the clip turns the pull of the negative share into the bounded factor's: the pair pushes i away
    assert (fields["dvel"].to_numpy()[0] @ x < 0) == repel


@pytest.mark.parametrize("lattice", ["staggered", "square"])
@pytest.mark.slow
def test_divergence_of_linear_velocity_is_exact(lattice):
    """<div u> of u = (3 x, -y) is 2 (the mixed source term's divergence)."""
    solver, pos, inner = make(lattice, "classic")
    s, nl, k = solver.state, solver.nl, solver.const
    s.vel.from_numpy(np.stack([3 * pos[:, 0], -pos[:, 1]], axis=1))
    pressure.velocity_divergence(s.pos, s.vel, s.kind, nl.start, nl.nbr, k.r_grad, solver.wk,
                                 2.0 / k.n0_grad, pressure.WALL_PRESSURES["solve"], s.div)
    np.testing.assert_allclose(s.div.to_numpy()[inner], 2.0, rtol=1e-9)


@pytest.mark.parametrize("weight", ["paper", "classic"])
@pytest.mark.parametrize("free_surface", sorted(pressure.FREE_SURFACES))
@pytest.mark.slow
def test_pair_cache_gives_the_divergence_matrix_and_gradient_of_the_direct_sums(weight, free_surface):
    """The one walk that builds the divergence, the matrix and the pair cache (w / r^2 of every list
    slot) gives the divergence and the matrix of the separate kernels, and through the cache the
    pressure gradient the terms it computes itself, to round-off, on a disordered block with wall
    and dummy neighbours; and the stepper takes it in the default setting."""
    solver, pos, inner = make("staggered", weight, gradient_weight=weight, free_surface=free_surface)
    s, nl, k, ps = solver.state, solver.nl, solver.const, solver.pressure
    assert ps.keeps_pairs and solver.wk_grad == solver.wk  # mixed source (default), re_grad = re_lap, one weight
    rng = np.random.default_rng(5)
    moved = pos + rng.normal(scale=0.1 * L0, size=pos.shape) * (s.kind.to_numpy() == FLUID)[:, None]
    s.pos.from_numpy(moved)
    s.vel.from_numpy(rng.normal(size=pos.shape))
    s.p.from_numpy(rng.uniform(0.0, 100.0, size=len(pos)))
    nl.build(s.pos, s.kind)
    solver.number_density()
    solver.judge_surface()
    out = {}
    for cached in (False, True):
        if cached:
            pressure.divergence_and_matrix(s.pos, s.vel, s.kind, s.surface, nl.start, nl.nbr, k.r_lap, solver.wk,
                                           k.c_div, k.c_lap, 1.0, ps.fs, ps.wall, k.n0_lap, s.div, ps.pair_f,
                                           ps.spp_w, ps.a_lo, ps.a_len, ps.a_col, ps.a_val, ps.diag)
        else:
            pressure.velocity_divergence(s.pos, s.vel, s.kind, nl.start, nl.nbr, k.r_grad, solver.wk, k.c_div,
                                         ps.wall, s.div)
            pressure.fill_matrix(s.pos, s.kind, s.surface, nl.start, nl.nbr, k.r_lap, solver.wk, k.c_lap, 1.0,
                                 ps.fs, ps.wall, k.n0_lap, ps.spp_w, ps.a_lo, ps.a_len, ps.a_col, ps.a_val, ps.diag)
        A, _ = ps.scipy()
        correction.pressure_gradient(s.pos, s.p, s.kind, nl.start, nl.nbr, k.r_grad, solver.wk_grad,
                                     solver.gradient, 1.0, s.dvel, cached, ps.pair_f, False, 0.0, 0.0, 0.0, 0, s.vel, 0.0, False, 0.0, False)
        out[cached] = A, s.dvel.to_numpy(), s.div.to_numpy()
    (A0, g0, d0), (A1, g1, d1) = out[False], out[True]
    assert A0.nnz == A1.nnz and np.array_equal(A0.indices, A1.indices)
    np.testing.assert_allclose(A1.data, A0.data, rtol=1e-12, atol=1e-12 * np.abs(A0.data).max())
    np.testing.assert_allclose(g1, g0, rtol=0, atol=1e-12 * np.abs(g0).max())
    np.testing.assert_allclose(d1, d0, rtol=0, atol=1e-12 * np.abs(d0).max())
    assert np.abs(g0).max() > 0 and np.abs(d0).max() > 0


@ti.kernel
def _weights(r2: ti.template(), re: float, wk: ti.template(), plain: ti.template(), over: ti.template()):
    for i in r2:
        plain[i] = w(ti.sqrt(r2[i]), re, wk) / r2[i] if r2[i] > 0.0 else 0.0
        over[i] = w_over_r2(r2[i], re, wk)


@pytest.mark.parametrize("weight", ["paper", "classic"])
def test_w_over_r2_is_w_of_r_over_r2(weight):
    """The gradient and divergence factor w(r) / r^2, computed with one division
    (``weight.w_over_r2``), equals w(sqrt(r2)) / r2 to round-off, and is 0 at r = 0 and
    from re on."""
    re = 4e-3
    r = np.concatenate([[0.0], np.linspace(1e-4, 5e-3, 200), [re]])
    fields = [ti.field(ti.f64, len(r)) for _ in range(3)]
    fields[0].from_numpy(r**2)
    _weights(fields[0], re, WEIGHTS[weight], fields[1], fields[2])
    plain, over = fields[1].to_numpy(), fields[2].to_numpy()
    assert np.all(over[r >= re] == 0.0) and over[0] == 0.0
    inside = (r > 0) & (r < re)
    assert np.all(over[inside] > 0.0)
    # round-off: a few ulps of the terms' size, 1/r^2 + re/r^3 (paper: 1/r^2 - 1/re^2 cancels
    # toward re; classic: re/r^3 - 1/r^2; measured at most 1.1e-14 / r^2)
    ri = r[inside]
    assert np.all(np.abs(over[inside] - plain[inside]) <= 1e-14 * (1 / ri**2 + re / ri**3))


@ti.kernel
def _weight_only(r: ti.template(), re: float, wk: ti.template(), out: ti.template()):
    for i in r:
        out[i] = w(r[i], re, wk)


@pytest.mark.parametrize("weight", ["paper", "classic"])
def test_weight_is_zero_at_r0_and_from_re_and_matches_the_host_form(weight):
    """``weight.w`` (selected without a branch for the classic weight) is exactly 0 at r = 0, at
    r = re and beyond, and equals the host form ``w_host`` inside to a few ulps."""
    re = 4e-3
    r = np.concatenate([[0.0], np.linspace(1e-4, 5e-3, 200), [re, np.nextafter(re, 0.0), np.nextafter(re, 1.0)]])
    f_r, f_w = ti.field(ti.f64, len(r)), ti.field(ti.f64, len(r))
    f_r.from_numpy(r)
    _weight_only(f_r, re, WEIGHTS[weight], f_w)
    got, want = f_w.to_numpy(), w_host(r, re, weight)
    assert got[0] == 0.0 and np.all(got[r >= re] == 0.0)
    inside = (r > 0) & (r < re)
    assert np.all(got[inside] > 0.0)
    # a few ulps of the terms' size (paper: 1 and r^2/re^2; classic: re/r and 1)
    ri = r[inside]
    assert np.all(np.abs(got[inside] - want[inside]) <= 4 * np.finfo(float).eps * np.maximum(1.0, re / ri))
