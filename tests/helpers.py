"""Small builders shared by the tests."""

import numpy as np

from tmps import geometry
from tmps.geometry import Box, ParticleSet
from tmps.kinds import FLUID
from tmps.params import COMMON, resolve
from tmps.scene import make_scene


def lattice_block(lattice: str, l0: float, width: float, height: float) -> ParticleSet:
    """A free fluid block [0, width] x [0, height] (m) on the global lattice."""
    pts = geometry.lattice_points(lattice, l0, (0.0, 0.0), (width, height))
    return ParticleSet(pos=pts, vel=np.zeros_like(pts), kind=np.full(len(pts), FLUID, dtype=np.int8))


def scene_from_particles(particles: ParticleSet, **values):
    """A Scene around given particles with the common defaults plus ``values``."""
    vals = resolve(COMMON, values)
    l0 = vals["l0"]
    lo = particles.pos.min(axis=0) - 2 * l0
    hi = particles.pos.max(axis=0) + 2 * l0
    return make_scene("test", vals, particles, Box(lo[0], lo[1], hi[0], hi[1]))


def interior(pos: np.ndarray, margin: float) -> np.ndarray:
    """Mask of points farther than ``margin`` (m) from the block's bounding box edges."""
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    return np.all((pos > lo + margin) & (pos < hi - margin), axis=1)
