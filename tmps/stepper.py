"""The MPS time step: the numbered algorithm, one named stage each.

    1  neighbours        Verlet list at x^n (rebuilt when a particle is skin/2 from where
                         the last build put it: its position then, led by its velocity),
                         and its rows cut to the short stages' reach
    2  explicit          viscosity and gravity -> acceleration      (eqs. 3, 5)
    2a surface tension   + surface-tension acceleration (scenes with sigma > 0;
                         uses the surface flags of the previous step's stage 4)
    2b prediction        u* = u + dt a,  x* = x + dt u*
    2c neighbours        list at x* (collision model only)
    2d collision         stabiliser on u*, x* (``collision``)
    3a neighbours        list at x* (after the collision moved particles)
    3  number density    n* at x*                                   (eq. 2)
    4  free surface      density / quadrant rule                    (III.4)
    5  pressure          source, assembly, Dirichlet set, PCG solve (eq. 7)
    6  correction        pressure gradient -> u^{n+1}, x^{n+1}      (eq. 4)
    6a shifting          particle shifting of x^{n+1} (``shifting`` > 0; kernels/shifting.py)
    7  budget, boundary, the energy budget (work of pressure and surface
       health            tension, flag flips); fluid that left the domain is
                         deactivated; the health figures of ``StepStats``

Every derived constant is computed once on the host (``Constants``); the
pressure equation's storage and steps are ``PressureSystem``'s; the health
policy that reads ``StepStats`` is ``tmps.health``'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import taichi as ti

from .constants import Constants
from .kernels import collision, correction, density, diagnostics, explicit, neighbours, shifting, surface
from .kernels.weight import WEIGHTS
from .particles import ParticleState
from .pressure_system import PressureSystem, SolveInfo
from .scene import Scene
from .timing import StageTimer

# a short neighbour list (the stages of reach re_pnd, re_visc and the collision) is kept where its
# radius is under this share of the full list's: at 2.4 against 4.3 l0 it holds 31 % of the pairs;
# and a close list for the collision alone where its radius is under this share of the short one's
# (0.8 against 2.4 l0: the pairs closer than 0.8 l0 at the build, few or none on a lattice)
SHORT_LIST_WORTH = 0.8


@dataclass(frozen=True)
class StepStats:
    """What one step did, for the time-step control, the health policy and series.csv."""

    cg_iterations: int = 0
    cg_residual: float = 0.0  # true relative residual of the pressure solve
    left_domain: int = 0  # fluid particles deactivated in this step (stage 7)
    nonfinite: int = 0  # active particles with a NaN or inf in position, velocity or pressure
    max_speed: float = 0.0  # m/s, over fluid particles at the end of the step
    max_density_ratio: float = 0.0  # max n*/n0 over fluid particles (stage 3)
    coarse_dropped: bool = False  # the deflated solve ran without its coarse space (``SolveInfo``)


@dataclass
class EnergyBudget:
    """Work done on the fluid since t = 0 (J/m, per unit depth) and flag flips
    (``kernels/diagnostics.py``, stage 7): where the energy of a run comes from."""

    work_pressure_surface: float = 0.0  # pressure correction on particles judged at the free surface
    work_pressure_interior: float = 0.0  # pressure correction on the other fluid particles
    work_surface_tension: float = 0.0  # surface-tension force
    surface_flips: int = 0  # surface flags that changed from one step to the next


def _energy_budget(w) -> EnergyBudget:
    """``EnergyBudget`` from its four device figures (the flips summed as a float)."""
    return EnergyBudget(float(w[0]), float(w[1]), float(w[2]), int(w[3]))


class Solver:
    """Particle state, neighbour list, pressure system and stages of one scene."""

    def __init__(self, scene: Scene, timer: StageTimer | None = None):
        self.scene = scene
        self.num = scene.numerics
        self.phys = scene.physics
        self.const = Constants.from_scene(scene)
        self.wk = WEIGHTS[self.num.radii.weight]
        self.wk_grad = WEIGHTS[self.num.radii.gradient_weight]
        self.rule = surface.RULES[self.num.surface.rule]
        self.gradient = correction.GRADIENTS[self.num.pressure.gradient]
        self.timer = timer or StageTimer()
        self.state = ParticleState(scene.particles)
        c, d = self.const, scene.domain
        pad = 2.0 * c.r_list
        self.nl = neighbours.NeighbourList(
            self.state.count, c.r_list, c.skin,
            origin=(d.x0 - pad, d.y0 - pad), extent=(d.x1 - d.x0 + 2 * pad, d.y1 - d.y0 + 2 * pad),
            r_short=c.r_short if c.r_short < SHORT_LIST_WORTH * c.r_list else None,
            r_close=(c.r_col + c.skin if self.num.collision.enabled and c.r_col + c.skin < SHORT_LIST_WORTH * c.r_short
                     else None))
        self.pressure = PressureSystem(self.state.count, self.nl, c, self.wk, self.num.pressure, self.num.solver,
                                       self.phys.gravity)
        self.surface_tension = None  # stage 2a exists only where the scene has surface tension
        if self.phys.sigma > 0:
            from .surface_tension import make_tension

            tn = self.num.tension  # one stage class per model, only its fields allocated
            self.surface_tension = make_tension(self.state.count, c, self.phys.sigma, self.num.radii.re_st,
                                                self.num.l0, self.wk, model=tn.model, re_csf=tn.re_csf,
                                                re_csf_smooth=tn.re_csf_smooth, csf_curvature=tn.csf_curvature,
                                                lattice=self.num.radii.lattice)
        self.last = StepStats()
        self._budget = ti.field(ti.f64, 4)  # EnergyBudget's four figures, summed on the device
        self._budget_host = EnergyBudget()  # their values after the last step (``boundary_and_health``)
        self.surface_prev = ti.field(ti.i32, self.state.count)  # last step's flags, for the flip count
        # the domain box widened by half a spacing: a fluid particle outside no longer touches it
        h = 0.5 * self.num.l0
        self._inside_lo, self._inside_hi = ti.math.vec2(d.x0 - h, d.y0 - h), ti.math.vec2(d.x1 + h, d.y1 + h)
        self._gravity = ti.math.vec2(*self.phys.gravity)  # m/s^2
        self.shift = None  # stage 6a's fields and constants, only where shifting is on
        sh = self.num.shifting
        if sh.enabled:
            from . import backend
            from .geometry import cell_area

            l0 = self.num.l0
            re_s = sh.radius * l0
            area = cell_area(self.num.radii.lattice, l0)
            self.shift = dict(
                re=re_s, area=area, w_l0=float(shifting.wendland(np.array([l0]), re_s)[0]),
                a0=shifting.lattice_moment(self.num.radii.lattice, l0, re_s, area),
                dr=ti.Vector.field(2, backend.real(), self.state.count),
                du=ti.Vector.field(2, backend.real(), self.state.count))

    # -- stages -----------------------------------------------------------
    def refresh_neighbours(self, dt: float) -> None:
        """Stages 1, 2c, 3a: rebuild the list if a particle is more than skin/2 from its reference,
        the new one built ahead of the flow by the velocities and dt (``kernels/neighbours.py``)."""
        self.nl.update(self.state.pos, self.state.kind, self.state.vel, dt)

    def explicit_acceleration(self) -> None:
        """Stage 2: acc = nu <lap u> + g (viscosity, eq. 5 applied to u; gravity)."""
        s, nl, c = self.state, self.nl, self.const
        explicit.explicit_acceleration(s.pos, s.vel, s.kind, *nl.within(c.r_visc), c.r_visc, self.wk, c.c_visc,
                                       self._gravity, s.acc)

    def add_surface_tension(self) -> None:
        """Stage 2a: acc += the surface-tension stage's acceleration (paper III.2)."""
        st = self.surface_tension
        st.compute(self.state, self.nl)
        explicit.add_acceleration(self.state.kind, st.acc, self.state.acc)

    def predict(self, dt: float) -> None:
        """Stage 2b: u* = u + dt acc, x* = x + dt u*."""
        s = self.state
        explicit.predict(s.pos, s.vel, s.kind, s.acc, dt)

    def collide(self, dt: float) -> None:
        """Stage 2d: the collision model's velocity change, applied to u* and x*."""
        s, nl, coll = self.state, self.nl, self.num.collision
        collision.collision_velocity(s.pos, s.vel, s.kind, *nl.within(self.const.r_col), self.const.r_col_fluid,
                                     self.const.r_col_wall, coll.restitution, s.dvel)
        correction.apply_velocity_change(s.pos, s.vel, s.kind, s.dvel, dt)

    def number_density(self) -> None:
        """Stage 3: n* (eq. 2) at r_pnd."""
        s, nl = self.state, self.nl
        density.number_density(s.pos, s.kind, *nl.within(self.const.r_pnd), self.const.r_pnd, self.wk, s.pnd)

    def judge_surface(self) -> None:
        """Stage 4: the surface flags (paper III.4)."""
        s, nl, c, rule = self.state, self.nl, self.const, self.num.surface
        surface.judge_surface(s.pos, s.kind, s.pnd, nl.start, nl.nbr, c.n0_pnd, rule.beta, c.r_quad_inner,
                              c.r_quad_outer, rule.quad_min, self.rule, s.surface)

    def build_pressure_equation(self, dt: float) -> None:
        """Stages 5a-5c: source, assembly, Dirichlet set."""
        self.pressure.assemble(self.state, dt)
        self.pressure.apply_dirichlet(self.state)

    def solve_pressure(self) -> SolveInfo:
        """Stage 5d: the PCG solve; p is stored into the particle state."""
        return self.pressure.solve(self.state)

    def correct(self, dt: float) -> None:
        """Stage 6: u^{n+1} = u* - (dt/rho) <grad p>, x^{n+1} = x* + dt (u^{n+1} - u*) (eq. 4);
        w / r^2 from the pressure system's pair cache where it holds the gradient's weight."""
        s, nl, c, ps = self.state, self.nl, self.const, self.pressure
        cached = ps.keeps_pairs and self.wk_grad == self.wk
        pe = self.num.pressure
        if pe.gradient == "corrected":
            correction.corrected_pressure_gradient(
                s.pos, s.p, s.kind, nl.start, nl.nbr, c.r_grad, self.wk_grad, c.gradient_coefficient(dt),
                c.gradient_coefficient(dt) * c.rho / dt, pe.gradient_lambda_min,
                correction.GRADIENT_DUMMIES[pe.gradient_dummies], correction.GRADIENT_CENTRES[pe.gradient_centre],
                pe.gradient_lambda_sum, s.dvel, cached, ps.pair_f)
        else:
            correction.pressure_gradient(s.pos, s.p, s.kind, nl.start, nl.nbr, c.r_grad, self.wk_grad,
                                         self.gradient, c.gradient_coefficient(dt), s.dvel, cached, ps.pair_f,
                                         pe.gradient_stiffness > 0.0, pe.gradient_stiffness,
                                         pe.stiffness_cap if pe.stiffness_cap > 0.0 else 1.0e300, c.stiff_share,
                                         correction.STIFFNESS_WALLS[pe.stiffness_walls],
                                         ps.n_w if ps.n_w is not None else s.vel,
                                         pe.stiffness_wall_cap if pe.stiffness_wall_cap > 0.0 else 1.0e300,
                                         pe.gradient_core > 0.0, c.fc_core, pe.stiffness_wall_repel)
        correction.apply_velocity_change(s.pos, s.vel, s.kind, s.dvel, dt)

    def shift_particles(self) -> None:
        """Stage 6a: x^{n+1} += dr (and u^{n+1} += (grad u) dr with ``shift_velocity``), the particle
        shifting of ``kernels/shifting.py``."""
        s, nl, sh, k = self.state, self.nl, self.num.shifting, self.shift
        shifting.shift_compute(s.pos, s.vel, s.kind, nl.start, nl.nbr, k["re"], k["area"], k["w_l0"], sh.r, sh.n,
                               sh.coefficient * k["re"] ** 2, sh.cap * self.num.l0, sh.surface, sh.tangential,
                               k["a0"], sh.velocity, k["dr"], k["du"])
        shifting.shift_apply(s.pos, s.vel, s.kind, k["dr"], k["du"])

    def boundary_and_health(self, dt: float, solve: SolveInfo) -> StepStats:
        """Stage 7, one launch and one host read (``diagnostics.step_end``): add this step's
        work (pressure on surface and interior particles, surface tension) and flag flips to
        the energy budget (kept on the device, ``budget``), count non-finite particles,
        deactivate fluid that left the domain, and take the health figures (the policy is
        ``tmps.health``'s)."""
        s, st = self.state, self.surface_tension
        bad, left, umax, nmax, *budget = diagnostics.step_end(
            s.pos, s.vel, s.dvel, s.p, s.pnd, st.acc if st is not None else s.acc, s.kind, s.surface,
            self.surface_prev, st is not None, self.const.particle_mass, dt, self._inside_lo, self._inside_hi,
            self._budget)
        self._budget_host = _energy_budget(budget)
        left = int(left)
        if left:
            self.nl.stale = True  # the next refresh rebuilds: deactivated particles leave every list
        return StepStats(cg_iterations=solve.iterations, cg_residual=solve.residual, left_domain=left,
                         nonfinite=int(bad), max_speed=float(umax),
                         max_density_ratio=float(nmax) / self.const.n0_pnd, coarse_dropped=solve.coarse_dropped)

    @property
    def budget(self) -> EnergyBudget:
        """The energy budget since t = 0 (summed on the device; its figures come back with each
        step's health figures, so reading it costs no device read)."""
        return self._budget_host

    @budget.setter
    def budget(self, b: EnergyBudget) -> None:
        w = [b.work_pressure_surface, b.work_pressure_interior, b.work_surface_tension, float(b.surface_flips)]
        self._budget.from_numpy(np.array(w))
        self._budget_host = _energy_budget(w)

    # -- the step ---------------------------------------------------------
    def initialise(self) -> None:
        """Neighbours, number density and surface flags of the initial state."""
        self.nl.build(self.state.pos, self.state.kind, self.state.vel, 0.0)
        self.number_density()
        self.judge_surface()
        self.surface_prev.copy_from(self.state.surface)
        self.last = StepStats(max_speed=self.max_speed())

    def step(self, dt: float) -> StepStats:
        """Advance the particle state by dt (s): the numbered algorithm of the module docstring."""
        T = self.timer
        with T("neighbours"):  # 1 list at x^n
            self.refresh_neighbours(dt)
        with T("explicit"):  # 2 viscosity and gravity
            self.explicit_acceleration()
        if self.surface_tension is not None:
            with T("surface_tension"):  # 2a surface tension (previous step's surface flags)
                self.add_surface_tension()
        with T("explicit"):  # 2b prediction u*, x*
            self.predict(dt)
        if self.num.collision.enabled:
            with T("neighbours"):  # 2c list at x*
                self.refresh_neighbours(dt)
            with T("collision"):  # 2d collision model
                self.collide(dt)
        with T("neighbours"):  # 3a list at x* (after any collision)
            self.refresh_neighbours(dt)
        with T("number_density"):  # 3 n* at x*
            self.number_density()
        if not self.num.surface.freeze:
            with T("surface"):  # 4 free-surface judgement (freeze_surface: keep the initial flags)
                self.judge_surface()
        with T("pressure_build"):  # 5a-c source, assembly, Dirichlet set
            self.build_pressure_equation(dt)
        with T("pressure_solve"):  # 5d PCG
            solve = self.solve_pressure()
        with T("correction"):  # 6 pressure gradient -> u^{n+1}, x^{n+1}
            self.correct(dt)
        if self.shift is not None:
            with T("correction"):  # 6a particle shifting (timed with the correction)
                self.shift_particles()
        with T("boundary"):  # 7 energy budget, deactivation, health figures
            self.last = self.boundary_and_health(dt, solve)
        return self.last

    # -- state for checkpoints --------------------------------------------
    def dump_state(self) -> dict:
        """Everything the solver needs to continue bit for bit: particle state, the
        pressure warm start, the neighbour list and the last step's figures."""
        return dict(self.state.host(), p_solve=self.pressure.p_solve.to_numpy(), **self.nl.dump(),
                    cg_iterations=self.last.cg_iterations, cg_residual=self.last.cg_residual,
                    surface_prev=self.surface_prev.to_numpy(),
                    **{"budget_" + k: v for k, v in vars(self.budget).items()})

    def restore_state(self, data: dict) -> None:
        """Inverse of ``dump_state``."""
        if data["pos"].shape[0] != self.state.count:
            raise ValueError("the checkpoint does not match this scene (particle count differs); "
                             "resume with the same scene, preset and parameters")
        self.state.load(data)
        self.pressure.p_solve.from_numpy(data["p_solve"].astype("float64"))
        self.nl.restore(data)
        self.surface_prev.from_numpy(data["surface_prev"].astype("int32"))
        self.budget = EnergyBudget(**{k: type(v)(data["budget_" + k]) for k, v in vars(EnergyBudget()).items()})
        self.last = StepStats(cg_iterations=int(data["cg_iterations"]), cg_residual=float(data["cg_residual"]),
                              max_speed=self.max_speed())

    # -- diagnostics ------------------------------------------------------
    def max_speed(self) -> float:
        """max |u| over fluid particles (m/s)."""
        return float(diagnostics.max_fluid_speed(self.state.vel, self.state.kind))
