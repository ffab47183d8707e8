"""The surface-tension stage: host side.  Two models (``st_model``):

chord  the paper's (III.2, eqs. 8 to 14; after Himeno and Watanabe 1999), the
       default: a force on each outer-layer particle toward the chord
       midpoint of its two farthest outer partners, spread beneath it.
csf    the continuum surface force (Brackbill, Kothe and Zemach 1992) on the
       particles' colour field (in the particle form of Morris 2000):
       F_i = sigma kappa_i grad C_i A0 / chi, a force density spread over the
       band where grad C != 0 (about re_csf deep), along the colour gradient,
       with kappa the divergence of the band's unit normals (kernel-gradient
       corrected, Bonet and Lok 1999; or Morris's scalar normalisation,
       ``csf_curvature``) averaged over re_csf_smooth.  chi
       (``csf_calibration``) is the band integral of the colour gradient per
       perimeter (0.49: the particles see only the inner half of the colour
       jump), taken on circles cut from the lattice.
       It is the model that holds a drop of water together at water's
       viscosity (benchmarks/results/free_surface/FINDINGS_csf_drop.md), with
       dt at most an eighth of the capillary limit (``capillary_factor``).

Each model is its own stage class (``ChordTension``, ``CsfTension``, sharing the
``SurfaceTension`` base), allocating only its own fields.  The Solver builds
the one stage of its model (``make_tension``) and only when the scene's
sigma > 0, so a scene without surface tension compiles none of these kernels
and allocates none of these fields, and a csf scene none of chord's.  Step 2a calls ``compute`` after the viscosity and gravity
acceleration (step 2) and before the prediction (step 2b); the stage reads
the particle state and the neighbour list and writes only its own fields,
``acc`` among them, which the Solver adds to the particle acceleration.

The surface flags it reads are those of the previous step's judgement
(step 4; at the first step, those of ``Solver.initialise``): the flags of
x* do not exist yet when the explicit forces are computed.  The kernels and
the two [our reading, tmps] choices (the outer-layer filter, the spreading of
the force beneath the surface) are documented in
``tmps/kernels/surface_tension.py``.

Stability of chord (measured on scenes/droplet.py, zero gravity): it needs a
grid-scale Ohnesorge number Oh_l0 = nu sqrt(rho / (sigma l0)) of about 0.4
(stable at 0.37 to 0.52, kinetic energy growing at 0.26 and below); with
water's viscosity (Oh_l0 = 0.005 at l0 = 0.5 mm) the surface layer of a free
drop heats up and breaks apart within about 0.05 s, also without the two
[our reading] choices and with smaller time steps.
"""

from __future__ import annotations

import functools

import numpy as np
import taichi as ti

from . import backend
from .constants import Constants
from .kernels import surface_tension as kst
from .kernels.neighbours import NeighbourList
from .particles import ParticleState

G_MIN = 0.1  # csf: a particle is in the band (has a normal) where |grad C| > G_MIN / re_csf (Morris 2000: 0.01)
CALIBRATION_RADII = (15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0)  # l0, the lattice circles csf is calibrated on
ROUND_OFF = 1.0e-6  # relative allowance on r_st: lattice neighbours at exactly re_st l0 count
R_CONE = 1.5  # l0, reach of the outer-layer scan cone (between the 1st and 2nd lattice shells)
COS_SPREAD = 0.5  # cos 60 deg: half-angle of the cone beneath a surface particle that shares its force


class SurfaceTension:
    """The stage's shape, shared by the models: ``compute`` writes ``acc`` (m/s^2), the
    surface-tension acceleration of fluid particles, which the Solver adds to the particle
    acceleration (step 2a); ``normal`` is the model's unit outward normal (0 elsewhere).
    Build one with ``make_tension``: each model allocates only its own fields.

    Fields (N = particle count):
        acc       (N, 2) m/s^2, the stage's output
        normal    (N, 2) unit outward normal of the model's surface particles (0 elsewhere)
    """

    model = ""

    def __init__(self, const: Constants, sigma: float):
        if sigma <= 0:
            raise ValueError("SurfaceTension needs sigma > 0 (the stage must not exist otherwise)")
        self.sigma = float(sigma)  # N/m
        self.particle_mass = const.particle_mass  # kg/m, per unit depth

    def compute(self, s: ParticleState, nl: NeighbourList) -> None:
        """acc = the model's surface-tension acceleration (m/s^2) of fluid particles."""
        raise NotImplementedError

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies of the last call: acc (N, 2) m/s^2 and normal (N, 2), and the model's own."""
        return {"acc": self.acc.to_numpy().astype(np.float64),
                "normal": self.normal.to_numpy().astype(np.float64)}


