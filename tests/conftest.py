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

    # under pytest-xdist (-n 2) each worker process takes a core of its own: worker gwK pins to core K
    # (``backend.pin_to_one_core``), and the runs it starts as subprocesses inherit that core
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw") and worker[2:].isdigit():
        os.environ["TMPS_CORE"] = worker[2:]
    # one thread, as the scenes' default (threads = 1), so in-process runs find the same settings
    return backend.init(arch=os.environ.get("TMPS_ARCH", "cpu"), precision="f64", threads=1)


@pytest.fixture(scope="session")
def scenes_dir():
    return ROOT / "scenes"
