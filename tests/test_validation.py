"""Properties of the Martin & Moyce (1952) validation helpers in tmps.validation."""

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from tmps import validation as v

A = 0.05715  # m, stated column width
G = 9.81  # m/s^2
# sha256 of each packaged csv, taken when the copies were checked byte for byte against the
# digitised originals they came from (2026-12-22): the data are pinned inside the repository
DIGESTS = {
    "martin_moyce_1952_n2_2_column_height.csv": "ae234cf1f3dc380650a2bbb55918d4510ddc32aa3f488836b961b41b4149473b",
    "martin_moyce_1952_n2_2_surge_front.csv": "65a9ce3d1875a0d886143a75c5b0de3845208f6d2900b79e5e26b619598fca58",
}


def _exp_dimensional():
    """Experimental curves converted back to SI with a = 0.05715 m, g = 9.81 m/s^2."""
    d = v.load_martin_moyce()
    t_surge = d["T"] / np.sqrt(2 * G / A)
    x_front = d["Z"] * A
    t_height = d["tau"] / np.sqrt(G / A)
    h = d["H"] * 2 * A
    return t_surge, x_front, t_height, h


def test_loaded_data_have_expected_lengths_and_increase_in_time():
    d = v.load_martin_moyce()
    assert d["T"].shape == d["Z"].shape == (15,)
    assert d["tau"].shape == d["H"].shape == (17,)
    assert np.all(np.diff(d["T"]) > 0) and np.all(np.diff(d["tau"]) > 0)
    # physical sanity: front advances, column drains
    assert np.all(np.diff(d["Z"]) > 0) and np.all(np.diff(d["H"]) < 0)
    assert d["a"] == 0.05715 == v.MARTIN_MOYCE_A
    assert d["surge_columns"] == ["T_t_sqrt_2g_over_a", "Z_x_over_a"]
    assert d["height_columns"] == ["tau_t_sqrt_g_over_a", "H_h_over_n2a"]
    assert any("doi:10.1098/rsta.1952.0006" in c for c in d["surge_comments"])


def test_loaded_arrays_are_independent_copies():
    d = v.load_martin_moyce()
    d["Z"][:] = 0.0
    assert v.load_martin_moyce()["Z"][0] == pytest.approx(1.11)


DATA_FILES = {  # file -> (header, rows, (time, value) points read off the csv, cf. Martin & Moyce Tables 2 and 6)
    v.SURGE_FRONT_FILE: (["T_t_sqrt_2g_over_a", "Z_x_over_a"], 15, [(0.41, 1.11), (2.51, 3.0), (3.33, 4.11)]),
    v.COLUMN_HEIGHT_FILE: (["tau_t_sqrt_g_over_a", "H_h_over_n2a"], 17, [(0.56, 0.94), (2.0, 0.5), (7.4, 0.06)]),
}


def packaged_text(name):
    """A data file as the installed package holds it (importlib.resources, not a path beside the tests)."""
    f = resources.files("tmps").joinpath("data", name)
    assert f.is_file(), f"tmps/data/{name} is not in the package"
    return f.read_text(encoding="utf-8")


@pytest.mark.parametrize("name", sorted(DATA_FILES))
def test_packaged_csv_files_load_through_the_package_with_the_published_values(name):
    """Parsed here with numpy, independently of tmps.validation's own parser."""
    header, n_rows, points = DATA_FILES[name]
    lines = [ln for ln in packaged_text(name).splitlines() if ln.strip() and not ln.startswith("#")]
    assert [c.strip() for c in lines[0].split(",")] == header
    data = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]])
    assert data.shape == (n_rows, 2)
    assert np.all(np.diff(data[:, 0]) > 0)  # monotone time
    for t, value in points:
        row = np.nonzero(data[:, 0] == t)[0]
        assert row.size == 1 and data[row[0], 1] == value, (t, value)
    # the module's loader returns the same numbers
    d = v.load_martin_moyce()
    t_key, y_key = ("T", "Z") if name == v.SURGE_FRONT_FILE else ("tau", "H")
    assert np.array_equal(d[t_key], data[:, 0]) and np.array_equal(d[y_key], data[:, 1])


def test_pyproject_ships_the_data_files_as_package_data():
    """An editable install reads tmps/data from the source tree whatever pyproject says; a
    wheel holds the files only if package-data names them."""
    import tomllib

    conf = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert "data/*.csv" in conf["tool"]["setuptools"]["package-data"]["tmps"]


@pytest.mark.parametrize("name", sorted(DATA_FILES))
def test_packaged_csv_files_are_the_pinned_digitised_data(name):
    """A byte changed in a packaged csv changes every validation figure; its digest is pinned here."""
    import hashlib

    assert set(DIGESTS) == set(DATA_FILES)
    data = resources.files("tmps").joinpath("data", name).read_bytes()
    assert hashlib.sha256(data).hexdigest() == DIGESTS[name], f"tmps/data/{name} differs from the pinned copy"


def test_nondimensionalisation_uses_stated_scales():
    T, Z = v.nondimensionalise_surge(np.sqrt(A / (2 * G)), 2 * A, A, G)
    assert T == pytest.approx(1.0, rel=1e-15) and Z == pytest.approx(2.0, rel=1e-15)
    tau, H = v.nondimensionalise_height(np.sqrt(A / G), A, A, G)
    assert tau == pytest.approx(1.0, rel=1e-15) and H == pytest.approx(0.5, rel=1e-15)


def test_experimental_curve_itself_has_zero_error():
    t_s, x, t_h, h = _exp_dimensional()
    assert v.surge_front_error(t_s, x, A, G) < 1e-12
    assert v.surge_front_error(t_s, x, A, G, T_max=np.inf) < 1e-12
    assert v.column_height_error(t_h, h, A, G) < 1e-12
    assert v.column_height_error(t_h, h, A, G, tau_max=np.inf) < 1e-12


