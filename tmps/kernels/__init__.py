"""Taichi kernels, one module per MPS stage.

Every kernel takes its fields and the scene's constants as arguments (the
only module globals are fixed constants: the particle kinds, a cone angle),
loops over particles ``i`` and gathers from neighbours ``j`` with the fixed
pair names ``x_ij = x[j] - x[i]``, ``r_ij = |x_ij|``, ``w_ij = w(r_ij)``.
Each particle writes only its own entries, or the kernel runs serially (the
cell binning, the scan, the CG), so results do not depend on the thread
count or scheduling (no float atomics feed the physics).
"""
