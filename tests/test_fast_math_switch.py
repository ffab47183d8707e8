"""``TMPS_FAST_MATH`` runs the whole suite as the fast_math = false round-off twin: the
environment overrides every ``backend.init`` of the process and of the runs it starts
(README, "Tests")."""

import os

import pytest

from tmps import backend


def test_the_environment_overrides_the_argument_and_its_absence_keeps_it(monkeypatch):
    monkeypatch.delenv(backend.FAST_MATH_ENV, raising=False)
    assert backend.resolve_fast_math(True) is True and backend.resolve_fast_math(False) is False
    for value, want in (("0", False), ("false", False), ("OFF", False), ("1", True), ("on", True)):
        monkeypatch.setenv(backend.FAST_MATH_ENV, value)
        assert backend.resolve_fast_math(not want) is want


def test_a_value_that_is_not_a_switch_is_refused_by_name(monkeypatch):
    monkeypatch.setenv(backend.FAST_MATH_ENV, "maybe")
    with pytest.raises(backend.BackendError, match="TMPS_FAST_MATH"):
        backend.resolve_fast_math(True)


def test_the_suites_backend_was_compiled_as_the_environment_says(taichi_backend):
    env = os.environ.get(backend.FAST_MATH_ENV)
    assert taichi_backend.fast_math is (True if env is None else backend.resolve_fast_math(True))