def test_curve_scaled_by_1_1_has_10_percent_error():
    t_s, x, t_h, h = _exp_dimensional()
    assert v.surge_front_error(t_s, 1.1 * x, A, G) == pytest.approx(0.1, abs=1e-12)
    assert v.column_height_error(t_h, 1.1 * h, A, G) == pytest.approx(0.1, abs=1e-12)
    assert v.column_height_error(t_h, h / 1.1, A, G) == pytest.approx(1 - 1 / 1.1, abs=1e-12)


def test_error_only_uses_points_up_to_T_max():
    t_s, x, _, _ = _exp_dimensional()
    d = v.load_martin_moyce()
    x_bad = np.where(d["T"] > 3.0, 2 * x, x)  # wrong only after T = 3
    assert v.surge_front_error(t_s, x_bad, A, G, T_max=3.0) < 1e-12
    assert v.surge_front_error(t_s, x_bad, A, G, T_max=np.inf) > 0.1


def test_error_is_invariant_under_geometric_scaling():
    # Froude similarity: a column twice as wide, times scaled by sqrt(2), same scaled curve.
    t_s, x, _, _ = _exp_dimensional()
    assert v.surge_front_error(t_s * np.sqrt(2), 2 * x, 2 * A, G) < 1e-12


def test_time_shift_delays_the_simulation_in_seconds():
    t_s, x, t_h, h = _exp_dimensional()
    s0 = 0.01  # s
    assert v.surge_front_error(t_s - s0, x, A, G, time_shift_s=s0) < 1e-12
    assert v.column_height_error(t_h - s0, h, A, G, time_shift_s=s0) < 1e-12
    assert v.surge_front_error(t_s - s0, x, A, G) > 0.01


def test_simulation_too_short_is_rejected():
    t_s, x, _, _ = _exp_dimensional()
    with pytest.raises(ValueError, match="run longer"):
        v.surge_front_error(t_s[:5], x[:5], A, G, T_max=3.0)
    with pytest.raises(ValueError):
        v.surge_front_error(t_s[::-1], x[::-1], A, G)  # not increasing


def _advanced_curve(s0):
    """Experimental surge curve run s0 seconds early, starting at rest (x = a) at t = 0."""
    t_s, x, _, _ = _exp_dimensional()
    assert s0 < t_s[0]
    return np.concatenate([[0.0], t_s - s0]), np.concatenate([[A], x])


def test_best_time_shift_recovers_known_shift():
    # The simulated curve is the experimental one advanced by s0, so the error is exactly
    # 0 at shift s0 and grows linearly (|.| of a piecewise-linear function) on both sides:
    # a unique V-shaped minimum.  The golden-section refinement stops at a bracket of
    # xtol_s = 1e-7 s, so |shift - s0| <= 1e-7 s; 1e-6 s leaves a 10x margin and is far
    # below any output interval of a simulation (~1e-3 s).
    s0 = 0.0123  # s, about 0.23 in T units
    t_sim, x_sim = _advanced_curve(s0)
    shift, err = v.best_time_shift(t_sim, x_sim, A, G, max_shift_s=0.05)
    assert abs(shift - s0) < 1e-6
    assert err < 1e-5
    assert err == pytest.approx(v.surge_front_error(t_sim, x_sim, A, G, time_shift_s=shift))


def test_best_time_shift_is_zero_for_unshifted_data():
    t_s, x, _, _ = _exp_dimensional()
    shift, err = v.best_time_shift(np.concatenate([[0.0], t_s]), np.concatenate([[A], x]), A, G)
    assert 0.0 <= shift < 1e-6 and err < 1e-5


def test_best_time_shift_recovers_shift_from_curve_sampled_at_output_interval():
    # A "simulation" written every dt = 1 ms: linear interpolation between samples cuts
    # the corners of the experimental polyline within dt of each kink, which biases the
    # best shift by a small fraction of dt (2e-5 s observed); dt/10 is the tolerance.
    s0, dt = 0.0123, 1e-3
    t_k, x_k = _advanced_curve(s0)
    t_sim = np.arange(0.0, t_k[-1], dt)
    x_sim = np.interp(t_sim, t_k, x_k)
    shift, _ = v.best_time_shift(t_sim, x_sim, A, G)
    assert abs(shift - s0) < dt / 10


def test_best_time_shift_skips_shifts_that_leave_the_window_uncovered():
    # Experimental curve advanced by s0 = 0.02 s and cut at t = 0.15 s: its last sample
    # (T = 3.11 point) is at 0.1478 s, but the last compared point (T = 2.98) is at
    # 0.1608 s, so only shifts >= s_min = 0.013 s reach it.  Smaller shifts must be
    # skipped (not raise), and the true shift is still found.
    t_s, x, _, _ = _exp_dimensional()
    s0 = 0.02
    keep = t_s - s0 <= 0.15
    t_sim, x_sim = t_s[keep] - s0, x[keep]
    s_min = 2.98 / np.sqrt(2 * G / A) - t_sim[-1]
    assert 0.0 < s_min < s0
    with pytest.raises(ValueError, match="run longer"):
        v.surge_front_error(t_sim, x_sim, A, G, time_shift_s=0.0)
    shift, err = v.best_time_shift(t_sim, x_sim, A, G)
    assert abs(shift - s0) < 1e-6 and err < 1e-5
    with pytest.raises(ValueError, match="run longer"):
        v.best_time_shift(t_sim, x_sim, A, G, max_shift_s=0.01)
