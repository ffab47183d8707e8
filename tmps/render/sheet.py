"""Contact sheet: frames at several times side by side in one image, like the paper's Fig. 6."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from PIL import Image

from ..outputs.files import atomic_path
from .data import FLUID, Domain
from .decor import draw_colorbar, get_font
from .frame import (FrameOptions, FrameRenderer, auto_size, auto_speed_max, colorbar_title, default_font_px,
                    scaled_size, speed_of)
from .raster import Rect

#: The paper's Fig. 6 times (s).
DEFAULT_SHEET_TIMES = (0.01, 0.05, 0.1, 0.2, 0.3, 0.5)
#: Default panel height (px).
DEFAULT_PANEL_HEIGHT = 400


@dataclass(frozen=True)
class SheetLayout:
    """Geometry of a written contact sheet: image ``size`` (width, height) px, one rectangle per panel, the colour bar's."""

    size: tuple[int, int]
    panels: list[Rect]
    colorbar: Rect | None


def common_speed_range(snapshots: Sequence[Mapping[str, np.ndarray]]) -> tuple[float, float]:
    """Return (0, round top speed in m/s) over the fluid particles of all ``snapshots``, so panels share one scale."""
    tops = [speed_of(s)[np.asarray(s["kind"]) == FLUID] for s in snapshots]
    return 0.0, auto_speed_max(np.concatenate(tops) if tops else np.zeros(0))


def render_contact_sheet(snapshots: Sequence[Mapping[str, np.ndarray]], out_path: Path, *, l0: float,
                         domain: Domain, what: str = "pressure", options: FrameOptions | None = None,
                         panel_height: int = DEFAULT_PANEL_HEIGHT, ncols: int | None = None,
                         overs: Sequence[Sequence[Mapping[str, np.ndarray]]] | None = None) -> SheetLayout:
    """Write a PNG of ``snapshots`` as panels in a grid (row by row), each labelled with its own time, and one colour bar.

    ``options.size``, when given, is the size of one panel; otherwise panels are
    ``panel_height`` px tall and as wide as the domain (m) needs. ``ncols``
    defaults to all panels in one row (at most 6 per row). Velocity panels share
    one speed range unless ``options.speed_range`` is set, vorticity panels the largest of their
    ranges unless ``options.vorticity_range`` is.  ``options.scale`` scales the
    panels.  ``overs``: per panel, the snapshots of its time mean (``FrameRenderer.render_image``).
    """
    if not snapshots:
        raise ValueError("a contact sheet needs at least one snapshot")
    options = options or FrameOptions()
    if what == "velocity" and options.speed_range is None:
        options = replace(options, speed_range=common_speed_range(snapshots))
    overs = list(overs) if overs is not None else [None] * len(snapshots)
    if what == "vorticity" and options.vorticity_range is None:  # one range for every panel and the bar
        probe = FrameRenderer(domain, l0, what, replace(options, size=(64, 64)))
        options = replace(options, vorticity_range=max(probe.value_range(s, o)[1] for s, o in zip(snapshots, overs)))
    show_bar = "colorbar" in options.layers
    panel_opts = options.without("colorbar")
    panel_size = scaled_size(options.size or auto_size(domain, panel_height, what, panel_opts), options.scale)
    renderer = FrameRenderer(domain, l0, what, replace(panel_opts, size=panel_size, scale=1.0))
    ncols = int(ncols or min(len(snapshots), 6))
    nrows = -(-len(snapshots) // ncols)
    pw, ph = panel_size
    font_px = options.font_px or default_font_px(ph)
    bar_w = round(6.0 * font_px) if show_bar else 0
    sheet = Image.new("RGB", (ncols * pw + bar_w, nrows * ph), options.background)
    panels: list[Rect] = []
    for k, snap in enumerate(snapshots):
        c0, r0 = (k % ncols) * pw, (k // ncols) * ph
        sheet.paste(renderer.render_image(snap, overs[k]), (c0, r0))
        panels.append((c0, r0, c0 + pw, r0 + ph))
    bar = None
    if show_bar:
        c0 = ncols * pw + round(0.8 * font_px)
        bar = (c0, round(2.1 * font_px), c0 + max(8, font_px), sheet.height - round(2.2 * font_px))
        vrange = renderer.value_range(snapshots[0])
        draw_colorbar(sheet, bar, renderer.lut, vrange[0], vrange[1], colorbar_title(what),
                      get_font(font_px), options.foreground)
    with atomic_path(Path(out_path)) as tmp:
        sheet.save(tmp, format="PNG", compress_level=3)
    return SheetLayout(size=sheet.size, panels=panels, colorbar=bar)
