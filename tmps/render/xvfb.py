"""A virtual X display (Xvfb) for checking the live view without a screen: the smoke test,
the cost benchmark and the README's screenshot start one, run ``tmps run --gui`` against it
and read its pixels back (Pillow's ``ImageGrab`` with ``xdisplay``).

``missing_reason()`` says in one line why none can be started here (Xvfb not installed);
``VirtualDisplay`` starts one on a free display number and stops it on exit, and asks a
window to close as a window manager's close button does (``close_window``: the
WM_DELETE_WINDOW message, sent through libX11 with ctypes, since Xvfb has no window manager
and xdotool's own commands destroy or kill instead).
"""

from __future__ import annotations

import ctypes
import ctypes.util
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

    def cpu_s(self) -> float:
        """CPU seconds the X server has used so far (Linux /proc)."""
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def grab(self):
        """The screen as a Pillow RGB image."""
        from PIL import ImageGrab

        return ImageGrab.grab(xdisplay=self.name).convert("RGB")

    def close_window(self, window: int) -> None:
        """Send window ``window`` (an X window id) the close button's WM_DELETE_WINDOW message."""
        close_window(self.name, window)

    def __exit__(self, *exc):
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return False


class _ClientMessage(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int),
                ("display", ctypes.c_void_p), ("window", ctypes.c_ulong), ("message_type", ctypes.c_ulong),
                ("format", ctypes.c_int), ("l", ctypes.c_long * 5)]


class _XEvent(ctypes.Union):
    _fields_ = [("xclient", _ClientMessage), ("pad", ctypes.c_long * 24)]


def close_window(display: str, window: int) -> None:
    """Ask ``window`` on X display ``display`` to close (WM_PROTOCOLS / WM_DELETE_WINDOW)."""
    name = ctypes.util.find_library("X11")
    if name is None:
        raise RuntimeError("libX11 is not installed")
    x = ctypes.CDLL(name)
    x.XOpenDisplay.restype = ctypes.c_void_p
    x.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x.XInternAtom.restype = ctypes.c_ulong
    x.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
    x.XSendEvent.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_long, ctypes.POINTER(_XEvent)]
    x.XFlush.argtypes = x.XCloseDisplay.argtypes = [ctypes.c_void_p]
    dpy = x.XOpenDisplay(display.encode())
    if not dpy:
        raise RuntimeError(f"cannot open X display {display}")
    try:
        ev = _XEvent()
        ev.xclient.type = 33  # ClientMessage
        ev.xclient.window = window
        ev.xclient.message_type = x.XInternAtom(dpy, b"WM_PROTOCOLS", 0)
        ev.xclient.format = 32
        ev.xclient.l[0] = x.XInternAtom(dpy, b"WM_DELETE_WINDOW", 0)
        x.XSendEvent(dpy, window, 0, 0, ctypes.byref(ev))
        x.XFlush(dpy)
    finally:
        x.XCloseDisplay(dpy)
