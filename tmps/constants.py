"""Derived constants, built once on the host from a scene (SI units).

Radii the user gives in l0 (``re_*``) become metres here (``r_*``); n0 and
lambda come from the perfect initial lattice (``kernels.weight``).  The
coefficients that depend on the time step are methods, so every kernel
receives a value computed in one place.
"""

from __future__ import annotations

from dataclasses import dataclass

from .geometry import cell_area
from .kernels.weight import lattice_constants
from .scene import Scene

DIM = 2  # spatial dimensions
# The deflation's coarse cells are this much (relatively) wider than the Laplacian's radius, so that a
# pair the matrix keeps (r_ij^2 < r_lap^2 in floating point) always lies in adjacent cells.  A lattice
# pair exactly r_lap apart can pass that test by round-off, and with cells exactly r_lap wide its two
# particles fell two cells apart where they sat on cell boundaries (found: fixed wall particles 4 l0
# apart on the boundaries of a grid shifted by half a list cell; the coarse space was dropped at
# every step and the solve took 51 iterations instead of 8.7, ``linsolve_deflated.coarse_setup``).
# 1e-10 is above the round-off of a cell coordinate (x - origin) / side on a grid of up to 2^15
# cells (< 1e-11) and small enough that only particles within 1e-8 of a cell side of a boundary
# change cell (the shipped scenes' outputs are unchanged but for one last digit of one CG residual).
COARSE_MARGIN = 1.0e-10


@dataclass(frozen=True)
class Constants:
    """Host-side derived constants of one scene, one comment each."""

    r_pnd: float  # m, number density and source term radius
    r_grad: float  # m, pressure gradient (and velocity divergence) radius
    r_lap: float  # m, pressure Laplacian radius
    r_visc: float  # m, viscosity Laplacian radius
    r_list: float  # m, neighbour-list radius = (re_max + skin) l0
    r_short: float  # m, short-list radius = (max(re_pnd, re_visc, collision_distance) + skin) l0
    r_col: float  # m, collision reach: the larger of the fluid and the wall pairs' distances
    r_col_fluid: float  # m, collision distance of fluid-fluid pairs
    r_col_wall: float  # m, collision distance of fluid-wall pairs
    r_coarse: float  # m, side of the pressure solve's coarse cells (deflation) = max(deflation_cell, re_lap) l0
    #                  times 1 + COARSE_MARGIN
    skin: float  # m, Verlet skin of the neighbour list
    n0_pnd: float  # n0 at r_pnd: reference of the source term and the density surface rule
    n0_grad: float  # n0 at r_grad: normalises the velocity divergence
    n0_grad_force: float  # n0 at r_grad with the gradient's own weight: normalises the pressure gradient (eq. 4)
    stiff_share: float  # sum gradient: n0_grad_force / n0(classic, r_grad), normalises the classic pair factor
    fc_core: float  # 1/m^2, classic pair factor (r_grad/r_c - 1)/r_c^2 at the core radius r_c (0: no core)
    n0_lap: float  # n0 at r_lap: the full weight sum that space potential particles complete
    c_lap: float  # 1/m^2, 2d/(lambda n0) at r_lap: pressure Laplacian coefficient (eq. 5)
    c_visc: float  # 1/s, nu 2d/(lambda n0) at r_visc: viscosity coefficient (eq. 5 applied to u)
    c_div: float  # d/n0 at r_grad: velocity divergence coefficient
    r_quad_inner: float  # m, inner radius of the quadrant-rule annulus
    r_quad_outer: float  # m, outer radius of the quadrant-rule annulus
    cell_area: float  # m^2, area one particle stands for
    particle_mass: float  # kg/m, rho cell_area: one particle per unit depth
    rho: float  # kg/m^3
    source: str  # the pressure equation's source term, "mixed" or "pnd"
    mixed_gamma: float  # weight of the number-density part of the mixed source
    relax: float  # relaxation of the pnd source
    compressibility: float  # 1/Pa, artificial compressibility alpha

    @classmethod
    def from_scene(cls, scene: Scene) -> "Constants":
        num, l0 = scene.numerics, scene.numerics.l0
        r, pe = num.radii, num.pressure
        lc = lambda re_l0: lattice_constants(r.lattice, l0, re_l0, r.weight)  # noqa: E731
        pnd, grad, lap, visc = lc(r.re_pnd), lc(r.re_grad), lc(r.re_lap), lc(r.re_visc)
        n0_grad_force = lattice_constants(r.lattice, l0, r.re_grad, r.gradient_weight).n0
        return cls(
            r_pnd=pnd.re, r_grad=grad.re, r_lap=lap.re, r_visc=visc.re,
            r_list=(num.re_max + r.skin) * l0,
            r_short=(max(r.re_pnd, r.re_visc, num.collision.reach) + r.skin) * l0,
            r_col=num.collision.reach * l0, r_col_fluid=num.collision.distance * l0,
            r_col_wall=num.collision.wall * l0, skin=r.skin * l0,
            r_coarse=max(num.solver.deflation_cell, r.re_lap) * l0 * (1.0 + COARSE_MARGIN),
            n0_pnd=pnd.n0, n0_grad=grad.n0, n0_lap=lap.n0,
            n0_grad_force=n0_grad_force,
            stiff_share=n0_grad_force / lattice_constants(r.lattice, l0, r.re_grad, "classic").n0,
            fc_core=((r.re_grad / pe.gradient_core - 1.0) / (pe.gradient_core * l0) ** 2
                     if pe.gradient_core > 0.0 else 0.0),
            c_lap=2 * DIM / (lap.lam * lap.n0),
            c_visc=scene.physics.nu * 2 * DIM / (visc.lam * visc.n0),
            c_div=DIM / grad.n0,
            r_quad_inner=num.surface.quad_inner * l0, r_quad_outer=num.surface.quad_outer * l0,
            cell_area=cell_area(r.lattice, l0), particle_mass=scene.physics.rho * cell_area(r.lattice, l0),
            rho=scene.physics.rho,
            source=pe.source, mixed_gamma=pe.mixed_gamma, relax=pe.relax, compressibility=pe.compressibility,
        )

    def source_coefficients(self, dt: float) -> tuple[float, float]:
        """(coef_pnd, coef_div) of the source term b = coef_pnd (n* - n0)/n0 - coef_div <div u*>.

        pnd (paper eq. 7, relaxed): (relax rho / dt^2, 0); mixed (Tanaka and
        Masunaga 2010): (gamma rho / dt^2, (1 - gamma) rho / dt)."""
        if self.source == "mixed":
            return self.mixed_gamma * self.rho / dt**2, (1.0 - self.mixed_gamma) * self.rho / dt
        return self.relax * self.rho / dt**2, 0.0

    def diagonal_extra(self, dt: float) -> float:
        """alpha rho / dt^2 (1/m^2): the artificial compressibility on the diagonal (Ikeda et al. 2001)."""
        return self.compressibility * self.rho / dt**2

    def gradient_coefficient(self, dt: float) -> float:
        """(dt / rho) d / n0 at r_grad: turns the gradient sum of eq. 4 into a velocity change (m^3 s/kg)."""
        return dt / self.rho * DIM / self.n0_grad_force
