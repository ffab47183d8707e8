"""The corrected pressure gradient (``gradient = corrected``, kernels/correction.py): exact on a
linear field on every stencil that spans the plane -- a disordered block and its edges and corners,
where the uncorrected MPS gradient is off by half -- and equal to a brute-force numpy evaluation of
C_i (d/n0) sum_j (p_j - p_c) (x_ij - x_c) w_ij / r_ij^2."""

import numpy as np
import pytest
from helpers import lattice_block, scene_from_particles

from tmps.geometry import ParticleSet
from tmps.kernels import correction
from tmps.kernels.weight import w_host
from tmps.stepper import Solver

L0 = 1e-3


def jittered_solver(weight, centre, seed=3):
    p = lattice_block("staggered", L0, 0.016, 0.016)
    rng = np.random.default_rng(seed)
    pos = p.pos + rng.uniform(-0.15, 0.15, p.pos.shape) * L0
    p = ParticleSet(pos=pos, vel=np.zeros_like(pos), kind=p.kind)
    solver = Solver(scene_from_particles(p, l0=L0, gradient="corrected", gradient_weight=weight,
                                         gradient_centre=centre, gradient_lambda_min=0.01))
    solver.initialise()
    return solver, pos


def run_gradient(solver, p_values):
    s, nl, k, pe = solver.state, solver.nl, solver.const, solver.num.pressure
    s.p.from_numpy(p_values)
    c = 2.0 / k.n0_grad_force  # c_grad = d/n0 makes dvel = -<grad p>
    correction.corrected_pressure_gradient(s.pos, s.p, s.kind, nl.start, nl.nbr, k.r_grad, solver.wk_grad, c, c,
                                           pe.gradient_lambda_min, correction.GRADIENT_DUMMIES["exclude"],
                                           correction.GRADIENT_CENTRES[pe.gradient_centre], 0.0, s.dvel, False, s.p)
    return -s.dvel.to_numpy()


def brute_force(pos, p, re, weight, n0, centre, lam_min):
    out = np.zeros_like(pos)
    for i in range(len(pos)):
        x = pos - pos[i]
        r = np.linalg.norm(x, axis=1)
        m = (r > 0) & (r < re)
        f = w_host(r[m], re, weight) / r[m] ** 2
        xm, pm = x[m], p[m]
        if centre == "particle":
            xc, pc = np.zeros(2), p[i]
        else:
            xc, pc = (f[:, None] * xm).sum(0) / f.sum(), (f * pm).sum() / f.sum()
        d = xm - xc
        a = 2.0 / n0 * np.einsum("k,ki,kj->ij", f, d, d)
        lam, q = np.linalg.eigh(a)
        c = q @ np.diag(1.0 / np.maximum(lam, lam_min)) @ q.T
        out[i] = c @ (2.0 / n0 * ((f * (pm - pc))[:, None] * d).sum(0))
    return out


@pytest.mark.parametrize("centre", ["particle", "mean"])
@pytest.mark.parametrize("weight", ["classic", "paper"])
@pytest.mark.slow
def test_corrected_gradient_of_linear_is_exact_on_a_disordered_block_and_its_edges(weight, centre):
    solver, pos = jittered_solver(weight, centre)
    p = 5 * pos[:, 0] - 7 * pos[:, 1] + 100.0
    grad = run_gradient(solver, p)
    # every particle, the block's edges and corners included (their moment matrices are far from I)
    np.testing.assert_allclose(grad, np.tile([5.0, -7.0], (len(pos), 1)), rtol=0, atol=1e-6 * 7)


@pytest.mark.parametrize("centre", ["particle", "mean"])
@pytest.mark.slow
def test_corrected_gradient_matches_brute_force_numpy(centre):
    solver, pos = jittered_solver("classic", centre, seed=5)
    rng = np.random.default_rng(1)
    p = rng.uniform(0.0, 100.0, len(pos))  # not linear: checks the whole formula, the clip included
    grad = run_gradient(solver, p)
    ref = brute_force(pos, p, solver.const.r_grad, "classic", solver.const.n0_grad_force, centre,
                      solver.num.pressure.gradient_lambda_min)
    np.testing.assert_allclose(grad, ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())
