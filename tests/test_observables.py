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


def test_sorted_fluid_gives_the_mask_forms_values_to_the_bit():
    """``SortedFluid`` (the fluid sorted by x once, each query a slice) gives exactly the values of
    the mask forms a series row used before: the fluid of a strip in index order (so a mean over it
    is the same float), and probe pressures for discs inside, at the edge of and outside the water,
    one centred exactly on a particle, and one that catches no fluid (nan)."""
    rng = np.random.default_rng(11)
    for trial in range(20):
        s = _state(rng)
        s["p"] = rng.uniform(0.0, 400.0, len(s["pos"]))
        s["vel"] = rng.normal(size=s["pos"].shape)
        f = obs.SortedFluid(s)
        fluid = s["kind"] == FLUID
        for x0, x1 in [(0.03, 0.05), (0.05, 0.04), (-1.0, 2.0), tuple(np.sort(rng.uniform(0, 0.1, 2)))]:
            mask = fluid & (s["pos"][:, 0] > x0) & (s["pos"][:, 0] < x1)
            np.testing.assert_array_equal(f.strip(x0, x1), np.flatnonzero(mask))
            if mask.any():
                assert np.mean(s["vel"][f.strip(x0, x1), 1]) == np.mean(s["vel"][mask, 1])
        points = [(0.05, 0.02), (0.0, 0.0), (0.1, 0.04), tuple(s["pos"][3]), (0.05, 0.2)]
        for point in points:
            for radius in (1.5e-3, 4.2e-3):
                want, got = obs.probe_pressure(s, point, radius), f.probe_pressure(point, radius)
                assert got == want or (np.isnan(got) and np.isnan(want)), (point, radius, got, want)
        assert np.isnan(f.probe_pressure((0.05, 0.2), 1.5e-3))
