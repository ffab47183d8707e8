"""tmps: a 2D Moving Particle Semi-implicit (MPS) fluid simulator with Taichi kernels.

Data flows one way: a scene (numpy, host) -> particle state (Taichi fields)
-> stage kernels (one per MPS stage) -> outputs (manifest, series, snapshots).
"""

__version__ = "0.1.0"

from .api import Picture, Run, load, run  # noqa: E402  (the Python API; imports nothing heavy)
from .errors import OutputError, RunFileError, RunFileMissing  # noqa: E402
# ``tmps.study(...)``, the function (it shadows the module's name; ``from tmps.study import ...``
# still finds the module); its import is light (no Taichi, no matplotlib)
from .study import study  # noqa: E402


__all__ = ["Picture", "Run", "load", "run", "study", "OutputError", "RunFileError", "RunFileMissing", "__version__"]
