"""``--gui [pressure|velocity|vorticity]``: the live classroom view, the same picture as the
saved frames, with a teacher's keys (``controls``).

What it shows: the frame ``tmps render`` draws of the snapshot just written (its domain with
the walls, the scene's pressure range, the colour map and colour bar, the time label), drawn
by the renderer itself (``frame.FrameRenderer`` via ``frame.Renderers``) at the window's size,
so a saved view and the rendered frame of that snapshot are the same picture.  The one
difference: a velocity view's colour range is 0 to a round number above the top speed seen
so far in the run, where ``tmps render`` takes the top over every frame it draws.

When: the view is redrawn when a snapshot is written (the renderer needs its time to match a
file), at most as often as keeps its cost under ``BUDGET`` of the run's wall time: after a
redraw that took c seconds, the snapshots of the next c (1 - BUDGET) / BUDGET seconds are not
drawn (the first redraw, which pays for the imports and the window, delays nothing; pausing
draws the last snapshot, if the budget skipped it, so a paused view is never stale); the window
is pumped for key presses at most every ``PUMP_S`` seconds of wall time while the run goes on,
often while paused.  Measured (``benchmarks/live_cost.py``, three interleaved pairs of
classroom runs under Xvfb, the 2-core machine at load 7): the view's own time (the manifest's
``frames`` stage) is 11 % of the rest of a ``--gui vorticity`` run; its wall time is 1.19 times
the run's without it (median; the pairs 1.09, 1.19, 1.68), its CPU time 1.16 times.

The window itself (``TaichiWindow``) is one small adapter; tests hand ``LiveView`` a fake one.
Where no display exists, ``LiveView`` refuses before Taichi starts (one line).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np

from .controls import Actions, Controls, handle, status_line
from .options import KINDS

BUDGET = 0.10  # the view's redraws (and the pumps between them) may take this share of the run's wall time
PUMP_S = 0.3  # s of wall time between key polls while the run goes on (one costs ~8 ms at 670x820 px)
PAUSED_PUMP_S = 0.03  # s between key polls while paused
STRIP_PX = 22  # the status line's strip under the view (px)
DEFAULT_HEIGHT = 800  # px: the view's height without --gui-size; the width follows the frame's aspect
VIEWS = "views"  # the run folder's sub-folder of saved views


def has_display() -> bool:
    """Whether a window can be opened here."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                or sys.platform in ("darwin", "win32"))


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` (pixels, each 64 to 4096) as (width, height); ValueError with a one-line reason."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise ValueError(f"--gui-size expects WxH in pixels, e.g. 600x800, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (64 <= w <= 4096 and 64 <= h <= 4096):
        raise ValueError(f"--gui-size {w}x{h}: each side must be 64 to 4096 px")
    return w, h


def saved_view(path: Path) -> tuple[str, float]:
    """(field, simulated time s) of a saved view, from its name ``view_NNN_FIELD_tT.TTTTTTs.png``."""
    m = re.search(r"^view_\d+_([a-z]+)_t([0-9.eE+-]+)s\.png$", Path(path).name)
    if not m:
        raise ValueError(f"{path} is not a saved view (view_NNN_FIELD_tT.TTTTTTs.png)")
    return m.group(1), float(m.group(2))


def next_view_path(out: Path, field: str, t: float) -> Path:
    """``out/views/view_NNN_FIELD_tT.png``, numbered after every view already there (never overwrites)."""
    folder = Path(out) / VIEWS
    taken = [int(m.group(1)) for p in folder.glob("view_*.png") if (m := re.match(r"view_(\d+)_", p.name))]
    return folder / f"view_{max(taken, default=0) + 1:03d}_{field}_t{t:.6f}s.png"


class TaichiWindow:
    """A ``ti.GUI`` window holding one RGB view and a status strip under it."""

    def __init__(self, title: str, size: tuple[int, int]):
        import taichi as ti

        w, h = size
        self.gui = ti.GUI(title, res=(w, h + STRIP_PX), background_color=0xFFFFFF)
        self.gui.fps_limit = None  # show() must not sleep: the run waits on it
        self.buffer = np.ones((w, h + STRIP_PX, 4), np.float32)  # Taichi's canvas: [x, y from the bottom, RGBA]
        self.press = ti.GUI.PRESS

    def set_view(self, rgb: np.ndarray) -> None:
        """Put an (H, W, 3) uint8 image above the strip."""
        self.buffer[:, STRIP_PX:, :3] = rgb.transpose(1, 0, 2)[:, ::-1] * np.float32(1 / 255)

    def keys(self) -> list[str]:
        """The keys pressed since the last call (Taichi names), 'WMClose' once the window is closed."""
        keys = [e.key for e in self.gui.get_events(self.press)]
        if not self.gui.running and "WMClose" not in keys:
            keys.append("WMClose")
        return keys

    def show(self, line: str) -> None:
        """Draw the view and the status line, and handle the window system's events."""
        if self.gui.core is None:
            return
        self.gui.img = self.buffer
        self.gui.core.set_img(self.buffer.ctypes.data)
        total = self.buffer.shape[1]
        self.gui.text(line, (0.01, (STRIP_PX - 3) / total), font_size=14, color=0x000000)
        self.gui.show()

    def close(self) -> None:
        self.gui.close()


class LiveView:
    """The live view of one run into ``out``: ``update`` after every step (``outputs.recorder``)."""

    def __init__(self, scene, out: Path, field: str = "pressure", size: tuple[int, int] | None = None,
                 window: Callable | None = None):
        """``field``: one of ``options.KINDS``; ``size`` (width, height) px of the view, None: the
        frame's aspect, ``DEFAULT_HEIGHT`` tall; ``window(title, size)``: the window to draw in
        (default ``TaichiWindow``, which needs a display)."""
        if field not in KINDS:
            raise ValueError(f"--gui shows one of {', '.join(KINDS)}, got {field!r}")
        if window is None and not has_display():
            raise RuntimeError("--gui needs a display (DISPLAY is not set); leave --gui out, or use "
                               "--frames-every S to write frames instead")
        self.scene, self.out, self.size = scene, Path(out), size
        self.make_window = window or TaichiWindow
        self.controls = Controls(field=field)
        self.stop_reason = ""  # set by Escape or the window's close button
        self.interrupted: Callable[[], bool] = lambda: False  # the run's stop signals (runner sets it)
        self.window = None
        self.closed = False  # the run is over or stopped: no window is opened again
        self.snapshot: dict | None = None  # the arrays of the view shown (a snapshot's), with t and l0
        self.latest: dict | None = None  # the arrays of the last snapshot written, drawn or not
        self.image: np.ndarray | None = None  # the view shown, (H, W, 3) uint8
        self.saved: list[Path] = []
        self.spent = 0.0  # s of wall time spent in ``update`` while running (waits while paused excluded)
        self.next_redraw = -np.inf  # monotonic time before which a snapshot is not drawn (the budget)
        self.last_pump = -np.inf
        self._renderers = None
        self._frame = None  # (domain, l0, FrameOptions) of the run's frames, from its manifest and first snapshot
        self._top_speed = 0.0

    # -- the picture ----------------------------------------------------------
    def frame_setup(self, snapshot: dict):
        """The frames' domain, l0 and options, as ``tmps render`` of this run folder would use."""
        if self._frame is None:
            from .arguments import add_render_arguments, frame_options, scene_p_range
            from .data import load_manifest, load_snapshot, run_l0, view_domain
            from .layout import auto_size, default_font_px
            from ..outputs.snapshots import list_snapshots

            manifest = load_manifest(self.out)
            snaps = list_snapshots(self.out)
            first = load_snapshot(snaps[0]) if snaps else snapshot
            l0 = run_l0(manifest, first)
            domain = view_domain(manifest, first, l0)
            parser = argparse.ArgumentParser()
            add_render_arguments(parser)
            args = parser.parse_args([str(self.out)])
            args.p_range = scene_p_range(manifest)
            options = frame_options(args)
            # as wide as the widest kind's frame, and some, so that switching field keeps its colour bar's
            # labels inside the window
            size = self.size or (max(auto_size(domain, DEFAULT_HEIGHT, k, options)[0] for k in KINDS)
                                 + 4 * default_font_px(DEFAULT_HEIGHT), DEFAULT_HEIGHT)
            self._frame = (domain, l0, replace(options, size=tuple(size)))
        return self._frame

    def render(self) -> np.ndarray:
        """The frame of ``self.snapshot`` in the chosen field at the view's size."""
        from .frame import Renderers
        from .raster import nice_number
        from .scales import speed_of
        from .data import FLUID

        if self._renderers is None:
            self._renderers = Renderers()
        domain, l0, options = self.frame_setup(self.snapshot)
        what = self.controls.field
        if what == "velocity":
            speeds = speed_of(self.snapshot)[np.asarray(self.snapshot["kind"]) == FLUID]
            top = float(speeds[np.isfinite(speeds)].max()) if speeds.size else 0.0
            self._top_speed = max(self._top_speed, nice_number(max(top, 1e-3), up=True))
            options = replace(options, speed_range=(0.0, self._top_speed))
        return self._renderers.get(domain, l0, what, options).render(self.snapshot)

    def redraw(self) -> None:
        self.image = self.render()
        self._window().set_view(self.image)

    def _window(self):
        if self.window is None:
            domain, l0, options = self.frame_setup(self.snapshot)
            self.window = self.make_window(f"tmps: {self.scene.name}", options.size)
        return self.window

    # -- the run's side -------------------------------------------------------
    def update(self, t: float, host: Callable[[], dict], snapshot: bool) -> None:
        """After a step at time ``t`` (s): redraw if a snapshot was just written (``host()``
        gives its arrays) and the budget allows, poll the keys, and wait here while paused."""
        if self.stop_reason or self.closed:
            return
        start = time.monotonic()
        first = self.image is None
        if snapshot:  # kept, drawn or not (its arrays were fetched to write it): a pause shows it
            self.latest = dict(host(), t=float(t), l0=float(self.scene.numerics.l0))
        if snapshot and (first or self.controls.paused or start >= self.next_redraw):
            self.snapshot = self.latest
            self.redraw()
            if self.controls.stepping:
                self.controls = replace(self.controls, stepping=False)
            self.pump()
            cost = time.monotonic() - start
            # the next redraw after a gap that keeps this one's share at BUDGET; the first one's cost
            # (imports, the window, the renderer's set-up: seconds) is paid once and does not delay it
            self.next_redraw = time.monotonic() + (0.0 if first else cost * (1 - BUDGET) / BUDGET)
        elif self.window is not None and start - self.last_pump >= PUMP_S:
            self.pump()
        self.spent += time.monotonic() - start
        while self.controls.paused and not self.controls.stepping and not self.stop_reason \
                and not self.interrupted():
            time.sleep(PAUSED_PUMP_S)
            self.pump()

    def pump(self) -> None:
        """Show the view, read the keys, act on them."""
        window = self._window()
        window.show(status_line(self.controls, None if self.snapshot is None else self.snapshot["t"]))
        self.last_pump = time.monotonic()
        was_paused = self.controls.paused
        self.controls, actions = handle(self.controls, window.keys())
        if self.controls.paused and not was_paused and self.latest is not self.snapshot:
            self.snapshot = self.latest  # pausing shows the last snapshot, though the budget skipped it
            actions = replace(actions, redraw=True)
        self.act(actions)

    def act(self, actions: Actions) -> None:
        if actions.redraw and self.snapshot is not None:
            self.redraw()
            self.window.show(status_line(self.controls, self.snapshot["t"]))
        for _ in range(actions.saves):
            self.save()
        if actions.stop:
            how = "its window closed" if actions.stop == "WMClose" else actions.stop
            self.stop_reason = f"stopped from the live view ({how})"
            self.close()

    def save(self) -> Path | None:
        """Write the view shown as ``views/view_NNN_FIELD_tT.png``; a refused write is one line, the run goes on."""
        from PIL import Image

        from ..errors import OutputError
        from ..outputs.files import atomic_path

        if self.image is None:
            return None
        path = next_view_path(self.out, self.controls.field, float(self.snapshot["t"]))
        try:
            with atomic_path(path) as tmp:
                Image.fromarray(self.image).save(tmp, format="PNG")
        except OutputError as e:
            sys.stderr.write(f"\ntmps: the live view was not saved: {e}\n")
            return None
        self.saved.append(path)
        sys.stderr.write(f"\ntmps: saved the live view ({self.controls.field}, t = {self.snapshot['t']:.4f} s) "
                         f"-> {path}\n")
        return path

    def close(self) -> None:
        """Close the window (the run is over or stopped); later updates do nothing."""
        self.closed = True
        if self.window is not None:
            self.window.close()
            self.window = None
