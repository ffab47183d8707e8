"""The host-side observables (tmps/observables.py) the series rows are made of."""

import numpy as np

from tmps import observables as obs
from tmps.geometry import FLUID


def _state(rng, n=3000):
    """Water 40 mm deep on a 100 mm floor with a jittered lattice, some wall particles, and
    droplets above the surface in a few places (a gap of more than 2.5 mm under them)."""
    x = rng.uniform(0.0, 0.1, n)
    y = rng.uniform(0.0, 0.04, n)
    drops = rng.uniform(0.0, 0.1, 40)
    pos = np.concatenate([np.stack([x, y], 1), np.stack([drops, rng.uniform(0.05, 0.07, 40)], 1),
                          np.stack([rng.uniform(0.0, 0.1, 200), rng.uniform(-0.004, 0.0, 200)], 1)])
    kind = np.full(len(pos), FLUID, dtype=np.int8)
    kind[-200:] = 2  # not fluid: ignored
    return {"pos": pos, "kind": kind}


def test_strip_surfaces_equal_one_strip_at_a_time():
    """The vectorised strip_surfaces gives exactly strip_surface's value for every strip:
    adjacent, overlapping, empty, reversed (x1 < x0) and one-particle strips, edges exactly on
    a particle, with droplets above gaps, and a y_start that cuts strips."""
    rng = np.random.default_rng(7)
    gap, half = 2.5e-3, 0.6e-3
    for trial in range(20):
        s = _state(rng)
        edges = np.sort(rng.uniform(-0.01, 0.11, 30))
        strips = [(a, a + 2e-3) for a in np.arange(0.0, 0.1, 2e-3)]  # adjacent, as the pipe's level strips
        strips += list(zip(edges[:-1], edges[1:] + 0.01))  # overlapping, some beyond the fluid
        x = s["pos"][:5, 0]  # edges exactly on particles: x0 < x < x1 excludes them
        strips += [(0.05, 0.04), (0.2, 0.3), (x[0] - 1e-12, x[0] + 1e-12)]
        strips += [(v, v + 2e-3) for v in x] + [(v - 2e-3, v) for v in x]
        for y_start in (0.0, 0.02, -1.0, 0.1):
            want = [obs.strip_surface(s, a, b, y_start, gap, half) for a, b in strips]
            got = obs.strip_surfaces(s, strips, y_start, gap, half)
            np.testing.assert_array_equal(got, want)  # nan where want is nan
    assert obs.strip_surfaces(s, [], 0.0, gap, half) == []
