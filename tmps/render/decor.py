"""Decorations drawn with Pillow: text, colour bar, scale bar, arrows.

Pillow's text and line drawing costs well under a millisecond per item, so
these can run per frame; the frame renderer still caches the static parts.
"""

from __future__ import annotations

import math
import os
from functools import lru_cache
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .raster import RGB, Rect


@lru_cache(maxsize=32)
def get_font(size_px: int) -> ImageFont.ImageFont:
    """Return a sans-serif font of ``size_px`` pixels: matplotlib's bundled DejaVu Sans, else Pillow's default."""
    try:
        import matplotlib

        path = os.path.join(matplotlib.get_data_path(), "fonts", "ttf", "DejaVuSans.ttf")
        return ImageFont.truetype(path, int(size_px))
    except (ImportError, OSError):
        return ImageFont.load_default(size=int(size_px))


def format_tick(value: float) -> str:
    """Format a colour-bar tick value compactly, 4 significant digits (``0``, ``25``, ``0.05``, ``1200``, ``1.2e+04``)."""
    if value == 0:
        return "0"
    return f"{value:.4g}"


def colorbar_gradient(lut: np.ndarray, height: int, width: int) -> np.ndarray:
    """Return an (height, width, 3) uint8 vertical gradient: top row = last LUT entry, bottom row = first."""
    frac = np.linspace(1.0, 0.0, max(height, 1))
    idx = np.rint(frac * (len(lut) - 1)).astype(np.intp)
    return np.repeat(lut[idx][:, None, :], width, axis=1)


def draw_colorbar(im: Image.Image, rect: Rect, lut: np.ndarray, vmin: float, vmax: float,
                  title: str, font: ImageFont.ImageFont, fg: RGB, n_ticks: int = 5) -> None:
    """Draw a vertical colour bar filling pixel rectangle ``rect`` with ticks, values and ``title`` above it.

    The bar's own pixels hold only LUT colours (its outline is drawn outside
    ``rect``): the top row is the colour of ``vmax``, the bottom row that of ``vmin``.
    """
    c0, r0, c1, r1 = rect
    im.paste(Image.fromarray(colorbar_gradient(lut, r1 - r0, c1 - c0)), (c0, r0))
    draw = ImageDraw.Draw(im)
    draw.rectangle([c0 - 1, r0 - 1, c1, r1], outline=fg)
    tick_len = max(2, (c1 - c0) // 4)
    for k in range(n_ticks):
        f = k / (n_ticks - 1)
        row = round(r1 - 1 - f * (r1 - 1 - r0))
        draw.line([(c1, row), (c1 + tick_len, row)], fill=fg)
        draw.text((c1 + tick_len + 3, row), format_tick(vmin + f * (vmax - vmin)), font=font,
                  fill=fg, anchor="lm")
    title_x = min(c0, im.width - 2 - draw.textlength(title, font=font))
    draw.text((title_x, r0 - 4), title, font=font, fill=fg, anchor="ld")


def draw_scalebar(draw: ImageDraw.ImageDraw, x: int, y: int, length_px: int, label: str,
                  font: ImageFont.ImageFont, fg: RGB, thickness: int = 3) -> int:
    """Draw a horizontal bar of ``length_px`` pixels from (x, y) (its vertical middle) and ``label`` after it.

    Returns the pixel column just right of the label, for placing the next item.
    """
    half = thickness // 2
    draw.rectangle([x, y - half, x + length_px - 1, y - half + thickness - 1], fill=fg)
    tx = x + length_px + 6
    draw.text((tx, y), label, font=font, fill=fg, anchor="lm")
    return int(tx + draw.textlength(label, font=font))


def arrow_segments(x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray,
                   head_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the two arrow-head barb end points, each (N, 2), for arrows from (x0, y0) to (x1, y1) in pixels.

    Barbs are 35 % of the arrow's length (at most ``head_max`` px, at least 2 px) at +-25 degrees.
    """
    dx, dy = x1 - x0, y1 - y0
    length = np.hypot(dx, dy)
    head = np.clip(0.35 * length, 2.0, head_max)
    ang = np.arctan2(dy, dx)
    spread = math.radians(25.0)
    left = np.stack([x1 - head * np.cos(ang - spread), y1 - head * np.sin(ang - spread)], axis=1)
    right = np.stack([x1 - head * np.cos(ang + spread), y1 - head * np.sin(ang + spread)], axis=1)
    return left, right


def draw_arrows(draw: ImageDraw.ImageDraw, x0: Sequence[float], y0: Sequence[float],
                x1: Sequence[float], y1: Sequence[float], fill: RGB, width: int = 1,
                head_max: float = 6.0) -> None:
    """Draw arrows from (x0, y0) to (x1, y1), in pixel coordinates, with two-barb heads; shorter than 1 px: a dot."""
    x0, y0, x1, y1 = (np.asarray(a, dtype=np.float64) for a in (x0, y0, x1, y1))
    if x0.size == 0:
        return
    left, right = arrow_segments(x0, y0, x1, y1, head_max)
    short = np.hypot(x1 - x0, y1 - y0) < 1.0
    for k in range(x0.size):
        if short[k]:
            draw.point((x0[k], y0[k]), fill=fill)
            continue
        tip = (x1[k], y1[k])
        draw.line([(x0[k], y0[k]), tip], fill=fill, width=width)
        draw.line([tuple(left[k]), tip, tuple(right[k])], fill=fill, width=width)
