"""One ti.init per process: a session fixture initialises the default backend."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session", autouse=True)
def taichi_backend():
    from tmps import backend

    return backend.init(arch=os.environ.get("TMPS_ARCH", "cpu"), precision="f64")


@pytest.fixture(scope="session")
def scenes_dir():
    return ROOT / "scenes"
