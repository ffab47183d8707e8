"""Rendering one pressure, velocity or vorticity frame from particle arrays to an RGB image or PNG.

A ``FrameRenderer`` fixes one frame kind's layout (``layout``), colour scale (``scales``) and
decorations; the decorations that do not change between frames (background, colour bar with its
labels, scale bar, reference arrow) are drawn once and kept.  Per frame it paints the fluid
(``fields``: particle discs or the smooth field, PIV and vorticity), the streamlines and arrows
(``vectors``) and the time label.  Every cache belongs to an object: the static layers and the
fields to their renderer, a few renderers to a ``Renderers`` (``render_frame`` keeps its own,
so a solver can call it every few simulated seconds at little cost).

The names of ``options``, ``layout``, ``scales`` and ``fields`` that callers import from here
stay importable from here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from PIL import Image, ImageDraw

from ..outputs.files import atomic_path
from .data import DUMMY, FLUID, WALL, Domain, domain_from_particles
from .decor import draw_arrows, draw_colorbar, draw_scalebar, get_font
from .fields import COVER_FACTOR, CoverCache, FrameFields, cover_radii
from .layout import (FrameLayout, auto_size, compute_layout, default_font_px, default_size, line_width_px,
                     scaled_size)
from .options import (DEFAULT_HEIGHT, FIELDS, KINDS, LAYERS, MAX_DEFAULT_HEIGHT, MAX_FRAME_PX, MIN_PARTICLE_PX,
                      FrameOptions)
from .piv import default_window
from .raster import View, colormap_lut, map_colors, nice_number, splat_discs
from .scales import VORTICITY_CMAP, auto_speed_max, colorbar_title, frame_cmap, speed_of
from .vectors import draw_streamlines, draw_velocity_arrows
from . import smooth

__all__ = ["COVER_FACTOR", "DEFAULT_HEIGHT", "FIELDS", "KINDS", "LAYERS", "MAX_DEFAULT_HEIGHT", "MAX_FRAME_PX",
           "MIN_PARTICLE_PX", "VORTICITY_CMAP", "CoverCache", "FrameLayout", "FrameOptions", "FrameRenderer",
           "Renderers", "auto_size", "auto_speed_max", "colorbar_title", "compute_layout", "cover_radii",
           "default_font_px", "default_size", "frame_path", "get_renderer", "line_width_px", "render_frame",
           "scaled_size", "speed_of"]


class FrameRenderer:
    """Renders frames of one kind ('pressure' or 'velocity') for one domain (m) and particle spacing l0 (m)."""

    def __init__(self, domain: Domain, l0: float, what: str = "pressure",
                 options: FrameOptions | None = None, cover_cache: CoverCache | None = None):
        """Fix the layout and colour map; ``domain`` = ((xmin, ymin), (xmax, ymax)) m is the field of view.
        ``cover_cache``: the fluid discs' radii shared with other renderers of the same snapshots
        (``fields.CoverCache``); None: this renderer's own."""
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
        self.lut = colormap_lut(frame_cmap(what, self.options))
        self.window = float(self.options.window or default_window(self.domain))
        self._static: dict[tuple[float, float, float], np.ndarray] = {}
        self.fields = FrameFields(self.domain, self.l0, what, self.layout, self.window, self.options.cover,
                                  self.options.disc_scale, self.options.arrows, cover_cache)

    @property
    def view(self) -> View:
        """The data-to-pixel map of this renderer's frames."""
        return self.layout.view

    # the fields this renderer draws, computed and kept by ``self.fields`` (fields.FrameFields)
    def vorticity_grid(self, snapshot: Mapping[str, np.ndarray]):
        """``FrameFields.vorticity_grid``: (omega (ny, nx) 1/s, PivField) of the snapshot."""
        return self.fields.vorticity_grid(snapshot)

    def mean_vorticity(self, snapshots):
        """``FrameFields.mean_vorticity``: (omega, PivField) of one snapshot or a time mean."""
        return self.fields.mean_vorticity(snapshots)

    def piv_field(self, snapshot: Mapping[str, np.ndarray], over=None):
        """``FrameFields.piv_field``: the PIV field of ``snapshot`` or the mean over ``over``."""
        return self.fields.piv_field(snapshot, over)

    def fluid_radii(self, snapshot: Mapping[str, np.ndarray]) -> np.ndarray:
        """``FrameFields.fluid_radii``: drawn radius (m) of every particle's fluid disc."""
        return self.fields.fluid_radii(snapshot)

    def pixel_sample(self, snapshot: Mapping[str, np.ndarray]):
        """``FrameFields.pixel_sample``: (values (h, w, k), fluid mask (h, w)) of one snapshot."""
        return self.fields.pixel_sample(snapshot)

    def smooth_image(self, snapshots):
        """``FrameFields.smooth_image``: (value (h, w), mask (h, w)) of the smooth field."""
        return self.fields.smooth_image(snapshots)

    def arrow_vectors(self, snapshot: Mapping[str, np.ndarray], over=None):
        """``FrameFields.arrow_vectors``: arrow anchors (M, 2) m and velocities (M, 2) m/s."""
        return self.fields.arrow_vectors(snapshot, over)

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
            values = self.fields.fluid_values(snapshot, sel)
            colors = map_colors(values, vrange[0], vrange[1], self.lut)
            splat_discs(canvas, cols[sel], rows[sel], radius, colors, view.clip)

    def _splat_cover(self, canvas, snapshot, sel, cols, rows, vrange) -> None:
        """Fluid discs of the coverage-aware radii (``cover_radii``), the largest first so that
        true-size discs (surface, lattice) are painted over any enlarged neighbour."""
        view = self.layout.view
        pos = np.asarray(snapshot["pos"], dtype=np.float64)
        radii = self.fields.covers.radii(pos, self.l0)[sel] * self.options.disc_scale
        colors = map_colors(self.fields.fluid_values(snapshot, sel), vrange[0], vrange[1], self.lut)
        c, r = cols[sel], rows[sel]
        levels = np.round(radii / (0.1 * self.l0)) * 0.1 * self.l0  # bins of 0.1 l0: five splat passes at most
        for rad in np.unique(levels)[::-1]:
            m = levels == rad
            splat_discs(canvas, c[m], r[m], rad * view.scale, colors[m], view.clip)

    def _paint_smooth(self, canvas: np.ndarray, snapshots, vrange: tuple[float, float]) -> None:
        """Paint the smooth field (``smooth_image``) on the fluid pixels of the particle area."""
        value, mask = self.smooth_image(snapshots)
        c0, r0, c1, r1 = self.layout.view.clip
        h, w = smooth.clip_shape(self.layout.view.clip)
        region = canvas[r0:r0 + h, c0:c0 + w]
        region[mask] = map_colors(np.nan_to_num(value[mask], nan=0.0), vrange[0], vrange[1], self.lut)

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
            draw_streamlines(im, self.layout, self.piv_field(snapshot, over), self.options.streamline_color)
        if self.what == "velocity" and "arrows" in self.options.layers:
            anchors, vel = self.arrow_vectors(snapshot, over)
            draw_velocity_arrows(im, self.layout, anchors, vel, self.window, ref, self.options.arrow_color)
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


