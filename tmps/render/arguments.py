"""The ``tmps render`` command line: its arguments (``add_render_arguments``, each refused in
one line when bad) and the frame look they ask for (``frame_options``)."""

from __future__ import annotations

import argparse

from .frame import FIELDS, LAYERS, MAX_DEFAULT_HEIGHT, MIN_PARTICLE_PX, FrameOptions
from .raster import colormap_lut
from .sheet import DEFAULT_SHEET_TIMES
from .smooth import SUPPORT_L0

PROG = "tmps render"
DEFAULT_P_RANGE = (0.0, 100.0)  # Pa, for scenes that name no range of their own


class RenderError(Exception):
    """A problem with the user's request or run directory, reported as one line on stderr."""


def _float_list(text: str) -> list[float]:
    """Parse ``T1,T2,...`` into floats (argparse type)."""
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _positive(text: str) -> float:
    """Parse a number > 0 (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _float_pair(text: str) -> tuple:
    """Parse ``A,B`` into a pair of floats with A < B (argparse type)."""
    values = _float_list(text)
    if len(values) != 2 or not values[0] < values[1]:
        raise argparse.ArgumentTypeError(f"expected MIN,MAX with MIN < MAX, got {text!r}")
    return tuple(values)


def _size(text: str) -> tuple:
    """Parse ``WxH`` (pixels) into (width, height) (argparse type)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH in pixels, e.g. 800x600, got {text!r}") from None
    if w < 16 or h < 16:
        raise argparse.ArgumentTypeError("image size must be at least 16x16")
    return w, h


def _layers(text: str) -> frozenset:
    """Parse a comma-separated list of layer names (argparse type)."""
    names = frozenset(x.strip() for x in text.split(",") if x.strip())
    unknown = names - set(LAYERS)
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown layer(s) {sorted(unknown)}; choose from {','.join(LAYERS)}")
    return names


def _one_line_error(parser: argparse.ArgumentParser):
    """An argparse ``error`` that prints one line (what is wrong, where to look) and exits 2,
    instead of the usage block and the message."""
    def error(message: str):
        parser.exit(2, f"{parser.prog}: error: {message} (see {parser.prog} --help)\n")
    return error


