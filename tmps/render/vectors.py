"""Streamlines and velocity arrows over a frame's particle area: drawn into a Pillow image,
clipped to the area (the vectors come from ``fields.FrameFields``, the lines from
``piv.streamlines``)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from .decor import draw_arrows
from .layout import FrameLayout, line_width_px
from .piv import PivField, streamlines
from .raster import RGB


def draw_velocity_arrows(im: Image.Image, layout: FrameLayout, anchors: np.ndarray, vel: np.ndarray, window: float,
                         ref_speed: float, color: RGB) -> None:
    """Draw velocity arrows (anchors (M, 2) m, vel (M, 2) m/s), centred on their anchors, clipped to the
    particle area; ref_speed (m/s) is one window (m) long."""
    if len(anchors) == 0:
        return
    view = layout.view
    c0, r0, c1, r1 = view.clip
    cols, rows = view.to_pixel(anchors)
    k = window * view.scale / ref_speed  # px per (m/s)
    hx, hy = 0.5 * k * vel[:, 0], -0.5 * k * vel[:, 1]
    sub = im.crop((c0, r0, c1, r1))
    draw_arrows(ImageDraw.Draw(sub), cols - hx - c0, rows - hy - r0, cols + hx - c0, rows + hy - r0,
                color, width=line_width_px(layout.font_px), head_max=0.35 * window * view.scale + 2)
    im.paste(sub, (c0, r0))


def draw_streamlines(im: Image.Image, layout: FrameLayout, field: PivField, color: RGB) -> None:
    """Draw the streamlines of ``field`` (``piv.streamlines``) clipped to the particle area,
    each with one arrow head half-way along it showing the flow's direction."""
    view = layout.view
    c0, r0, c1, r1 = view.clip
    sub = im.crop((c0, r0, c1, r1))
    draw = ImageDraw.Draw(sub)
    width = line_width_px(layout.font_px)
    head = max(3.0, 0.6 * layout.font_px)
    for line in streamlines(field):
        cols, rows = view.to_pixel(line)
        cols, rows = cols - c0, rows - r0
        draw.line(list(zip(cols.tolist(), rows.tolist())), fill=color, width=width)
        seg = np.hypot(np.diff(cols), np.diff(rows))
        along = np.concatenate([[0.0], np.cumsum(seg)])
        if along[-1] < 2 * head:
            continue
        k = int(np.searchsorted(along, 0.5 * along[-1]))
        k = min(max(k, 1), len(cols) - 1)
        tip = (cols[k], rows[k])
        d = np.array([cols[k] - cols[k - 1], rows[k] - rows[k - 1]])
        d /= max(np.hypot(*d), 1e-12)
        draw_arrows(draw, [tip[0] - head * d[0]], [tip[1] - head * d[1]], [tip[0]], [tip[1]], color,
                    width=width, head_max=head)
    im.paste(sub, (c0, r0))