class ChordTension(SurfaceTension):
    """The paper's chord model (III.2, eqs. 8 to 14): a force on each outer-layer fluid
    particle toward the chord midpoint of its two farthest outer partners, spread beneath it.

    Parameters (keywords, for studies; the Solver uses the defaults):
        spread_radius  m, radius r_s over which the force of a surface particle
                       is shared with the fluid beneath it; None = r_grad
                       (the pressure-gradient radius), 0 = no spreading.
        r_cone         m, reach of the outer-layer scan cone; None = 1.5 l0.

    Fields (allocated here, N = particle count):
        force     (N, 2) N/m, the paper's force per outer fluid particle (before spreading)
        acc       (N, 2) m/s^2, the stage's output: the surface-tension acceleration
        partners  (N,) number of partners found; -1 for particles that were not
                  fluid outer particles
        outer     (N,) 1 = surface particle of the model (outer layer)
        normal    (N, 2) unit outward normal of outer particles (0 elsewhere)
    """

    model = "chord"

    def __init__(self, count: int, const: Constants, sigma: float, re_st: float, l0: float, weight: int, *,
                 spread_radius: float | None = None, r_cone: float | None = None):
        """sigma (N/m), re_st (l0, partner search radius), l0 (m); the rest from ``const``."""
        super().__init__(const, sigma)
        self.r_st = float(re_st * l0)  # m, partner search radius
        self.r_normal = float(const.r_pnd)  # m, radius of the outward-normal estimate
        self.r_cone = float(R_CONE * l0 if r_cone is None else r_cone)  # m
        self.r_spread = float(const.r_grad if spread_radius is None else spread_radius)  # m
        if max(self.r_cone, self.r_spread, self.r_st) > const.r_list:
            raise ValueError("the surface-tension radii must not exceed the neighbour-list radius")
        self.wk = weight
        real = backend.real()
        self.force = ti.Vector.field(2, real, count)
        self.acc = ti.Vector.field(2, real, count)
        self.normal = ti.Vector.field(2, real, count)
        self.wsum = ti.field(real, count)
        self.partners = ti.field(ti.i32, count)
        self.outer = ti.field(ti.i32, count)

    def compute(self, s: ParticleState, nl: NeighbourList) -> None:
        """acc = surface-tension acceleration (m/s^2) of fluid particles (eqs. 8 to 12)."""
        # each kernel walks the shortest list that holds its reach (NeighbourList.within)
        kst.outer_layer(s.pos, s.kind, s.surface, *nl.within(max(self.r_normal, self.r_cone)), self.r_normal,
                        self.wk, self.r_cone, self.outer, self.normal)
        r_st = self.r_st * (1.0 + ROUND_OFF)
        kst.surface_tension_force(s.pos, s.kind, self.outer, *nl.within(r_st), r_st, self.sigma, self.force,
                                  self.partners)
        kst.spread_weights(s.pos, s.kind, nl.start, nl.nbr, self.force, self.normal, self.r_spread, COS_SPREAD,
                           self.wsum)
        kst.spread_force(s.pos, s.kind, nl.start, nl.nbr, self.force, self.normal, self.wsum, self.r_spread,
                         COS_SPREAD, 1.0 / self.particle_mass, self.acc)

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies of the last call: force (N, 2) N/m, acc (N, 2) m/s^2, partners (N,),
        outer (N,) bool, normal (N, 2)."""
        return {"force": self.force.to_numpy().astype(np.float64),
                "acc": self.acc.to_numpy().astype(np.float64),
                "partners": self.partners.to_numpy(),
                "outer": self.outer.to_numpy().astype(bool),
                "normal": self.normal.to_numpy().astype(np.float64)}


class CsfTension(SurfaceTension):
    """The continuum surface force (Brackbill, Kothe and Zemach 1992) on the colour field
    (Morris 2000): acc_i = sigma kappa_s_i grad C_i A0 / (chi rho A0), over the band where
    grad C != 0 (module docstring).

    Fields (allocated here, N = particle count):
        acc       (N, 2) m/s^2, the stage's output
        normal    (N, 2) the colour field's outward unit normal (0 off the band)
        grad_c    (N, 2) 1/m, the colour gradient grad C
        kappa     (N,) 1/m, the curvature (divergence of the band's normals)
        kappa_s   (N,) 1/m, kappa averaged over re_csf_smooth
    """

    model = "csf"

    def __init__(self, count: int, const: Constants, sigma: float, l0: float, *, re_csf: float = 4.0,
                 re_csf_smooth: float = 4.0, csf_curvature: str = "corrected", lattice: str = "staggered"):
        """sigma (N/m), l0 (m); re_csf, re_csf_smooth (l0): the colour-kernel support and the
        curvature-averaging radius; lattice: the initial lattice, on which chi is calibrated."""
        super().__init__(const, sigma)
        self.h_csf, self.h_smooth = float(re_csf * l0), float(re_csf_smooth * l0)  # m
        if max(self.h_csf, self.h_smooth) > const.r_list:
            raise ValueError("re_csf and re_csf_smooth must not exceed the neighbour-list radius")
        self.area = const.cell_area  # m^2, A0
        self.corrected = int(csf_curvature == "corrected")
        self.chi = csf_calibration(lattice, re_csf, re_csf_smooth, bool(self.corrected))
        real = backend.real()
        self.acc = ti.Vector.field(2, real, count)
        self.normal = ti.Vector.field(2, real, count)
        self.grad_c = ti.Vector.field(2, real, count)
        self.kappa = ti.field(real, count)
        self.kappa_s = ti.field(real, count)

    def compute(self, s: ParticleState, nl: NeighbourList) -> None:
        """acc_i = sigma kappa_s_i grad C_i A0 / (chi rho A0) (Brackbill et al. 1992; Morris 2000);
        normal = the colour field's outward unit normal (0 off the band)."""
        kst.csf_colour_gradient(s.pos, s.kind, nl.start, nl.nbr, self.h_csf, self.area, G_MIN / self.h_csf,
                                self.grad_c, self.normal)
        kst.csf_curvature(s.pos, s.kind, nl.start, nl.nbr, self.h_csf, self.corrected, self.normal, self.kappa)
        kst.csf_force(s.pos, s.kind, nl.start, nl.nbr, self.h_smooth,
                      self.sigma * self.area / (self.chi * self.particle_mass), self.grad_c, self.normal,
                      self.kappa, self.kappa_s, self.acc)


MODELS = {"chord": ChordTension, "csf": CsfTension}  # st_model -> its stage class


def make_tension(count: int, const: Constants, sigma: float, re_st: float, l0: float, weight: int, *,
                 model: str = "chord", re_csf: float = 4.0, re_csf_smooth: float = 4.0,
                 csf_curvature: str = "corrected", lattice: str = "staggered", **chord) -> SurfaceTension:
    """The stage of ``model`` (st_model), and only its fields: chord takes re_st (l0), the
    weight and the keywords of ``ChordTension`` (``chord``); csf takes re_csf, re_csf_smooth
    (l0), csf_curvature and the lattice it is calibrated on."""
    if sigma <= 0:
        raise ValueError("SurfaceTension needs sigma > 0 (the stage must not exist otherwise)")
    if model not in MODELS:
        raise ValueError(f"st_model {model!r} is not one of {tuple(MODELS)}")
    if model == "csf":
        return CsfTension(count, const, sigma, l0, re_csf=re_csf, re_csf_smooth=re_csf_smooth,
                          csf_curvature=csf_curvature, lattice=lattice)
    return ChordTension(count, const, sigma, re_st, l0, weight, **chord)


def csf_force_on_lattice(pts: np.ndarray, area: float, h: float, h_smooth: float,
                         corrected: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The csf force per unit sigma (dimensionless: kappa grad C A0) on fluid particles at ``pts``, and
    A0 |grad C| (numpy twin of kernels.surface_tension.csf_*, chi = 1; lengths in any one unit):
    (N, 2) and (N,)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(pts).query_pairs(max(h, h_smooth), output_type="ndarray")
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    x_ji = pts[i] - pts[j]  # x_i - x_j, pair (i, j) seen from i
    r = np.linalg.norm(x_ji, axis=1)
    q = r / h
    dw = np.where(q < 1.0, -20.0 * q * (1.0 - q) ** 3 / h, 0.0)
    gw = (dw / r)[:, None] * x_ji  # grad_i w_ij (unnormalised shape)
    n = len(pts)
    grad_c = np.zeros((n, 2))
    np.add.at(grad_c, i, area * 7.0 / (np.pi * h * h) * gw)
    gn = np.linalg.norm(grad_c, axis=1)
    band = gn > G_MIN / h
    normal = np.where(band[:, None], -grad_c / np.where(gn > 0, gn, 1.0)[:, None], 0.0)
    use = band[i] & band[j]
    a, b = np.zeros((n, 2, 2)), np.zeros((n, 2, 2))
    np.add.at(a, i[use], np.einsum("ka,kb->kab", gw[use], -x_ji[use]))
    np.add.at(b, i[use], np.einsum("ka,kb->kab", gw[use], (normal[j] - normal[i])[use]))
    kappa = np.zeros(n)
    if corrected:
        scale = 0.5 * (a[:, 0, 0] + a[:, 1, 1])
        ok = band & (np.abs(np.linalg.det(a)) > kst.DET_MIN * scale * scale)
        grad_n = np.linalg.solve(a[ok], b[ok])
        kappa[ok] = grad_n[:, 0, 0] + grad_n[:, 1, 1]
    else:
        den = a[:, 0, 0] + a[:, 1, 1]
        ok = band & (den > 0)
        kappa[ok] = 2.0 * (b[ok, 0, 0] + b[ok, 1, 1]) / den[ok]
    qs = r / h_smooth if h_smooth > 0 else np.full_like(r, np.inf)
    ws = np.where(use & (qs < 1.0), (1.0 - qs) ** 4 * (1.0 + 4.0 * qs), 0.0) * gn[j]
    top, bottom = kappa * gn, gn.copy()
    np.add.at(top, i, ws * kappa[j])
    np.add.at(bottom, i, ws)
    kappa_s = np.where(band, top / np.where(band, bottom, 1.0), 0.0)
    return (kappa_s * area)[:, None] * grad_c, area * gn


def csf_calibration(lattice: str, re_csf: float, re_csf_smooth: float, corrected: bool = True) -> float:
    """chi: the mean of ``csf_circle_ratios`` over the circles cut from the lattice (dimensionless).

    corrected: chi = sum A0 |grad C| / (2 pi R_eq), the band integral of the colour gradient per
    perimeter (about 0.49: the particles see the inner half of the colour jump); the corrected
    curvature reads kappa R = 1.03-1.13 on drops whose surface has relaxed, while on the faceted
    lattice cut it reads 1.2-1.4, so only the band integral is taken from the lattice.
    Morris: chi = the inward force (chi = 1) per 2 pi sigma, which folds the scalar
    normalisation's bias on the faceted cut (kappa R about 1.5) into chi; on relaxed drops the
    force is then about 10 % weak (FINDINGS_csf_drop.md)."""
    return float(np.mean(csf_circle_ratios(lattice, re_csf, re_csf_smooth, corrected)))


@functools.lru_cache(maxsize=None)
def csf_circle_ratios(lattice: str, re_csf: float, re_csf_smooth: float, corrected: bool = True) -> tuple[float, ...]:
    """For each circle of radius CALIBRATION_RADII (l0) cut from the lattice (lengths in l0): its band
    integral sum A0 |grad C| / (2 pi R_eq) (corrected), or its inward csf force with chi = 1 per
    2 pi sigma (morris).  ``csf_calibration`` is their mean."""
    from . import geometry

    area = geometry.cell_area(lattice, 1.0)
    span = max(CALIBRATION_RADII) + 2.0
    lat = geometry.lattice_points(lattice, 1.0, (-span, -span), (span, span))
    lat = lat - lat[np.argmin(np.sum(lat**2, axis=1))]
    ratios = []
    for radius in CALIBRATION_RADII:
        pts = lat[np.sum(lat**2, axis=1) <= radius**2]
        f, band = csf_force_on_lattice(pts, area, re_csf, re_csf_smooth, corrected)
        if corrected:
            ratios.append(float(np.sum(band) / (2.0 * np.pi * np.sqrt(len(pts) * area / np.pi))))
        else:
            rr = np.linalg.norm(pts, axis=1)
            inward = -np.sum(f * pts, axis=1) / np.where(rr > 0, rr, 1.0)
            ratios.append(float(np.sum(inward) / (2.0 * np.pi)))
    return tuple(ratios)