class Renderers:
    """A few FrameRenderers kept by their arguments (at most ``keep``), sharing one ``CoverCache``:
    a caller that renders every few simulated seconds (``outputs.recorder``) holds one, and pays
    only for the particles after its first frame."""

    def __init__(self, keep: int = 8):
        self.keep = keep
        self.covers = CoverCache()
        self._kept: dict[tuple, FrameRenderer] = {}

    def get(self, domain: Domain, l0: float, what: str = "pressure",
            options: FrameOptions | None = None) -> FrameRenderer:
        """The kept FrameRenderer for these arguments, built on first use."""
        options = options or FrameOptions()
        key = (tuple(map(tuple, domain)), float(l0), what, options)
        if key not in self._kept:
            if len(self._kept) >= self.keep:
                self._kept.pop(next(iter(self._kept)))
            self._kept[key] = FrameRenderer(domain, l0, what, options, self.covers)
        return self._kept[key]

    def render_frame(self, snapshot: Mapping[str, np.ndarray], path: Path, *, what: str = "pressure",
                     l0: float | None = None, domain: Domain | None = None,
                     options: FrameOptions | None = None) -> Path:
        """``render_frame`` with this object's renderers."""
        if l0 is None:
            if snapshot.get("l0") is None:
                raise ValueError("render_frame needs l0 (m): pass l0= or include 'l0' in the arrays")
            l0 = float(snapshot["l0"])
        if domain is None:
            domain = domain_from_particles(snapshot["pos"], snapshot.get("kind"), l0)
        return self.get(domain, l0, what, options).save(snapshot, path)


#: The renderers of ``render_frame`` and ``get_renderer`` for callers that hold no ``Renderers`` of their own.
SHARED = Renderers()


def get_renderer(domain: Domain, l0: float, what: str = "pressure",
                 options: FrameOptions | None = None) -> FrameRenderer:
    """Return a kept FrameRenderer for these arguments (``SHARED``; at most 8 are kept)."""
    return SHARED.get(domain, l0, what, options)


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
    return SHARED.render_frame(snapshot, path, what=what, l0=l0, domain=domain, options=options)
