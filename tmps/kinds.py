"""The particle kinds: one enum, used by the geometry, the kernels, the
renderer, the outputs and the tests.

    FLUID        moves; every stage computes it
    WALL         pressure-wall particle: fixed, takes part in the number
                 density and the pressure equation (Koshizuka's textbook MPS)
    DUMMY        fixed, completes the number density of the walls only
    DEACTIVATED  a fluid particle that left the scene's domain: it takes part
                 in no stage and keeps its last position (step 7, boundary)

The kernels read the plain ``int`` constants below, which Taichi compiles in
as constants; snapshots store the values as int8.  No other module defines a
kind number.
"""

from __future__ import annotations

from enum import IntEnum


class ParticleKind(IntEnum):
    FLUID = 0
    WALL = 1
    DUMMY = 2
    DEACTIVATED = 3


FLUID = int(ParticleKind.FLUID)
WALL = int(ParticleKind.WALL)
DUMMY = int(ParticleKind.DUMMY)
DEACTIVATED = int(ParticleKind.DEACTIVATED)

# names used in counts and manifests (the kinds a scene builds)
KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy"}
