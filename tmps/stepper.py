"""The MPS time step: the numbered algorithm, one named kernel per stage.

    1 neighbour search       Verlet list at x^n (rebuilt when needed)
    2 explicit forces        viscosity, gravity, surface tension -> u*, x*
      (collision model)      optional stabiliser on u*, x*
    3 number density         n* at x*                              (eq. 2)
    4 free-surface judgement density / quadrant rule              (III.4)
    5 pressure equation      source, operator, PCG solve           (eq. 7)
    6 correction             pressure gradient -> u^{n+1}, x^{n+1} (eq. 4)
    7 health                 non-finite values                     (runner)

Derived constants (n0, lambda and the coefficients built from them) are
computed once on the host in ``Constants``.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import taichi as ti

from .kernels import collision, correction, density, diagnostics, explicit, linsolve, neighbours, pressure, surface
from .kernels.weight import WEIGHTS, lattice_constants
from .particles import ParticleState
from .scene import Scene

DIM = 2


@dataclass(frozen=True)
class Constants:
    """Host-side derived constants (SI), one comment each."""

    n0_pnd: float  # n0 at re_pnd: reference of the source term and the density surface rule
    n0_grad: float  # n0 at re_grad: normalises the pressure gradient (eq. 4)
    c_lap: float  # 2d/(lambda n0) at re_lap (1/m^2): PPE Laplacian coefficient (eq. 5)
    c_visc: float  # nu 2d/(lambda n0) at re_visc (1/s): viscosity coefficient
    re_pnd: float  # m
    re_grad: float  # m
    re_lap: float  # m
    re_visc: float  # m
    r_list: float  # m, neighbour-list radius = (re_max + skin) l0

    @classmethod
    def from_scene(cls, scene: Scene) -> "Constants":
        num, l0 = scene.numerics, scene.numerics.l0
        lc = lambda re: lattice_constants(num.lattice, l0, re, num.weight)  # noqa: E731
        pnd, grad, lap, visc = lc(num.re_pnd), lc(num.re_grad), lc(num.re_lap), lc(num.re_visc)
        return cls(
            n0_pnd=pnd.n0, n0_grad=grad.n0,
            c_lap=2 * DIM / (lap.lam * lap.n0),
            c_visc=scene.physics.nu * 2 * DIM / (visc.lam * visc.n0),
            re_pnd=pnd.re, re_grad=grad.re, re_lap=lap.re, re_visc=visc.re,
            r_list=(num.re_max + num.skin) * l0,
        )


@dataclass
class StepInfo:
    cg_iterations: int = 0
    cg_residual: float = 0.0
    cg_initial: float = 0.0  # ||b - A x0|| / ||b|| of the warm start


class StageTimer:
    """Wall time per stage (s), accumulated; ``ti.sync`` makes GPU timings honest."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.total = defaultdict(float)

    @contextmanager
    def __call__(self, name: str):
        if not self.enabled:
            yield
            return
        t0 = time.perf_counter()
        yield
        ti.sync()
        self.total[name] += time.perf_counter() - t0


