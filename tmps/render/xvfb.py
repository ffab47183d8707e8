"""A virtual X display (Xvfb) for checking the live view without a screen: the smoke test,
the cost benchmark and the README's screenshot start one, run ``tmps run --gui`` against it
and read its pixels back (Pillow's ``ImageGrab`` with ``xdisplay``).

``missing_reason()`` says in one line why none can be started here (Xvfb not installed);
``VirtualDisplay`` starts one on a free display number and stops it on exit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path


def missing_reason() -> str:
    """'' where Xvfb can be started, else the one-line reason it cannot."""
    if shutil.which("Xvfb") is None:
        return "Xvfb is not installed (Debian: apt-get install xvfb)"
    return ""


class VirtualDisplay:
    """``with VirtualDisplay() as display:`` an Xvfb server at ``display.name`` (':N'), screen ``size`` px."""

    def __init__(self, size: tuple[int, int] = (1280, 1024), first: int = 99):
        self.size, self.first = size, first
        self.proc = None
        self.name = ""

    def __enter__(self) -> "VirtualDisplay":
        why = missing_reason()
        if why:
            raise RuntimeError(why)
        for n in range(self.first, self.first + 50):
            if Path(f"/tmp/.X11-unix/X{n}").exists() or Path(f"/tmp/.X{n}-lock").exists():
                continue
            proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", f"{self.size[0]}x{self.size[1]}x24",
                                     "-nolisten", "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and proc.poll() is None:
                if Path(f"/tmp/.X11-unix/X{n}").exists():
                    self.proc, self.name = proc, f":{n}"
                    time.sleep(0.2)
                    return self
                time.sleep(0.05)
            proc.kill()
            proc.wait()
        raise RuntimeError("Xvfb did not start on any display from :%d" % self.first)

    def env(self) -> dict:
        """The environment of a process that draws on this display."""
        return {**os.environ, "DISPLAY": self.name}

    def grab(self):
        """The screen as a Pillow RGB image."""
        from PIL import ImageGrab

        return ImageGrab.grab(xdisplay=self.name).convert("RGB")

    def __exit__(self, *exc):
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return False
