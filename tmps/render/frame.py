"""Rendering one pressure or velocity frame from particle arrays to an RGB image or PNG.

The expensive, unchanging parts of a frame (background, colour bar with its
labels, scale bar, reference arrow) are drawn once per renderer and cached;
per frame only the particle discs (numpy splat), the arrows and the time label
are drawn. ``render_frame`` keeps a small cache of renderers so a solver can
call it every few simulated seconds at little cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

import numpy as np
from PIL import Image, ImageDraw

from ..outputs.files import atomic_path
from .data import DUMMY, FLUID, WALL, Domain, domain_from_particles
from .decor import draw_arrows, draw_colorbar, draw_scalebar, get_font
from .piv import PivField, default_window, grid_for_domain, mean_field, piv_from_snapshot, streamlines, vorticity
from .raster import RGB, Rect, View, colormap_lut, fit_view, map_colors, nice_number, splat_discs
from . import smooth

#: Layers a frame may draw; all are drawn by default.
LAYERS = ("fluid", "walls", "dummies", "arrows", "colorbar", "labels", "scalebar")
#: What a frame shows.
KINDS = ("pressure", "velocity", "vorticity")
#: Smallest default image height (px) when no size is given; the width follows the domain's aspect.
DEFAULT_HEIGHT = 600
#: A default frame grows until a particle (l0) is this many pixels across ...
MIN_PARTICLE_PX = 3.0
#: ... but not beyond this height (px): a frame's cost grows with its pixel count.
MAX_DEFAULT_HEIGHT = 1200
#: Largest frame side (px) any --size or --scale may ask for (a frame of 8192 x 8192 px is 200 MB in memory).
MAX_FRAME_PX = 8192
#: How fluid is drawn: one disc per particle, or the particles' values interpolated to pixels.
FIELDS = ("particles", "smooth")


@dataclass(frozen=True)
class FrameOptions:
    """Look of a frame. Hashable, so renderers can be cached by it.

    size: (width, height) px, or None for DEFAULT_HEIGHT tall and as wide as the domain needs.
    p_range: pressure (Pa) mapped to the colour map's ends; values outside clamp.
    speed_range: speed (m/s) for the colour map's ends; None: 0 to a round number above the frame's top speed.
    vorticity_range: |omega| (1/s) at the ends of the diverging map of vorticity frames; None: a round
        number above the frame's 98th percentile.
    arrows: 'piv' (one mean vector per window) or 'particles' (one particle per window).
    window: PIV window side (m); None: 15/512 of the domain's longer side, as in the paper's PIV.
    ref_speed: speed (m/s) whose arrow is one window long (the reference arrow); None: the top of the speed range.
    font_px: text size (px); None: height/40, at least 9 px.
    disc_scale: drawn disc diameter in units of l0 (1 = true size; a little more closes sampling gaps
        when discs are only 1-2 px across).
    cover: coverage-aware fluid discs (``cover_radii``): each disc's radius follows the
        distance to the particle's third-nearest neighbour, so the gaps of a disordered lattice
        close while the free surface stays within 0.2 l0 of its true-size place; an isolated
        particle (a splash) keeps its true size.  False: every disc at the true size.
    field: 'particles' (a disc per fluid particle) or 'smooth' (``smooth``: values interpolated
        to pixels with a Wendland C2 kernel, Shepard-normalised, shown where the discs would be).
    average_s: the frames are time means over windows of this many seconds (``smooth``); only
        sets the label row here, the caller passes each frame's snapshots (``render_image``).
    streamlines: draw streamlines of the PIV field on velocity and vorticity frames.
    scale: multiply the frame size (default or ``size``), and so its text and lines, by this.
    """

    size: tuple[int, int] | None = None
    p_range: tuple[float, float] = (0.0, 100.0)
    pressure_cmap: str = "jet"
    speed_range: tuple[float, float] | None = None
    speed_cmap: str = "YlOrRd"
    vorticity_range: float | None = None  # 1/s: the colour map spans -this..+this; None: from the frame
    layers: frozenset = field(default_factory=lambda: frozenset(LAYERS))
    arrows: str = "piv"
    window: float | None = None
    ref_speed: float | None = None
    background: RGB = (255, 255, 255)
    foreground: RGB = (0, 0, 0)
    wall_color: RGB = (128, 128, 128)
    dummy_color: RGB = (205, 205, 205)
    arrow_color: RGB = (0, 0, 0)
    font_px: int | None = None
    time_format: str = "t = {t:.3f} s"
    disc_scale: float = 1.0
    cover: bool = True
    field: str = "particles"
    average_s: float | None = None
    streamlines: bool = False
    streamline_color: RGB = (20, 20, 20)
    scale: float = 1.0

    def __post_init__(self):
        """Normalise list arguments to tuples / frozensets so options stay hashable."""
        for name in ("size", "p_range", "speed_range", "background", "foreground", "wall_color",
                     "dummy_color", "arrow_color", "streamline_color"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(value))
        object.__setattr__(self, "layers", frozenset(self.layers))

    def without(self, *layers: str) -> "FrameOptions":
        """Return a copy with ``layers`` switched off."""
        return replace(self, layers=frozenset(self.layers) - set(layers))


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


def colorbar_title(what: str) -> str:
    """Return the colour bar title, with units, for frames of kind ``what``."""
    return {"pressure": "p [Pa]", "velocity": "|u| [m/s]", "vorticity": "vorticity [1/s]"}[what]


VORTICITY_CMAP = "RdBu_r"  # diverging, white at 0: counter-clockwise (positive) red, clockwise blue


def speed_of(snapshot: Mapping[str, np.ndarray]) -> np.ndarray:
    """Return particle speeds |vel| (m/s)."""
    vel = np.asarray(snapshot["vel"], dtype=np.float64)
    return np.hypot(vel[:, 0], vel[:, 1])


def auto_speed_max(speeds: np.ndarray) -> float:
    """Return a round speed (m/s) at or above the largest finite one of ``speeds`` (at least 1 mm/s)."""
    speeds = np.asarray(speeds, dtype=np.float64)
    speeds = speeds[np.isfinite(speeds)]
    top = float(speeds.max()) if speeds.size else 0.0
    return nice_number(max(top, 1e-3), up=True)


_COVER_LAST = None  # (key, pos, radii) of the last call
COVER_FACTOR = 0.7  # of the third-nearest distance; l0 / sqrt(3) = 0.577 l0 covers the perfect lattice


def cover_radii(pos: np.ndarray, l0: float) -> np.ndarray:
    """Drawn radius (m) of each fluid particle so that a disordered lattice leaves no gaps:
    COVER_FACTOR (0.7) times the distance to the third-nearest particle of any kind (a wall
    particle counts: the gap between fluid and wall closes too), between the true
    radius l0 / 2 and 0.9 l0; the true radius for a particle whose nearest neighbour is
    beyond 1.5 l0 (a splash).  Discs of radius l0 / sqrt(3) just cover the perfect
    triangular lattice; a disordered one needs more where its particles spread apart, and
    the third-nearest distance measures that locally.  A surface particle has at least three
    neighbours at about l0, so the surface moves out by about 0.2 l0: sharp to within one
    particle.  Measured on the default pipe run (l0 = 1.38 mm, 426 x 600 px frames), the
    share of background pixels inside the tank water: 0.0-0.1 % at 0, 0.3, 0.4 and 1 s,
    against 9.4-13.9 % with true-size discs (0.9-1.1 % with the factor 0.62)."""
    global _COVER_LAST
    key = (id(pos), pos.shape, float(l0))
    if _COVER_LAST is not None and _COVER_LAST[0] == key and _COVER_LAST[1] is pos:
        return _COVER_LAST[2]  # the same snapshot's other frame kind (the cache holds pos, so its id is not reused)
    from scipy.spatial import cKDTree

    out = np.full(len(pos), 0.5 * l0)
    ok = np.isfinite(pos).all(axis=1)  # a blown-up particle keeps the true size (it is not drawn)
    k = min(4, int(ok.sum()))
    if k < 2:
        return out
    d, _ = cKDTree(pos[ok]).query(pos[ok], k=k)
    r = np.clip(COVER_FACTOR * d[:, k - 1], 0.5 * l0, 0.9 * l0)
    out[ok] = np.where(d[:, 1] > 1.5 * l0, 0.5 * l0, r)
    _COVER_LAST = (key, pos, out)
    return out


class FrameRenderer:
    """Renders frames of one kind ('pressure' or 'velocity') for one domain (m) and particle spacing l0 (m)."""

    def __init__(self, domain: Domain, l0: float, what: str = "pressure",
                 options: FrameOptions | None = None):
        """Fix the layout and colour map; ``domain`` = ((xmin, ymin), (xmax, ymax)) m is the field of view."""
        if what not in KINDS:
            raise ValueError(f"what must be one of {KINDS}, got {what!r}")
        self.options = options or FrameOptions()
        unknown = set(self.options.layers) - set(LAYERS)
        if unknown:
            raise ValueError(f"unknown layers {sorted(unknown)}; known: {LAYERS}")
        if self.options.arrows not in ("piv", "particles"):
            raise ValueError("arrows must be 'piv' or 'particles'")
        if self.options.field not in FIELDS:
            raise ValueError(f"field must be one of {FIELDS}, got {self.options.field!r}")
        if self.options.average_s is not None and self.options.field != "smooth":
            raise ValueError("time means (average_s) need field='smooth'")
        if not self.options.scale > 0:
            raise ValueError(f"scale must be positive, got {self.options.scale!r}")
        self.what = what
        self.domain = ((float(domain[0][0]), float(domain[0][1])), (float(domain[1][0]), float(domain[1][1])))
        self.l0 = float(l0)
        if self.options.size:
            size = scaled_size(self.options.size, self.options.scale)
        else:
            size = default_size(self.domain, self.l0, what, self.options)
            if self.options.scale != 1.0:
                size = auto_size(self.domain, scaled_size(size, self.options.scale)[1], what, self.options)
        if max(size) > MAX_FRAME_PX:
            raise ValueError(f"a frame of {size[0]}x{size[1]} px is larger than {MAX_FRAME_PX} px on a side; "
                             "choose a smaller --scale or --size")
        self.layout = compute_layout(size, self.domain, what, self.options)
        cmap = {"pressure": self.options.pressure_cmap, "velocity": self.options.speed_cmap,
                "vorticity": VORTICITY_CMAP}[what]
        self.lut = colormap_lut(cmap)
        self.window = float(self.options.window or default_window(self.domain))
        self._static: dict[tuple[float, float, float], np.ndarray] = {}
        self._vort = None  # (the snapshot's pos, omega, PivField) of the last snapshot
        self._mean = None  # (the snapshots' pos arrays, omega, mean PivField) of the last time mean
        self._pixels: dict[int, tuple] = {}  # id(pos) -> (pos, pixel values, mask): smooth samples, newest last

    @property
    def view(self) -> View:
        """The data-to-pixel map of this renderer's frames."""
        return self.layout.view

    def value_range(self, snapshot: Mapping[str, np.ndarray], over=None) -> tuple[float, float]:
        """Return the (vmin, vmax) mapped to the colour map's ends for ``snapshot`` (Pa, m/s or 1/s;
        ``over``: the snapshots of a time mean, see ``render_image``)."""
        if self.what == "pressure":
            return tuple(map(float, self.options.p_range))
        if self.what == "vorticity":  # centred on 0: a round value at the 98th percentile of |omega|
            if self.options.vorticity_range is not None:
                top = float(self.options.vorticity_range)
            else:
                w = np.abs(self.mean_vorticity(over or [snapshot])[0])
                w = w[np.isfinite(w)]
                top = nice_number(max(float(np.percentile(w, 98)) if w.size else 0.0, 1e-3), up=True)
            return -top, top
        if self.options.speed_range is not None:
            return tuple(map(float, self.options.speed_range))
        fluid = np.asarray(snapshot["kind"]) == FLUID
        return 0.0, auto_speed_max(speed_of(snapshot)[fluid])

    def vorticity_grid(self, snapshot: Mapping[str, np.ndarray]):
        """(omega (ny, nx) in 1/s, the PivField) of the snapshot on this renderer's window grid
        (``piv.vorticity``), computed once per snapshot."""
        if self._vort is None or self._vort[0] is not snapshot["pos"]:  # holding pos keeps its identity unique
            f = piv_from_snapshot(snapshot, self.domain, self.window)
            self._vort = (snapshot["pos"], vorticity(f), f)
        return self._vort[1], self._vort[2]

    def mean_vorticity(self, snapshots) -> tuple[np.ndarray, PivField]:
        """(omega (ny, nx) 1/s, PivField) of one snapshot, or of a time mean: the mean of the
        snapshots' vorticity grids (each window over the snapshots where it holds fluid) and
        the count-weighted mean PIV field (``piv.mean_field``)."""
        if len(snapshots) == 1:
            return self.vorticity_grid(snapshots[0])
        key = [s["pos"] for s in snapshots]  # the last mean is kept: range, fluid and streamlines share it
        if self._mean is None or len(self._mean[0]) != len(key) or any(a is not b for a, b in zip(self._mean[0], key)):
            fields = [piv_from_snapshot(s, self.domain, self.window) for s in snapshots]
            grids = np.stack([vorticity(f) for f in fields])
            n = np.isfinite(grids).sum(axis=0)
            omega = np.where(n > 0, np.nansum(grids, axis=0) / np.maximum(n, 1), np.nan)
            self._mean = (key, omega, mean_field(fields))
        return self._mean[1], self._mean[2]

    def piv_field(self, snapshot: Mapping[str, np.ndarray], over=None) -> PivField:
        """The PIV field of ``snapshot``, or the mean field over the snapshots ``over`` (both kept
        by ``mean_vorticity``, so arrows, streamlines and vorticity bin the particles once)."""
        return self.mean_vorticity(over if over and len(over) > 1 else [snapshot])[1]

    def _window_of(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
        """(iy, ix, ny, nx): the PIV window of each point (m) on this renderer's grid."""
        origin, (ny, nx) = grid_for_domain(self.domain, self.window)
        ix = np.floor((pos[:, 0] - origin[0]) / self.window).astype(np.int64)
        iy = np.floor((pos[:, 1] - origin[1]) / self.window).astype(np.int64)
        return iy, ix, ny, nx

    def ref_speed(self, vrange: tuple[float, float]) -> float:
        """Return the speed (m/s) drawn as an arrow one window long."""
        if self.options.ref_speed:
            return float(self.options.ref_speed)
        return nice_number(max(abs(vrange[1]), 1e-9), up=True)

    def static_layer(self, vrange: tuple[float, float], ref_speed: float) -> np.ndarray:
        """Return the cached (H, W, 3) uint8 image of the decorations that do not change between frames."""
        key = (vrange[0], vrange[1], ref_speed)
        if key not in self._static:
            if len(self._static) > 16:
                self._static.clear()
            self._static[key] = self._draw_static(vrange, ref_speed)
        return self._static[key]

    def _draw_static(self, vrange: tuple[float, float], ref_speed: float) -> np.ndarray:
        """Draw background, colour bar, scale bar and reference arrow into a new image."""
        opt, lay = self.options, self.layout
        im = Image.new("RGB", lay.size, opt.background)
        font = get_font(lay.font_px)
        if lay.colorbar is not None:
            draw_colorbar(im, lay.colorbar, self.lut, vrange[0], vrange[1], colorbar_title(self.what), font,
                          opt.foreground)
        if lay.bottom_y is not None:
            draw = ImageDraw.Draw(im)
            x = int(round(max(lay.view.ox, lay.view.clip[0])))
            if "scalebar" in opt.layers:
                x = self._draw_scalebar(draw, x, font) + 2 * lay.font_px
            if self.what == "velocity" and "arrows" in opt.layers:
                length = self.window * lay.view.scale
                y = lay.bottom_y
                draw_arrows(draw, [x], [y], [x + length], [y], opt.foreground, width=line_width_px(lay.font_px),
                            head_max=0.5 * lay.font_px)
                draw.text((x + length + 6, y), f"{ref_speed:g} m/s", font=font, fill=opt.foreground,
                          anchor="lm")
        arr = np.array(im)
        arr.setflags(write=False)
        return arr

    def _draw_scalebar(self, draw: ImageDraw.ImageDraw, x: int, font) -> int:
        """Draw a round-length scale bar (mm) about a fifth of the domain wide; return the column after it."""
        (x0, _), (x1, _) = self.domain
        length_mm = nice_number(max(0.2 * (x1 - x0) * 1e3, 1e-6), up=False)
        length_px = max(1, int(round(length_mm * 1e-3 * self.layout.view.scale)))
        thick = max(2, self.layout.font_px // 5)
        return draw_scalebar(draw, x, self.layout.bottom_y, length_px, f"{length_mm:g} mm", font,
                             self.options.foreground, thickness=thick)

    def _splat_particles(self, canvas: np.ndarray, snapshot: Mapping[str, np.ndarray],
                         vrange: tuple[float, float], over=None) -> None:
        """Draw dummies, walls, then fluid: discs of diameter l0 (times disc_scale) coloured by pressure, speed
        or vorticity, or the smooth field (``field='smooth'``; over the snapshots ``over`` for a time mean)."""
        opt, view = self.options, self.layout.view
        kind = np.asarray(snapshot["kind"])
        cols, rows = view.to_pixel(snapshot["pos"])
        radius = 0.5 * self.options.disc_scale * self.l0 * view.scale
        for layer, k, color in (("dummies", DUMMY, opt.dummy_color), ("walls", WALL, opt.wall_color)):
            if layer in opt.layers:
                sel = kind == k
                splat_discs(canvas, cols[sel], rows[sel], radius, np.array(color, np.uint8), view.clip)
        if "fluid" in opt.layers:
            sel = kind == FLUID
            if opt.field == "smooth":
                self._paint_smooth(canvas, over or [snapshot], vrange)
                return
            if opt.cover and sel.sum() > 4:
                self._splat_cover(canvas, snapshot, sel, cols, rows, vrange)
                return
            values = self._fluid_values(snapshot, sel)
            colors = map_colors(values, vrange[0], vrange[1], self.lut)
            splat_discs(canvas, cols[sel], rows[sel], radius, colors, view.clip)

    def _fluid_values(self, snapshot, sel) -> np.ndarray:
        if self.what == "pressure":
            return np.asarray(snapshot["p"])[sel]
        if self.what == "vorticity":  # each particle shows the vorticity of its PIV window
            w = self.vorticity_grid(snapshot)[0]
            iy, ix, ny, nx = self._window_of(np.asarray(snapshot["pos"], dtype=np.float64)[sel])
            return np.nan_to_num(w[np.clip(iy, 0, ny - 1), np.clip(ix, 0, nx - 1)], nan=0.0)
        return speed_of(snapshot)[sel]

    def _splat_cover(self, canvas, snapshot, sel, cols, rows, vrange) -> None:
        """Fluid discs of the coverage-aware radii (``cover_radii``), the largest first so that
        true-size discs (surface, lattice) are painted over any enlarged neighbour."""
        view = self.layout.view
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        radii = cover_radii(pos, self.l0)[sel] * self.options.disc_scale
        colors = map_colors(self._fluid_values(snapshot, sel), vrange[0], vrange[1], self.lut)
        c, r = cols[sel], rows[sel]
        levels = np.round(radii / (0.1 * self.l0)) * 0.1 * self.l0  # bins of 0.1 l0: five splat passes at most
        for rad in np.unique(levels)[::-1]:
            m = levels == rad
            splat_discs(canvas, c[m], r[m], rad * view.scale, colors[m], view.clip)

    def fluid_radii(self, snapshot: Mapping[str, np.ndarray]) -> np.ndarray:
        """Drawn radius (m) of every particle's fluid disc: ``cover_radii`` (or l0 / 2 with
        ``cover`` off), times ``disc_scale``."""
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        r = cover_radii(pos, self.l0) if self.options.cover and len(pos) > 4 else np.full(len(pos), 0.5 * self.l0)
        return r * self.options.disc_scale

    def pixel_sample(self, snapshot: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """One snapshot on the pixels of the particle area (``smooth``): (values (h, w, k),
        fluid mask (h, w)).  Values: Shepard-interpolated pressure (Pa, k = 1) or velocity
        (m/s, k = 2) of the fluid particles; none (k = 0) for vorticity, which comes from its
        window grid.  The mask: the fluid discs' outline, its gaps filled (``smooth.FILL_FRACTION``).
        A few are cached (time means reuse them)."""
        key = id(snapshot["pos"])
        hit = self._pixels.get(key)
        if hit is not None and hit[0] is snapshot["pos"]:
            return hit[1], hit[2]
        view, clip = self.layout.view, self.layout.view.clip
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        sel = np.asarray(snapshot["kind"]) == FLUID
        cols, rows = view.to_pixel(pos[sel])
        mask = smooth.coverage_mask(cols, rows, self.fluid_radii(snapshot)[sel] * view.scale, clip)
        if self.what == "pressure":
            values = np.asarray(snapshot["p"], dtype=np.float64)[sel][:, None]
        elif self.what == "velocity":
            values = np.asarray(snapshot["vel"], dtype=np.float64)[sel]
        else:
            values = np.zeros((int(sel.sum()), 0))
        radius_px = smooth.support_px(self.l0, view)
        pix, wsum = smooth.shepard(cols, rows, values, radius_px, clip)
        mask |= wsum >= smooth.FILL_FRACTION * smooth.interior_kernel_sum(radius_px, self.l0 * view.scale)
        pix = pix.astype(np.float32)
        if len(self._pixels) >= 24:
            self._pixels.pop(next(iter(self._pixels)))
        self._pixels[key] = (snapshot["pos"], pix, mask)
        return pix, mask

    def smooth_image(self, snapshots) -> tuple[np.ndarray, np.ndarray]:
        """(value (h, w), mask (h, w)) on the particle area's pixels: the smooth field of one
        snapshot or the time mean over ``snapshots`` (``smooth.time_mean``): pressure (Pa),
        speed of the interpolated velocity (m/s), or vorticity (1/s, the window grid
        interpolated bilinearly)."""
        values, mask = smooth.time_mean([self.pixel_sample(s) for s in snapshots])
        if self.what == "pressure":
            return values[..., 0], mask
        if self.what == "velocity":
            return np.hypot(values[..., 0], values[..., 1]), mask
        omega = self.mean_vorticity(list(snapshots))[0]
        origin, _ = grid_for_domain(self.domain, self.window)
        return smooth.grid_to_pixels(omega, origin, self.window, self.layout.view, self.layout.view.clip), mask

    def _paint_smooth(self, canvas: np.ndarray, snapshots, vrange: tuple[float, float]) -> None:
        """Paint the smooth field (``smooth_image``) on the fluid pixels of the particle area."""
        value, mask = self.smooth_image(snapshots)
        c0, r0, c1, r1 = self.layout.view.clip
        h, w = smooth.clip_shape(self.layout.view.clip)
        region = canvas[r0:r0 + h, c0:c0 + w]
        region[mask] = map_colors(np.nan_to_num(value[mask], nan=0.0), vrange[0], vrange[1], self.lut)

    def arrow_vectors(self, snapshot: Mapping[str, np.ndarray], over=None) -> tuple[np.ndarray, np.ndarray]:
        """Return arrow anchor points (M,2) m and velocities (M,2) m/s: window means ('piv') or one
        particle per window; for a time mean (``over``) always the mean window field."""
        if self.options.arrows == "piv" or (over and len(over) > 1):
            f = self.piv_field(snapshot, over)
            ok = f.valid
            return np.stack([f.x[ok], f.y[ok]], axis=1), np.stack([f.u[ok], f.v[ok]], axis=1)
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        vel = np.asarray(snapshot["vel"], dtype=np.float64)
        keep = (np.asarray(snapshot["kind"]) == FLUID) & np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)
        pos, vel = pos[keep], vel[keep]
        iy, ix, _, nx = self._window_of(pos)
        _, first = np.unique(iy * (nx + 2) + ix, return_index=True)
        return pos[first], vel[first]

    def _draw_arrows(self, im: Image.Image, snapshot: Mapping[str, np.ndarray], ref_speed: float,
                     over=None) -> None:
        """Draw velocity arrows, centred on their anchors, clipped to the particle area; ref_speed is one window long."""
        anchors, vel = self.arrow_vectors(snapshot, over)
        if len(anchors) == 0:
            return
        view = self.layout.view
        c0, r0, c1, r1 = view.clip
        cols, rows = view.to_pixel(anchors)
        k = self.window * view.scale / ref_speed  # px per (m/s)
        hx, hy = 0.5 * k * vel[:, 0], -0.5 * k * vel[:, 1]
        sub = im.crop((c0, r0, c1, r1))
        draw_arrows(ImageDraw.Draw(sub), cols - hx - c0, rows - hy - r0, cols + hx - c0, rows + hy - r0,
                    self.options.arrow_color, width=line_width_px(self.layout.font_px),
                    head_max=0.35 * self.window * view.scale + 2)
        im.paste(sub, (c0, r0))

    def _draw_streamlines(self, im: Image.Image, field: PivField) -> None:
        """Draw the streamlines of ``field`` (``piv.streamlines``) clipped to the particle area,
        each with one arrow head half-way along it showing the flow's direction."""
        view = self.layout.view
        c0, r0, c1, r1 = view.clip
        sub = im.crop((c0, r0, c1, r1))
        draw = ImageDraw.Draw(sub)
        width = line_width_px(self.layout.font_px)
        head = max(3.0, 0.6 * self.layout.font_px)
        color = self.options.streamline_color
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

    def mean_label(self, over) -> str:
        """The second label row of a time-mean frame: its window and snapshot count."""
        ts = [float(s["t"]) for s in over if s.get("t") is not None]
        if not ts:
            return f"mean over {len(over)} snapshots"
        noun = "snapshot" if len(over) == 1 else "snapshots"
        return f"mean over {min(ts):.3f}\u2013{max(ts):.3f} s, {len(over)} {noun}"

    def render_image(self, snapshot: Mapping[str, np.ndarray], over=None) -> Image.Image:
        """Render ``snapshot`` (arrays as in a snap_*.npz) to a Pillow RGB image.

        ``over``: the snapshots of a time mean (the frame's own among them; ``smooth``
        view only): the fluid shows the mean field over them, arrows and streamlines the
        mean window field, and a second label row says so.  ``None``: ``snapshot`` alone."""
        if over is not None and self.options.field != "smooth":
            raise ValueError("a time mean needs field='smooth'")
        over = list(over) if over else None
        vrange = self.value_range(snapshot, over)
        ref = self.ref_speed(vrange)
        canvas = self.static_layer(vrange, ref).copy()
        self._splat_particles(canvas, snapshot, vrange, over)
        im = Image.fromarray(canvas)
        if self.options.streamlines and self.what in ("velocity", "vorticity"):
            self._draw_streamlines(im, self.piv_field(snapshot, over))
        if self.what == "velocity" and "arrows" in self.options.layers:
            self._draw_arrows(im, snapshot, ref, over)
        font = get_font(self.layout.font_px)
        if self.layout.label_xy is not None and snapshot.get("t") is not None:
            ImageDraw.Draw(im).text(self.layout.label_xy, self.options.time_format.format(t=float(snapshot["t"])),
                                    font=font, fill=self.options.foreground, anchor="lm")
        if self.layout.mean_label_xy is not None:
            text = self.mean_label(over or [snapshot])
            ImageDraw.Draw(im).text(self.layout.mean_label_xy, text, font=font, fill=self.options.foreground,
                                    anchor="lm")
        return im

    def render(self, snapshot: Mapping[str, np.ndarray], over=None) -> np.ndarray:
        """Render ``snapshot`` (or its time mean ``over``) to an (H, W, 3) uint8 RGB array."""
        return np.asarray(self.render_image(snapshot, over))

    def save(self, snapshot: Mapping[str, np.ndarray], path: Path, over=None) -> Path:
        """Render ``snapshot`` (or its time mean ``over``) and write it atomically as a PNG at ``path``;
        return the path."""
        path = Path(path)
        im = self.render_image(snapshot, over)
        with atomic_path(path) as tmp:
            im.save(tmp, format="PNG", compress_level=1)
        return path


_RENDERERS: dict[tuple, FrameRenderer] = {}


def get_renderer(domain: Domain, l0: float, what: str = "pressure",
                 options: FrameOptions | None = None) -> FrameRenderer:
    """Return a cached FrameRenderer for these arguments (at most 8 are kept)."""
    options = options or FrameOptions()
    key = (tuple(map(tuple, domain)), float(l0), what, options)
    if key not in _RENDERERS:
        if len(_RENDERERS) >= 8:
            _RENDERERS.pop(next(iter(_RENDERERS)))
        _RENDERERS[key] = FrameRenderer(domain, l0, what, options)
    return _RENDERERS[key]


def frame_path(directory: Path, index: int, prefix: str = "frame") -> Path:
    """Return ``directory/{prefix}_{index:06d}.png``, the frame naming video tools read in order."""
    return Path(directory) / f"{prefix}_{int(index):06d}.png"


def render_frame(snapshot: Mapping[str, np.ndarray], path: Path, *, what: str = "pressure",
                 l0: float | None = None, domain: Domain | None = None,
                 options: FrameOptions | None = None) -> Path:
    """Render one frame from in-memory arrays (names as in snap_*.npz) to a PNG at ``path``; meant for calls during a run.

    ``l0`` (m) defaults to ``snapshot["l0"]``. ``domain`` ((xmin, ymin), (xmax,
    ymax)) m is the field of view: pass the manifest's domain so every frame of
    a run has the same view; without it, the particles' bounding box padded by
    l0 is used. Renderers are cached, so repeated calls only pay for the particles.
    """
    if l0 is None:
        if snapshot.get("l0") is None:
            raise ValueError("render_frame needs l0 (m): pass l0= or include 'l0' in the arrays")
        l0 = float(snapshot["l0"])
    if domain is None:
        domain = domain_from_particles(snapshot["pos"], snapshot.get("kind"), l0)
    return get_renderer(domain, l0, what, options).save(snapshot, path)
