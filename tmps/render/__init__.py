"""Headless rendering of tmps runs: pressure / velocity frames, PIV-style velocity grids, videos, plots, contact sheets.

Importing this package loads only numpy and Pillow; matplotlib is imported on
first use (colour maps, fonts, plots). Nothing needs a display.

Main entry points:

- ``render_frame(snapshot, path, what=..., l0=..., domain=..., options=...)``: one PNG from in-memory arrays
  (for calls during a run; renderers are cached).
- ``FrameRenderer``: the same with explicit control, returning arrays or Pillow images.
- ``piv_grid(pos, vel, window, origin, shape)``: window-averaged velocity field (pure function);
  ``vorticity(field)``, ``streamlines(field)``, ``mean_field(fields)`` (a time mean).
- ``smooth``: the smooth-field view (``FrameOptions(field="smooth")``): Shepard-normalised
  Wendland C2 interpolation of particle values to pixels, masks, time means.
- ``write_video(frames, path, fps)``: MP4 (falls back to GIF with a warning) or GIF.
- ``plot_levels`` / ``plot_series_overview``: plots from series.csv.
- ``render_contact_sheet``: several times side by side.
- ``add_render_arguments(parser)`` / ``render_command(args)``: the ``tmps render`` command.
"""

from .command import add_render_arguments, render_command
from .data import list_snapshots, load_manifest, load_snapshot, read_series, read_xy_csv
from .frame import LAYERS, FrameLayout, FrameOptions, FrameRenderer, frame_path, get_renderer, render_frame
from .piv import (PivField, default_window, grid_for_domain, mean_field, piv_from_snapshot, piv_grid, streamlines,
                  vorticity, write_piv_field)
from . import smooth
from .plots import Overlay, load_overlay, plot_levels, plot_series_overview
from .sheet import DEFAULT_SHEET_TIMES, SheetLayout, render_contact_sheet
from .video import VideoFallbackWarning, mp4_available, write_gif, write_mp4, write_video

__all__ = [
    "add_render_arguments", "render_command",
    "list_snapshots", "load_manifest", "load_snapshot", "read_series", "read_xy_csv",
    "LAYERS", "FrameLayout", "FrameOptions", "FrameRenderer", "frame_path", "get_renderer", "render_frame",
    "PivField", "default_window", "grid_for_domain", "mean_field", "piv_from_snapshot", "piv_grid", "streamlines",
    "vorticity", "write_piv_field", "smooth",
    "Overlay", "load_overlay", "plot_levels", "plot_series_overview",
    "DEFAULT_SHEET_TIMES", "SheetLayout", "render_contact_sheet",
    "VideoFallbackWarning", "mp4_available", "write_gif", "write_mp4", "write_video",
]
