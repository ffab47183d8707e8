"""The cached kernel launch (``tmps.kernels.launch``): the same compiled kernels with the same
arguments as Taichi's own call, so the same results bit for bit, and actually in use."""

import numpy as np
import pytest
import taichi as ti

from tmps.kernels import launch, pressure
from tmps.kernels.launch import kernel

N = 16


@kernel
def affine(x: ti.template(), y: ti.template(), a: float, k: ti.i32, shift: ti.math.vec2, square: ti.template()):
    """y_i = a x_i + k + shift . (1, 2), squared where ``square`` (a static flag)."""
    for i in x:
        v = a * x[i] + k + shift.dot(ti.Vector([1.0, 2.0]))
        if ti.static(square):
            v = v * v
        y[i] = v


@kernel
def total_and_count(x: ti.template(), above: float) -> ti.types.vector(2, ti.f64):
    """(sum of x, how many x_i > above), serially, as two returned values."""
    s = 0.0
    c = 0.0
    ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        s += x[i]
        if x[i] > above:
            c += 1.0
    return ti.Vector([s, c])


@kernel
def scaled_sum(x: ti.template(), a: float) -> ti.f64:
    s = 0.0
    ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        s += a * x[i]
    return s


@kernel
def from_array(x: ti.template(), arr: ti.types.ndarray()):
    """An ndarray argument: the plain Taichi path."""
    for i in x:
        x[i] = arr[i]


def fields(seed):
    x, y = ti.field(ti.f64, N), ti.field(ti.f64, N)
    x.from_numpy(np.random.default_rng(seed).standard_normal(N))
    return x, y


def test_the_package_kernels_take_the_cached_launch_on_taichi_1_7():
    assert tuple(ti.__version__[:2]) == (1, 7)
    assert isinstance(pressure.fill_matrix, launch.Kernel) and pressure.fill_matrix.cached


def test_cached_calls_give_the_plain_calls_results():
    x, y = fields(1)
    x2, y2 = fields(2)
    for xs, ys in ((x, y), (x2, y2), (x, y)):  # a new set of fields, then the first again
        for a, k, shift, square in ((1.5, 3, (0.25, -1.0), False), (-0.7, -2, ti.math.vec2(2.0, 0.5), True)):
            affine(xs, ys, a, k, shift, square)
            cached = ys.to_numpy()
            affine.plain(xs, ys, a, k, shift, square)
            plain = ys.to_numpy()
            assert np.array_equal(cached, plain)
            want = a * xs.to_numpy() + k + shift[0] + 2 * shift[1]
            np.testing.assert_allclose(cached, want * want if square else want, rtol=1e-14)
    assert len(affine._entries) == 4  # (x, y) and (x2, y2), each with square False and True
    assert all(e[1] is not None for e in affine._entries.values())  # floats, ints and a vec2: all cached


def test_cached_calls_return_what_the_plain_calls_return():
    x, _ = fields(3)
    got, plain = total_and_count(x, 0.1), total_and_count.plain(x, 0.1)
    assert np.array_equal(np.asarray(got), np.asarray(plain))
    assert got[1] == float((x.to_numpy() > 0.1).sum())
    assert scaled_sum(x, 2.0) == scaled_sum.plain(x, 2.0)
    assert scaled_sum(x, 2.0) == pytest.approx(2.0 * x.to_numpy().sum(), rel=1e-13)  # another summation order


@kernel
def add_static(x: ti.template(), y: ti.template(), k: ti.template()):
    for i in x:
        y[i] = x[i] + k


def test_arguments_the_cache_does_not_handle_take_the_plain_path():
    x, _ = fields(4)
    for shift in (0.0, 1.0):
        arr = np.arange(N, dtype=np.float64) + shift
        from_array(x, arr)
        assert np.array_equal(x.to_numpy(), arr)
    assert [e[1] for e in from_array._entries.values()] == [None]  # one entry, marked plain