class Solver:
    """Particle state, neighbour list and pressure-equation storage of one scene."""

    def __init__(self, scene: Scene, surface_tension=None, timer: StageTimer | None = None):
        self.scene = scene
        self.num = scene.numerics
        self.phys = scene.physics
        self.k = Constants.from_scene(scene)
        self.wk = WEIGHTS[self.num.weight]
        self.rule = surface.RULES[self.num.surface_rule]
        self.timer = timer or StageTimer()
        self.state = ParticleState(scene.particles)
        n = self.state.n
        d = scene.domain
        pad = 2.0 * self.k.r_list
        self.nl = neighbours.NeighbourList(
            n, self.k.r_list, self.num.skin * self.num.l0,
            origin=(d.x0 - pad, d.y0 - pad), extent=(d.x1 - d.x0 + 2 * pad, d.y1 - d.y0 + 2 * pad))
        # pressure equation storage (f64 always)
        self.b = ti.field(ti.f64, n)
        self.diag = ti.field(ti.f64, n)
        self.cg = [ti.field(ti.f64, n) for _ in range(6)]  # r, z, d, q, and xh, t for SSOR
        self.a_len = ti.field(ti.i32, n)  # off-diagonals of row i, stored in its neighbour-list slots
        self.a_lo = ti.field(ti.i32, n)  # ... of which the first a_lo[i] have j < i
        self._alloc_matrix()
        self.info = ti.field(ti.f64, 4)
        self.surface_tension = surface_tension  # None: the stage does not exist
        self.last = StepInfo()

    def _alloc_matrix(self) -> None:
        self.a_capacity = self.nl.capacity
        self.a_col = ti.field(ti.i32, self.a_capacity)
        self.a_val = ti.field(ti.f64, self.a_capacity)

    # -- stages -----------------------------------------------------------
    def neighbour_search(self) -> None:
        s = self.state
        self.nl.update(s.pos, s.kind)

    def explicit_forces(self, dt: float) -> None:
        s, nl, k = self.state, self.nl, self.k
        explicit.explicit_acceleration(s.pos, s.vel, s.kind, nl.start, nl.nbr, k.re_visc, self.wk, k.c_visc,
                                       ti.math.vec2(*self.phys.gravity), s.acc)
        if self.surface_tension is not None:
            with self.timer("surface_tension"):
                self.surface_tension.add_acceleration(self)
        explicit.predict(s.pos, s.vel, s.kind, s.acc, dt)

    def collisions(self, dt: float) -> None:
        s, nl = self.state, self.nl
        collision.collision_velocity(s.pos, s.vel, s.kind, nl.start, nl.nbr,
                                     self.num.collision_distance * self.num.l0, self.num.restitution, s.dvel)
        correction.apply_velocity_change(s.pos, s.vel, s.kind, s.dvel, dt)

    def number_density(self) -> None:
        s, nl = self.state, self.nl
        density.number_density(s.pos, s.kind, nl.start, nl.nbr, self.k.re_pnd, self.wk, s.nd)

    def judge_surface(self) -> None:
        s, nl, num = self.state, self.nl, self.num
        surface.judge_surface(s.pos, s.kind, s.nd, nl.start, nl.nbr, self.k.n0_pnd, num.beta,
                              num.quad_inner * num.l0, num.quad_outer * num.l0, num.quad_min, self.rule, s.surface)

    def build_pressure_equation(self, dt: float) -> None:
        s, nl, k, num = self.state, self.nl, self.k, self.num
        rho = self.phys.rho
        if num.source == "mixed":
            pressure.velocity_divergence(s.pos, s.vel, s.kind, nl.start, nl.nbr, k.re_grad, self.wk,
                                         DIM / k.n0_grad, s.div)
            coef_pnd, coef_div = num.mixed_gamma * rho / dt**2, (1.0 - num.mixed_gamma) * rho / dt
        else:
            coef_pnd, coef_div = num.relax * rho / dt**2, 0.0
        pressure.source_term(s.kind, s.surface, s.nd, s.div, k.n0_pnd, coef_pnd, coef_div, self.b)
        if self.a_capacity != nl.capacity:  # the neighbour list grew
            self._alloc_matrix()
        pressure.fill_matrix(s.pos, s.kind, s.surface, nl.start, nl.nbr, k.re_lap, self.wk, k.c_lap,
                             num.compressibility * rho / dt**2, self.a_lo, self.a_len, self.a_col, self.a_val,
                             self.diag)
        pressure.mask_unknowns(s.kind, s.surface, s.x)

    def solve_pressure(self) -> None:
        s, num = self.state, self.num
        r, z, d, q, xh, t = self.cg
        A = (self.nl.start, self.a_lo, self.a_len, self.a_col, self.a_val, self.diag)
        if num.precond == "ssor":
            linsolve.pcg_ssor(*A, self.b, s.x, xh, r, z, d, q, t, num.cg_tol, num.cg_max_iter, num.omega, self.info)
        else:
            linsolve.pcg_jacobi(*A[:1], *A[2:], self.b, s.x, r, z, d, q, num.cg_tol, num.cg_max_iter, self.info)
        pressure.store_pressure(s.x, s.kind, int(num.clamp_negative), s.p)
        info = self.info.to_numpy()
        self.last = StepInfo(cg_iterations=int(info[0]), cg_residual=float(info[1]), cg_initial=float(info[3]))

    def correct(self, dt: float) -> None:
        s, nl, k = self.state, self.nl, self.k
        correction.pressure_gradient(s.pos, s.p, s.kind, nl.start, nl.nbr, k.re_grad, self.wk,
                                     dt / self.phys.rho * DIM / k.n0_grad, s.dvel)
        correction.apply_velocity_change(s.pos, s.vel, s.kind, s.dvel, dt)

    # -- the step ---------------------------------------------------------
    def initialise(self) -> None:
        """Neighbours, number density and surface flags of the initial state."""
        self.nl.build(self.state.pos, self.state.kind)
        self.number_density()
        self.judge_surface()

    def step(self, dt: float) -> StepInfo:
        """Advance the particle state by dt (s)."""
        T = self.timer
        with T("neighbours"):  # 1 neighbour search at x^n
            self.neighbour_search()
        with T("explicit"):  # 2 explicit forces -> u*, x*
            self.explicit_forces(dt)
        if self.num.collision:
            with T("neighbours"):
                self.neighbour_search()
            with T("collision"):
                self.collisions(dt)
        with T("neighbours"):
            self.neighbour_search()
        with T("number_density"):  # 3 number density n* at x*
            self.number_density()
        with T("surface"):  # 4 free-surface judgement
            self.judge_surface()
        with T("pressure_build"):  # 5 pressure equation: source, operator
            self.build_pressure_equation(dt)
        with T("pressure_solve"):  # 5 ... solve
            self.solve_pressure()
        with T("correction"):  # 6 pressure gradient -> u^{n+1}, x^{n+1}
            self.correct(dt)
        return self.last

    # -- diagnostics ------------------------------------------------------
    def max_speed(self) -> float:
        return float(diagnostics.max_fluid_speed(self.state.vel, self.state.kind))

    def max_density_ratio(self) -> float:
        """max n*/n0 over fluid particles (clustering indicator)."""
        return float(diagnostics.max_fluid_density(self.state.nd, self.state.kind)) / self.k.n0_pnd

    def deactivate_outside(self) -> int:
        """Make fluid particles whose centre is more than l0/2 outside the scene's
        domain ghosts (their disc no longer touches it); returns how many."""
        d, h = self.scene.domain, 0.5 * self.num.l0
        return int(diagnostics.deactivate_outside(self.state.pos, self.state.kind, ti.math.vec2(d.x0 - h, d.y0 - h),
                                                  ti.math.vec2(d.x1 + h, d.y1 + h)))

    def count_nonfinite(self) -> int:
        s = self.state
        return int(diagnostics.count_nonfinite(s.pos, s.vel, s.p, s.kind))

    def matrix_scipy(self):
        """The current pressure matrix as scipy CSR over all particle indices (tests, benchmarks)."""
        import scipy.sparse as sp

        n = self.state.n
        start, length = self.nl.start.to_numpy()[:n], self.a_len.to_numpy()
        slots = np.concatenate([np.arange(a, a + m) for a, m in zip(start, length)]).astype(np.int64)
        col, val = self.a_col.to_numpy()[slots], self.a_val.to_numpy()[slots]
        rows = np.repeat(np.arange(n), length)
        off = sp.csr_matrix((val, (rows, col)), shape=(n, n))
        return (off + sp.diags(self.diag.to_numpy())).tocsr(), self.b.to_numpy()
