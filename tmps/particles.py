"""The Taichi fields that hold the particle state.

Particle kinds are ``tmps.kinds.ParticleKind``.  The pressure equation's own
storage (the f64 unknowns, the matrix, the CG vectors) lives in
``tmps.pressure_system.PressureSystem``.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from . import backend
from .geometry import ParticleSet


class ParticleState:
    """Fields of ``count`` particles, in the backend's real type.

    pos (m), vel (m/s), p (Pa, the pressure of the last solve), pnd (the
    number density n*, paper eq. 2; snapshots call it ``n``), kind
    (``ParticleKind``), surface (1 = judged at the free surface), and two
    scratch fields the stages overwrite: acc (m/s^2, explicit stage) and
    dvel (m/s, collision and correction), div (1/s, velocity divergence of
    the mixed source term).
    """

    def __init__(self, particles: ParticleSet):
        real = backend.real()
        count = len(particles)
        self.count = count
        self.pos = ti.Vector.field(2, real, count)  # m
        self.vel = ti.Vector.field(2, real, count)  # m/s
        self.acc = ti.Vector.field(2, real, count)  # m/s^2, explicit stage
        self.dvel = ti.Vector.field(2, real, count)  # m/s, correction / collision scratch
        self.p = ti.field(real, count)  # Pa
        self.pnd = ti.field(real, count)  # number density n* (dimensionless)
        self.div = ti.field(real, count)  # velocity divergence (1/s), mixed source term
        self.kind = ti.field(ti.i32, count)
        self.surface = ti.field(ti.i32, count)  # 1 = judged free surface
        self.pos.from_numpy(particles.pos.astype(np.float64 if real == ti.f64 else np.float32))
        self.vel.from_numpy(particles.vel.astype(np.float64 if real == ti.f64 else np.float32))
        self.kind.from_numpy(particles.kind.astype(np.int32))

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies of the state, named as in the snapshot files."""
        return self.host_and_max_speed()[0]

    def host_and_max_speed(self) -> tuple[dict[str, np.ndarray], float]:
        """``host()`` and max |u| over fluid particles (m/s), from one kernel launch
        (``kernels.diagnostics.host_copy``)."""
        from .kernels.diagnostics import host_copy

        n = self.count
        out = {"pos": np.empty((n, 2)), "vel": np.empty((n, 2)), "p": np.empty(n), "n": np.empty(n),
               "kind": np.empty(n, np.int8), "surface": np.empty(n, np.int8)}
        umax = host_copy(self.pos, self.vel, self.p, self.pnd, self.kind, self.surface, out["pos"], out["vel"],
                         out["p"], out["n"], out["kind"], out["surface"])
        out["surface"] = out["surface"].view(bool)  # 0 or 1
        return out, float(umax)

    def load(self, data: dict[str, np.ndarray]) -> None:
        """Restore from ``host()``-shaped arrays (checkpoints)."""
        real_np = self.pos.to_numpy().dtype
        self.pos.from_numpy(data["pos"].astype(real_np))
        self.vel.from_numpy(data["vel"].astype(real_np))
        self.p.from_numpy(data["p"].astype(real_np))
        self.pnd.from_numpy(data["n"].astype(real_np))
        self.kind.from_numpy(data["kind"].astype(np.int32))
        self.surface.from_numpy(data["surface"].astype(np.int32))
