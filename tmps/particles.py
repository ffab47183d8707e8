"""Particle kinds and the Taichi fields that hold the particle state.

Kinds (int): 0 fluid, 1 pressure wall, 2 dummy (NOTES.md, method item 8),
3 ghost (a particle made inactive by a health check; it takes no part in any
stage and keeps its last position).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from . import backend
from .geometry import DUMMY, FLUID, WALL, ParticleSet

GHOST = 3
__all__ = ["FLUID", "WALL", "DUMMY", "GHOST", "ParticleState"]


class ParticleState:
    """Fields of N particles.  ``p`` is the pressure of the last solve (Pa);
    ``x`` is the f64 unknown vector of the pressure solve, kept between steps
    as the warm start; ``nd`` is the number density n*."""

    def __init__(self, particles: ParticleSet):
        real = backend.real()
        n = len(particles)
        self.n = n
        self.pos = ti.Vector.field(2, real, n)  # m
        self.vel = ti.Vector.field(2, real, n)  # m/s
        self.acc = ti.Vector.field(2, real, n)  # m/s^2, explicit stage
        self.dvel = ti.Vector.field(2, real, n)  # m/s, correction / collision scratch
        self.p = ti.field(real, n)  # Pa
        self.nd = ti.field(real, n)  # number density (dimensionless)
        self.div = ti.field(real, n)  # velocity divergence (1/s), mixed source term
        self.kind = ti.field(ti.i32, n)
        self.surface = ti.field(ti.i32, n)  # 1 = judged free surface
        self.x = ti.field(ti.f64, n)  # pressure unknowns (Pa), warm start
        self.pos.from_numpy(particles.pos.astype(np.float64 if real == ti.f64 else np.float32))
        self.vel.from_numpy(particles.vel.astype(np.float64 if real == ti.f64 else np.float32))
        self.kind.from_numpy(particles.kind.astype(np.int32))

    def host(self) -> dict[str, np.ndarray]:
        """numpy copies of the state, named as in the snapshot files."""
        kind = self.kind.to_numpy()
        return {
            "pos": self.pos.to_numpy().astype(np.float64),
            "vel": self.vel.to_numpy().astype(np.float64),
            "p": self.p.to_numpy().astype(np.float64),
            "n": self.nd.to_numpy().astype(np.float64),
            "kind": kind.astype(np.int8),
            "surface": self.surface.to_numpy().astype(bool),
        }

    def load(self, data: dict[str, np.ndarray]) -> None:
        """Restore from ``host()``-shaped arrays plus ``x`` (checkpoints)."""
        real_np = self.pos.to_numpy().dtype
        self.pos.from_numpy(data["pos"].astype(real_np))
        self.vel.from_numpy(data["vel"].astype(real_np))
        self.p.from_numpy(data["p"].astype(real_np))
        self.nd.from_numpy(data["n"].astype(real_np))
        self.kind.from_numpy(data["kind"].astype(np.int32))
        self.surface.from_numpy(data["surface"].astype(np.int32))
        if "x" in data:
            self.x.from_numpy(data["x"].astype(np.float64))
