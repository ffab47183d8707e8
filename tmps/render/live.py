"""``--gui``: a live Taichi window of the particles (pressure-coloured), only
where a display exists; nothing is opened or imported otherwise."""

from __future__ import annotations

import os
import sys

import numpy as np

from ..kinds import FLUID


class LiveWindow:
    """A window refreshed every ``every`` s of simulated time."""

    every = 0.005  # s of simulated time between window updates

    def __init__(self, scene):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform in ("darwin", "win32")):
            raise RuntimeError("--gui needs a display (DISPLAY is not set); leave --gui out, or use "
                               "--frames-every S to write frames instead")
        self.scene = scene
        self.window = None

    def show(self, host: dict, t: float) -> None:
        import taichi as ti

        d = self.scene.domain
        span = max(d.x1 - d.x0, d.y1 - d.y0)
        if self.window is None:
            self.window = ti.GUI(f"tmps: {self.scene.name}", res=(800, 800), background_color=0xFFFFFF)
        pos = (host["pos"] - (d.x0, d.y0)) / span
        p = np.clip(host["p"] / max(1.0, float(np.percentile(host["p"], 99))), 0.0, 1.0)
        col = ((p * 255).astype(np.uint32) << 16) | (((1 - p) * 255).astype(np.uint32))
        col[host["kind"] != FLUID] = 0x888888
        self.window.circles(pos, radius=max(1.0, 800 * self.scene.numerics.l0 / span / 2), color=col)
        self.window.text(f"t = {t:.3f} s", (0.02, 0.98), color=0x000000)
        self.window.show()
