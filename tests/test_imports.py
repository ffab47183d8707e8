"""Every module of the package imports (the fast tier's floor: a syntax or import error anywhere in
tmps/ fails here in seconds, before any simulation)."""

import importlib
import pkgutil

import pytest

import tmps

MODULES = sorted(m.name for m in pkgutil.walk_packages(tmps.__path__, prefix="tmps."))


def test_the_package_has_its_modules():
    assert "tmps.stepper" in MODULES and "tmps.kernels.correction" in MODULES and len(MODULES) > 40


@pytest.mark.parametrize("name", MODULES)
def test_module_imports(name):
    importlib.import_module(name)
