"""Frame layout: where the particle area, colour bar, labels and bottom row go in an image,
and the frame's size when none is given (pixel geometry only; nothing is drawn here)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .data import Domain
from .options import DEFAULT_HEIGHT, MAX_DEFAULT_HEIGHT, MIN_PARTICLE_PX, FrameOptions
from .raster import Rect, View, fit_view


@dataclass(frozen=True)
class FrameLayout:
    """Where things go in a frame (pixel coordinates; rectangles (c0, r0, c1, r1) half-open)."""

    size: tuple[int, int]
    view: View
    font_px: int
    colorbar: Rect | None
    label_xy: tuple[int, int] | None
    bottom_y: int | None
    mean_label_xy: tuple[int, int] | None = None  # second label row of time-mean frames


def default_font_px(height: int) -> int:
    """Return the default text size (px) for an image ``height`` px tall."""
    return max(9, round(height / 40))


def line_width_px(font_px: int) -> int:
    """Width (px) of arrows and streamlines: 1 px, growing with the text for large frames."""
    return max(1, round(font_px / 15))


def _margins(layers: frozenset, font_px: int, bottom_row: bool,
             mean_row: bool = False) -> tuple[int, int, int, int]:
    """Return (left, top, right, bottom) margins (px) around the particle area for the layers drawn
    (``mean_row``: a second label row, for time-mean frames)."""
    pad = max(4, font_px // 2)
    top = round((3.4 if mean_row else 2.0) * font_px) if "labels" in layers else pad
    bottom = round(2.2 * font_px) if bottom_row else pad
    right = round(6.0 * font_px) if "colorbar" in layers else pad
    return pad, top, right, bottom


def _has_bottom_row(what: str, options: FrameOptions) -> bool:
    """Tell whether a frame has a row under the particles (scale bar and/or reference arrow)."""
    return "scalebar" in options.layers or (what == "velocity" and "arrows" in options.layers)


def auto_size(domain: Domain, height: int, what: str, options: FrameOptions) -> tuple[int, int]:
    """Return (width, height) px for an image ``height`` px tall whose particle area fits the domain's aspect.

    The width is even (video encoders need that) and between 240 and 2400 px.
    """
    font_px = options.font_px or default_font_px(height)
    left, top, right, bottom = _margins(options.layers, font_px, _has_bottom_row(what, options),
                                        options.average_s is not None)
    (x0, y0), (x1, y1) = domain
    plot_h = max(height - top - bottom, 1)
    width = left + right + plot_h * (x1 - x0) / max(y1 - y0, 1e-12)
    width = int(min(max(width, 240), 2400))
    return width + (width % 2), int(height)


def default_size(domain: Domain, l0: float, what: str, options: FrameOptions) -> tuple[int, int]:
    """The frame size (width, height) px when none is given: DEFAULT_HEIGHT tall, or taller
    until a particle (l0) spans MIN_PARTICLE_PX pixels, at most MAX_DEFAULT_HEIGHT; the
    width follows the domain's aspect (``auto_size``)."""
    height = DEFAULT_HEIGHT
    for _ in range(4):  # the margins grow with the text, which grows with the height: iterate
        size = auto_size(domain, height, what, options)
        px = compute_layout(size, domain, what, options).view.scale * l0
        if px >= MIN_PARTICLE_PX * (1 - 1e-9) or height >= MAX_DEFAULT_HEIGHT:
            break
        height = min(MAX_DEFAULT_HEIGHT, int(math.ceil(height * MIN_PARTICLE_PX / px)) + 1)
        height += height % 2  # even, as video encoders need
    return auto_size(domain, height, what, options)


def scaled_size(size: tuple[int, int], scale: float) -> tuple[int, int]:
    """``size`` (width, height) px times ``scale``, the width kept even (video encoders need it)."""
    w, h = (max(16, int(round(v * scale))) for v in size)
    return w + (w % 2), h


def compute_layout(size: tuple[int, int], domain: Domain, what: str, options: FrameOptions) -> FrameLayout:
    """Place the particle area, colour bar, time label and bottom row in an image of ``size`` (width, height) px.

    The domain is scaled to fit (equal aspect); the domain and its colour bar
    are centred together horizontally, the domain vertically.
    """
    width, height = size
    font_px = options.font_px or default_font_px(height)
    bottom_row = _has_bottom_row(what, options)
    mean_row = options.average_s is not None
    left, top, right, bottom = _margins(options.layers, font_px, bottom_row, mean_row)
    area = (left, top, max(width - right, left + 1), max(height - bottom, top + 1))
    fitted = fit_view(domain, area)
    (x0, _), (x1, _) = domain
    data_w = (x1 - x0) * fitted.scale
    ox = max(float(left), 0.5 * (width - data_w - right + left))
    has_bar = "colorbar" in options.layers
    bar_c0 = int(round(ox + data_w)) + round(0.8 * font_px)
    clip = (left, top, min(bar_c0 - 2, width - left) if has_bar else width - left, height - bottom)
    view = replace(fitted, ox=ox, clip=clip)
    colorbar = None
    if has_bar:
        r0 = max(top, round(1.8 * font_px)) + round((1.0 if mean_row else 0.3) * font_px)  # title below the labels
        r1 = max(height - bottom - round(0.5 * font_px), r0 + 2)
        colorbar = (bar_c0, r0, bar_c0 + max(8, font_px), r1)
    label_xy = mean_xy = None
    if "labels" in options.layers:
        label_xy = (int(round(ox)) + 2, round(0.9 * font_px) if mean_row else top // 2)
        mean_xy = (label_xy[0], round(2.3 * font_px)) if mean_row else None
    bottom_y = height - bottom // 2 if bottom_row else None
    return FrameLayout(size=(int(width), int(height)), view=view, font_px=font_px,
                       colorbar=colorbar, label_xy=label_xy, bottom_y=bottom_y, mean_label_xy=mean_xy)

