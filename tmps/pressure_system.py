"""The pressure equation of one scene: its storage and its steps.

Stage 5 of the step, split as in PySPH's pressure solvers:

    5a source      b_i from n* and <div u*>          (paper eq. 7; mixed source)
    5b assembly    A's off-diagonals and diagonal    (eq. 5 as a matrix);
                   5a's divergence and 5b in one walk with the pair cache
    5c Dirichlet   unknowns outside the set (p = 0 at the free surface with
                   free_surface = dirichlet, dummies, deactivated particles)
                   are zeroed in the warm start; free_surface = spp has no
                   Dirichlet particles (kernels/pressure.py)
    5d solve       preconditioned CG in f64: one serialized kernel
                   (``kernels.linsolve``, Jacobi or SSOR), or parallel
                   kernels with fixed-order reductions (``kernels.linsolve_parallel``,
                   Jacobi; ``cg_path``, automatic on GPU backends)
       store       p = the solution (negative values clamped if asked)

The pair cache.  With the mixed source and re_grad = re_lap (the defaults), the divergence
(5a), the matrix fill (5b) and the pressure gradient (stage 6) walk the same list at the same
positions x* with the same radius and weight.  5a and 5b are then one walk
(``pressure.divergence_and_matrix``: x_ij, r_ij^2 and w_ij / r_ij^2 once per slot, the matrix
taking w_ij = (w_ij / r_ij^2) r_ij^2), which keeps w_ij / r_ij^2 of every list slot (``pair_f``)
for stage 6 to read instead of a square root and a division per pair.  The paper preset,
dt = 1.4e-4 s: divergence + fill 7.3 -> 5.6 ms a step in one walk (the sixth speed pass,
docs/notebook/speed.md); the pair cache had taken fill + gradient + divergence 11.4 -> 10.9 ms;
the same terms as the separate kernels to round-off (tests/test_operators.py).

The formulas are in ``kernels/pressure.py``; the unknowns are the fluid and
pressure-wall particles not judged at the free surface (``is_unknown`` there,
``unknowns`` here on the host).  Everything here is f64 whatever the
particle-state precision: in f32 the true CG residual stalls near 1e-5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import taichi as ti

from .constants import Constants
from .kernels import linsolve, linsolve_deflated, linsolve_parallel, pressure
from .params import LinearSolver, PressureEquation
from .particles import ParticleState


# the deflation's coarse matrix E is stored as a band (rows x (half-bandwidth + 1)); beyond 20M
# entries (160 MB; a grid about 4,500 coarse cells across) its Cholesky would cost more than it saves
COARSE_BAND_MAX = 20_000_000


@dataclass(frozen=True)
class SolveInfo:
    """What one pressure solve did."""

    iterations: int = 0
    residual: float = 0.0  # true relative residual ||b - A x|| / ||b|| at the end
    coarse_dropped: bool = False  # the deflated solve ran without its coarse space (linsolve_deflated)


def auto_omega(deflated: bool) -> float:
    """The SSOR relaxation factor of ``omega = 0``: 1.0 (symmetric Gauss-Seidel) for the deflated
    CG, 1.4 for SSOR alone.  The deflation removes the smooth error that over-relaxation is for, and
    what is left is damped best without it: mean CG iterations a step, omega 1.0 / 1.2 / 1.4, 2 mm
    pipe over 2 s 8.48 / 8.63 / 9.36, paper preset with --dt auto over 0.3 s 8.99 / 9.27 / 10.08
    (one system from each, scipy prototype: SSOR alone 35 / 31 / 29 and 71 / 55 / 53;
    benchmarks/results/speed/FINDINGS_fourth_pass.md)."""
    return 1.0 if deflated else 1.4


def solver_path(cg_path: str) -> str:
    """``serial`` or ``parallel`` for the ``cg_path`` setting: ``auto`` is the serial
    solver on the CPU and the parallel one on a GPU backend."""
    if cg_path != "auto":
        return cg_path
    from . import backend

    return "serial" if backend.current().arch == "cpu" else "parallel"


class PressureSystem:
    """A p = b over every particle index (rows of non-unknowns are the identity).

    Storage: off-diagonals in the slots of the neighbour list (``a_col``,
    ``a_val``: the ``a_lo[i]`` entries with j < i first, ``a_len[i]`` in all),
    the diagonal ``diag``, the right-hand side ``b``, and ``p_solve``, the f64
    solution kept between steps as the next solve's warm start.
    """

    def __init__(self, count: int, nl, const: Constants, weight: int, equation: PressureEquation,
                 solver: LinearSolver, gravity: tuple[float, float] = (0.0, 0.0)):
        self.const, self.wk, self.equation, self.settings = const, weight, equation, solver
        self.rho_g = ti.math.vec2(const.rho * gravity[0], const.rho * gravity[1])  # Pa/m
        self.nl = nl
        self.b = ti.field(ti.f64, count)  # Pa/m^2
        self.diag = ti.field(ti.f64, count)  # 1/m^2
        self.a_len = ti.field(ti.i32, count)
        self.a_lo = ti.field(ti.i32, count)
        self.p_solve = ti.field(ti.f64, count)  # Pa, the unknowns; warm start of the next solve
        # CG work vectors: residual, preconditioned residual, direction, A times direction;
        # SSOR (Eisenstat) also keeps the transformed unknowns and a sweep's scratch
        self.cg_r, self.cg_z, self.cg_d, self.cg_q = (ti.field(ti.f64, count) for _ in range(4))
        self.ssor_xh, self.ssor_t = ti.field(ti.f64, count), ti.field(ti.f64, count)
        self.info = ti.field(ti.f64, 6)  # iterations, residual, ||b||, initial residual, coarse cells, band
        self.fs = pressure.FREE_SURFACES[equation.free_surface]
        self.wall = pressure.WALL_PRESSURES[equation.wall_pressure]
        # wall_pressure = neumann: the pressure gradient the walls impose on each fluid particle (Pa/m)
        self.grad_w = ti.Vector.field(2, ti.f64, count) if equation.wall_pressure == "neumann" else None
        # wall_normal = wall: each wall particle's own normal (computed once, at the first assembly)
        self.n_w = (ti.Vector.field(2, ti.f64, count) if equation.wall_pressure == "neumann"
                    and equation.wall_normal == "wall" else None)
        self._n_w_done = False
        self._rho_dt = 0.0  # rho / dt of the last assembly (kg/m^3/s), for the walls' pressure after the solve
        # weight of each particle's space potential particle (free_surface = spp only)
        self.spp_w = ti.field(ti.f64, count) if equation.free_surface == "spp" else self.b
        self.path = solver_path(solver.cg_path)
        if self.path == "parallel":
            nb = (count + linsolve_parallel.BLOCK - 1) // linsolve_parallel.BLOCK
            self.cg_partial = ti.field(ti.f64, (nb, 3))  # block partial sums of the dot products
            self.cg_scalars = ti.field(ti.f64, 5)
        # the pair cache: w / r^2 of every list slot at x*, kept by the divergence for the matrix fill and the
        # pressure gradient where all three take the same radius and weight (mixed source, re_grad = re_lap)
        self.keeps_pairs = const.source == "mixed" and const.r_grad == const.r_lap
        self.deflated = solver.deflation and solver.precond == "ssor" and self.path == "serial"
        if self.deflated:
            self.deflated = self._alloc_coarse(count, nl, const.r_coarse)
        self._alloc_matrix()

    @property
    def omega(self) -> float:
        """The SSOR relaxation factor: the setting, or with omega = 0 ``auto_omega`` of the solver
        that runs (derived, so a solver switched to or from the deflation takes its own)."""
        return self.omega_of(self.deflated)

    def omega_of(self, deflated: bool) -> float:
        """The SSOR relaxation factor of the deflated (or the plain) SSOR CG: the setting, or ``auto_omega``."""
        return self.settings.omega or auto_omega(deflated)

    def _alloc_coarse(self, count: int, nl, h: float) -> bool:
        """The deflation's coarse grid (cells of side h, in m, over the neighbour grid's box) and its
        storage: cell and aggregate per particle, A Z (``MAX_SLOTS`` per row), E's band, two coarse
        vectors.  False (no deflation: the plain SSOR CG) where E's band would hold more than
        ``COARSE_BAND_MAX`` entries, or a grid side exceed the cell code's 15 bits."""
        ext = (nl.nx * nl.h, nl.ny * nl.h)
        self.coarse_h = float(h)
        self.coarse_origin = ti.math.vec2(*nl.origin)
        self.coarse_nx, self.coarse_ny = max(1, int(np.ceil(ext[0] / h))), max(1, int(np.ceil(ext[1] / h)))
        cells = self.coarse_nx * self.coarse_ny
        band = min(self.coarse_nx, self.coarse_ny) + 2  # half-bandwidth <= shorter side + 1, plus the diagonal
        if min(cells, count) * band > COARSE_BAND_MAX or max(self.coarse_nx, self.coarse_ny) >= 1 << 15:
            return False
        S = linsolve_deflated.MAX_SLOTS
        self.coarse_cell, self.coarse_agg, self.coarse_az_n = (ti.field(ti.i32, count) for _ in range(3))
        self.coarse_map = ti.field(ti.i32, cells)
        self.coarse_az_col, self.coarse_az_val = ti.field(ti.i32, (count, S)), ti.field(ti.f64, (count, S))
        rows = min(cells, count)  # no more non-empty cells than particles
        self.coarse_band = ti.field(ti.f64, (rows, band))
        self.coarse_c0, self.coarse_e = ti.field(ti.f64, rows), ti.field(ti.f64, rows)
        return True

    def _alloc_matrix(self) -> None:
        """Storage in the neighbour list's slots: A's off-diagonals and the pair cache."""
        from . import backend

        self.a_capacity = self.nl.capacity
        self.a_col = ti.field(ti.i32, self.a_capacity)
        self.a_val = ti.field(ti.f64, self.a_capacity)
        self.pair_f = ti.field(backend.real(), self.a_capacity) if self.keeps_pairs else self.a_val  # 1/m^2

    def _fit_list(self) -> None:
        if self.a_capacity != self.nl.capacity:  # the neighbour list grew
            self._alloc_matrix()

    # 5a-b
    def assemble(self, s: ParticleState, dt: float) -> None:
        """b from the number density n* and, for the mixed source, the velocity divergence at u*;
        A's off-diagonals (in the neighbour-list slots) and diagonal.  With the pair cache the
        divergence and the matrix come from one walk (``pressure.divergence_and_matrix``)."""
        c, nl = self.const, self.nl
        self._fit_list()
        if self.keeps_pairs:
            pressure.divergence_and_matrix(s.pos, s.vel, s.kind, s.surface, nl.start, nl.nbr, c.r_lap, self.wk,
                                           c.c_div, c.c_lap, c.diagonal_extra(dt), self.fs, self.wall, c.n0_lap,
                                           s.div, self.pair_f, self.spp_w, self.a_lo, self.a_len, self.a_col,
                                           self.a_val, self.diag)
        else:
            if c.source == "mixed":
                pressure.velocity_divergence(s.pos, s.vel, s.kind, nl.start, nl.nbr, c.r_grad, self.wk, c.c_div,
                                             self.wall, s.div)
            pressure.fill_matrix(s.pos, s.kind, s.surface, nl.start, nl.nbr, c.r_lap, self.wk, c.c_lap,
                                 c.diagonal_extra(dt), self.fs, self.wall, c.n0_lap, self.spp_w, self.a_lo,
                                 self.a_len, self.a_col, self.a_val, self.diag)
        coef_pnd, coef_div = c.source_coefficients(dt)
        pressure.source_term(s.kind, s.surface, s.pnd, s.div, c.n0_pnd, coef_pnd, coef_div, self.fs, self.wall,
                             self.b)
        self._rho_dt = c.rho / dt
        if self.n_w is not None:  # wall_pressure = neumann, each wall particle's own normal
            if not self._n_w_done:
                pressure.wall_normals(s.pos, s.kind, nl.start, nl.nbr, c.r_lap, self.wk, self.n_w)
                self._n_w_done = True
            pressure.wall_neumann_rhs_wall_normals(s.pos, s.vel, s.kind, nl.start, nl.nbr, c.r_lap, self.wk,
                                                   c.c_lap, c.rho / dt, self.rho_g, self.n_w, self.b)
        elif self.grad_w is not None:  # wall_pressure = neumann: the walls' condition, into b
            pressure.wall_neumann_rhs(s.pos, s.vel, s.kind, nl.start, nl.nbr, c.r_lap, self.wk, c.c_lap,
                                      c.rho / dt, self.rho_g, self.grad_w, self.b)

    def _store_pressure(self, s: ParticleState) -> None:
        """p = the solution (negative values clamped if asked); with wall_pressure = neumann
        the walls then take theirs from the fluid, for the gradient."""
        pressure.store_pressure(self.p_solve, s.kind, int(self.equation.clamp_negative), s.p)
        if self.grad_w is not None:
            pressure.wall_pressure_from_fluid(s.pos, s.vel, s.kind, self.nl.start, self.nl.nbr, self.const.r_grad,
                                              self.wk, self._rho_dt, self.rho_g, self.grad_w,
                                              self.n_w if self.n_w is not None else self.grad_w, self.n_w is not None,
                                              s.p)

    # 5c
    def apply_dirichlet(self, s: ParticleState) -> None:
        """Zero the warm start outside the unknowns (p = 0 on the free surface)."""
        pressure.mask_unknowns(s.kind, s.surface, self.fs, self.wall, self.p_solve)

    # 5d
    def solve(self, s: ParticleState) -> SolveInfo:
        """Solve A p = b from the warm start, then store p into the particle state."""
        st, nl = self.settings, self.nl
        A = (nl.start, self.a_lo, self.a_len, self.a_col, self.a_val, self.diag)
        if self.path == "parallel":
            info = linsolve_parallel.solve((nl.start, self.a_len, self.a_col, self.a_val, self.diag), self.b,
                                           self.p_solve, self.cg_r, self.cg_z, self.cg_d, self.cg_q,
                                           self.cg_partial, self.cg_scalars, st.cg_tol, st.cg_max_iter)
            self._store_pressure(s)
            return SolveInfo(iterations=info[0], residual=info[1])
        if self.deflated:
            linsolve_deflated.coarse_cells(s.pos, s.kind, s.surface, self.fs, self.wall, self.coarse_origin,
                                           1.0 / self.coarse_h, self.coarse_nx, self.coarse_ny,
                                           int(self.coarse_nx <= self.coarse_ny), self.coarse_cell)
            linsolve_deflated.pcg_ssor_deflated(
                *A, self.b, self.p_solve, self.ssor_xh, self.cg_r, self.cg_z, self.cg_d, self.cg_q, self.ssor_t,
                st.cg_tol, st.cg_max_iter, self.omega, self.omega_of(False),
                min(self.coarse_nx, self.coarse_ny), self.coarse_cell, self.coarse_map, self.coarse_agg,
                self.coarse_az_n, self.coarse_az_col, self.coarse_az_val, self.coarse_band, self.coarse_c0,
                self.coarse_e, self.info)
        elif st.precond == "ssor":
            linsolve.pcg_ssor(*A, self.b, self.p_solve, self.ssor_xh, self.cg_r, self.cg_z, self.cg_d, self.cg_q,
                              self.ssor_t, st.cg_tol, st.cg_max_iter, self.omega, self.info)
        else:
            linsolve.pcg_jacobi(nl.start, self.a_len, self.a_col, self.a_val, self.diag, self.b, self.p_solve,
                                self.cg_r, self.cg_z, self.cg_d, self.cg_q, st.cg_tol, st.cg_max_iter, self.info)
        self._store_pressure(s)
        it, res, _, _, cells, _ = linsolve.solve_info(self.info)
        return SolveInfo(iterations=int(it), residual=float(res), coarse_dropped=bool(self.deflated and cells == 0))

    # -- host views (tests, benchmarks) --------------------------------------
    def unknowns(self, s: ParticleState) -> np.ndarray:
        """Host mask of the unknowns, by the kernels' own rule (``pressure.is_unknown``): fluid and
        pressure-wall particles (fluid only with wall_pressure = neumann; with the Dirichlet surface,
        those not judged at the free surface)."""
        out = np.zeros(self.b.shape[0], dtype=np.int8)
        pressure.unknown_mask(s.kind, s.surface, self.fs, self.wall, out)
        return out.astype(bool)

    def scipy(self):
        """(A, b): the current matrix as scipy CSR over all particle indices, and b."""
        import scipy.sparse as sp

        n = self.b.shape[0]
        start, length = self.nl.start.to_numpy()[:n], self.a_len.to_numpy()
        slots = np.concatenate([np.arange(a, a + m) for a, m in zip(start, length)]).astype(np.int64)
        col, val = self.a_col.to_numpy()[slots], self.a_val.to_numpy()[slots]
        rows = np.repeat(np.arange(n), length)
        off = sp.csr_matrix((val, (rows, col)), shape=(n, n))
        return (off + sp.diags(self.diag.to_numpy())).tocsr(), self.b.to_numpy()
