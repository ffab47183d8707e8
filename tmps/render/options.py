"""What a frame may show and how it looks: the layers, kinds and fluid fields a frame knows,
the default sizes, and ``FrameOptions`` (hashable, so renderers can be cached by it)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from .raster import RGB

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