@kernel
def to_numpy_arrays(x: ti.template(), a: float, out: ti.types.ndarray(dtype=ti.f64, ndim=1),
                    sign: ti.types.ndarray(dtype=ti.i8, ndim=2)) -> float:
    """Typed numpy arguments, written in place: the cached path."""
    m = 0.0
    for i in x:
        out[i] = a * x[i]
        sign[i, 0] = ti.cast(x[i] > 0.0, ti.i8)
        sign[i, 1] = ti.cast(i % 3, ti.i8)
        ti.atomic_max(m, x[i])
    return m


def test_typed_numpy_arrays_are_passed_in_place_by_the_cached_launch():
    """A kernel with typed numpy arguments (scalar dtype and ndim) is cached, writes the arrays
    in place as Taichi's call does, and returns the same value; an array the annotation does not
    take as it is (Fortran order, another dtype, a strided view) goes to Taichi's own path, which
    copies it or refuses it as it would without the cache."""
    x, _ = fields(6)
    for a in (1.0, -2.5):
        got = (np.empty(N), np.empty((N, 2), np.int8))
        want = (np.empty(N), np.empty((N, 2), np.int8))
        m = to_numpy_arrays(x, a, *got)
        assert m == to_numpy_arrays.plain(x, a, *want)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert np.array_equal(got[0], a * x.to_numpy())
    assert all(e[1] is not None for e in to_numpy_arrays._entries.values())
    fortran = np.asfortranarray(np.zeros((N, 2), np.int8))
    to_numpy_arrays(x, 1.0, np.empty(N), fortran)  # Taichi copies it in and back
    assert np.array_equal(fortran[:, 0], (x.to_numpy() > 0).astype(np.int8))
    for bad in (np.empty(N, np.float32), np.empty(2 * N)[::2]):
        with pytest.raises(Exception) as plain_error:
            to_numpy_arrays.plain(x, 1.0, bad, np.empty((N, 2), np.int8))
        with pytest.raises(type(plain_error.value)):
            to_numpy_arrays(x, 1.0, bad, np.empty((N, 2), np.int8))


def test_calls_beyond_the_cache_size_stay_correct(monkeypatch):
    monkeypatch.setattr(launch, "MAX_ENTRIES", 2)
    x, y = fields(5)
    for k in (1, 2, 3, 4, 1, 3):  # a new static value each call, then two again
        add_static(x, y, k)
        assert np.array_equal(y.to_numpy(), x.to_numpy() + k)
    assert len(add_static._entries) == 2


def test_source_positions_are_taichis_text_on_every_node_of_the_package(monkeypatch):
    """The compile-time position messages built with the line wrapper of
    ``kernels/source_positions.py`` are the text Taichi's own ``TextWrapper`` gives, character for
    character, for every statement and expression of every kernel module of the package, and for
    lines wider than 80 characters, blank lines, a tab and a non-ASCII character (where it falls
    back to the wrapping)."""
    import ast
    import pathlib
    from types import SimpleNamespace

    from taichi.lang.ast import ast_transformer_utils as atu

    from tmps.kernels import source_positions as sp

    if sp.taichi_text_wrapper is None:
        pytest.skip("source positions not installed (Taichi other than 1.7, or TMPS_PLAIN_LAUNCH)")
    extra = ("def f(x):\n    y = x + 1  # a comment long enough to take this line past eighty columns, "
             "and then some more\n\n    z = 'a\tb'  # \u00e9\n    return (x +\n            y)\n")  # a tab, an e-acute
    sources = [p.read_text() for p in sorted(pathlib.Path(launch.__file__).parent.glob("*.py"))] + [extra]
    get_pos_info = atu.ASTTransformerContext.get_pos_info
    compared = 0
    for text in sources:
        src = text.splitlines()
        for indent in (0, 4):
            ctx = SimpleNamespace(file="k.py", lineno_offset=3, indent=indent, src=src,
                                  func=SimpleNamespace(func=SimpleNamespace(__name__="f")))
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, (ast.stmt, ast.expr)):
                    monkeypatch.setattr(atu, "TextWrapper", sp.taichi_text_wrapper)
                    want = get_pos_info(ctx, node)
                    monkeypatch.setattr(atu, "TextWrapper", sp.LineWrapper)
                    assert get_pos_info(ctx, node) == want
                    compared += 1
    assert compared > 10_000
