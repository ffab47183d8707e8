"""Taichi kernels, one module per MPS stage.

Every kernel takes its fields and the scene's constants as arguments (the
only module globals are fixed constants: the particle kinds, a cone angle),
loops over particles ``i`` and gathers from neighbours ``j`` with the fixed
pair names ``x_ij = x[j] - x[i]``, ``r_ij = |x_ij|``, ``w_ij = w(r_ij)``.
Each particle writes only its own entries, or the kernel runs serially (the
cell binning, the scan, the CG), so results do not depend on the thread
count or scheduling (no float atomics feed the physics).

Kernels are declared with ``@kernel`` from ``launch.py`` rather than ``@ti.kernel``: the same
Taichi kernel, launched through a cache of its compiled instances, which takes a call from
16-36 us of Python to 1.3-7.8 us (``launch.py`` says what it relies on and when it steps aside).
"""