def add_render_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``tmps render`` arguments to ``parser``; a bad argument is refused in one line."""
    p = parser
    p.error = _one_line_error(p)
    p.add_argument("run_dir", metavar="RUN_DIR", help="run directory (manifest.json, series.csv, snapshots/)")
    p.add_argument("--what", choices=("pressure", "velocity", "vorticity", "both", "all"), default="pressure",
                   help="frames to draw: pressure, velocity, vorticity (from the PIV grid, diverging colours "
                        "centred on 0, 1/s), both (pressure and velocity) or all three (default: pressure)")
    p.add_argument("--vorticity-range", type=_positive, metavar="W",
                   help="|vorticity| (1/s) at the ends of the vorticity colour map (default: a round number "
                        "above the frame's 98th percentile)")
    p.add_argument("--every", type=_positive, metavar="S", help="render a frame every S simulated seconds "
                   "(nearest snapshot; default: every snapshot)")
    p.add_argument("--times", type=_float_list, metavar="T1,T2,...",
                   help="times (s): the contact sheet's panels with --sheet, else the frames to render")
    p.add_argument("--sheet", action="store_true", help="write a contact sheet (default times "
                   + ",".join(f"{t:g}" for t in DEFAULT_SHEET_TIMES) + " s) to plots/sheet_WHAT.png")
    p.add_argument("--plot", action="store_true", help="plot series.csv to plots/levels.png and plots/series.png")
    p.add_argument("--overlay", nargs="+", action="extend", default=[], metavar="CSV",
                   help="draw other runs' series.csv or experimental csv (t, value in m) on the levels plot; "
                        "LABEL=CSV sets the legend label; implies --plot")
    p.add_argument("--video", choices=("mp4", "gif", "both"), help="also write anim.mp4 / anim.gif from the frames")
    p.add_argument("--fps", type=_positive, default=20.0, help="video frame rate (default 20)")
    p.add_argument("--size", type=_size, metavar="WxH",
                   help=f"frame size in pixels (default: 600 px tall, or taller until a particle l0 spans "
                        f"{MIN_PARTICLE_PX:g} px, at most {MAX_DEFAULT_HEIGHT} px; width from the domain)")
    p.add_argument("--scale", type=_positive, default=1.0, metavar="F",
                   help="multiply the frame size (default or --size), its text and lines by F, e.g. 2 for print "
                        "(default 1)")
    p.add_argument("--field", choices=FIELDS, default="particles",
                   help="how fluid is drawn: particles (a disc per particle, default) or smooth (values "
                        f"interpolated to pixels with a Wendland C2 kernel of radius {SUPPORT_L0:g} l0, normalised by "
                        "the kernel sum, shown where the particle discs would be; walls stay particles); display only")
    p.add_argument("--average", type=_positive, metavar="S",
                   help="with --field smooth: each frame is the mean over the snapshots within S/2 seconds of its "
                        "time (a window centred on it, shorter at the run's ends), labelled with the window and "
                        "the number of snapshots; display only")
    p.add_argument("--streamlines", action="store_true",
                   help="draw streamlines of the PIV window field (matplotlib streamplot; empty windows masked) "
                        "on velocity and vorticity frames")
    p.add_argument("--p-range", type=_float_pair, metavar="PMIN,PMAX",
                   help="pressure (Pa) at the colour map's ends; default the scene's own range where it names one "
                        "(its manifest's info.p_range_pa: the droplet's is 0 to 2 sigma/R), else 0,100; use "
                        "--p-range=-10,100 for negatives")
    p.add_argument("--speed-range", type=_float_pair, metavar="VMIN,VMAX",
                   help="speed (m/s) at the colour map's ends (default: 0 to a round top speed of the frames)")
    p.add_argument("--cmap", default="jet", help="pressure colour map (matplotlib name, default jet)")
    p.add_argument("--speed-cmap", default="YlOrRd", help="speed colour map (matplotlib name, default YlOrRd)")
    p.add_argument("--hide", type=_layers, default=frozenset(), metavar="LAYER,...",
                   help="layers not to draw: " + ",".join(LAYERS))
    p.add_argument("--arrows", choices=("piv", "particles", "none"), default="piv",
                   help="velocity arrows: PIV-style window means (default), one particle per window, or none")
    p.add_argument("--window", type=_positive, metavar="M",
                   help="PIV window side in m (default: 15/512 of the domain's longer side)")
    p.add_argument("--piv-format", choices=("csv", "npz", "none"), default="csv",
                   help="file format of the gridded velocity written beside each velocity frame (default csv)")
    p.add_argument("--disc-scale", type=_positive, default=1.0, metavar="F",
                   help="draw particles F times their true diameter l0 (default 1)")
    p.add_argument("--true-size", action="store_true",
                   help="draw every fluid disc at its true diameter l0 (by default the discs of a "
                        "disordered lattice grow to close its gaps; the free surface stays sharp)")
    p.add_argument("--out", metavar="SUBDIR", help="write everything into SUBDIR (relative to RUN_DIR unless "
                   "absolute) instead of RUN_DIR/frames, RUN_DIR/plots and RUN_DIR/anim.*")
    p.add_argument("--overwrite", action="store_true",
                   help="allow replacing existing files outside RUN_DIR (inside RUN_DIR earlier renders are replaced)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="render the frames in N processes (default 1; the frames are the same)")


def scene_p_range(manifest: dict) -> tuple[float, float]:
    """The pressure range (Pa) a scene names for its frames (manifest info.p_range_pa), else 0 to 100 Pa."""
    named = (manifest.get("info") or {}).get("p_range_pa")
    return (float(named[0]), float(named[1])) if named else DEFAULT_P_RANGE


def frame_options(args: argparse.Namespace) -> FrameOptions:
    """Build the FrameOptions the arguments ask for; unknown colour map names raise here, before any drawing."""
    for name in (args.cmap, args.speed_cmap):
        colormap_lut(name)
    hidden = set(args.hide) | ({"arrows"} if args.arrows == "none" else set())
    if args.average is not None and args.field != "smooth":
        raise RenderError(f"--average {args.average:g} needs --field smooth (time means are drawn only "
                          "in the smooth view)")
    return FrameOptions(size=args.size, p_range=tuple(args.p_range or DEFAULT_P_RANGE), pressure_cmap=args.cmap,
                        speed_range=tuple(args.speed_range) if args.speed_range else None,
                        vorticity_range=args.vorticity_range,
                        speed_cmap=args.speed_cmap, layers=frozenset(LAYERS) - hidden,
                        arrows="particles" if args.arrows == "particles" else "piv", window=args.window,
                        disc_scale=args.disc_scale, cover=not args.true_size, field=args.field,
                        average_s=args.average, streamlines=args.streamlines, scale=args.scale)
