"""Animations from frames: MP4 through imageio-ffmpeg, GIF through Pillow.

If the MP4 writer is unavailable (imageio-ffmpeg missing or its ffmpeg binary
not found), ``write_video`` warns with ``VideoFallbackWarning`` and writes a GIF instead.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from PIL import Image

from ..outputs.files import atomic_path

FrameSource = str | Path | np.ndarray | Image.Image


class VideoFallbackWarning(UserWarning):
    """Raised (as a warning) when an MP4 was asked for but only a GIF could be written."""


def mp4_unavailable_reason() -> str | None:
    """Return why MP4 cannot be written here (a sentence), or None when imageio-ffmpeg and its ffmpeg work."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return "the Python package imageio-ffmpeg is not installed (pip install imageio-ffmpeg)"
    try:
        imageio_ffmpeg.get_ffmpeg_exe()
    except Exception as exc:  # imageio-ffmpeg raises RuntimeError when no binary is found
        return f"imageio-ffmpeg found no ffmpeg executable ({exc})"
    return None


def mp4_available() -> bool:
    """Tell whether MP4 files can be written (imageio-ffmpeg with a working ffmpeg binary)."""
    return mp4_unavailable_reason() is None


def _as_rgb(frame: FrameSource) -> np.ndarray:
    """Return a frame (PNG path, array or Pillow image) as an (H, W, 3) uint8 array."""
    if isinstance(frame, (str, Path)):
        with Image.open(frame) as im:
            return np.asarray(im.convert("RGB"))
    if isinstance(frame, Image.Image):
        return np.asarray(frame.convert("RGB"))
    arr = np.asarray(frame)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    return np.ascontiguousarray(arr[:, :, :3].astype(np.uint8, copy=False))


def _pad_even(arr: np.ndarray) -> np.ndarray:
    """Pad an image with its edge pixels to even width and height (H.264 with yuv420p needs that)."""
    h, w = arr.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return arr
    return np.pad(arr, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def write_mp4(frames: Iterable[FrameSource], path: Path, fps: float = 20.0) -> Path:
    """Write frames (all the same size) to an H.264 MP4 at ``path`` at ``fps`` frames per second; return the path."""
    import imageio.v2 as iio

    path = Path(path)
    with atomic_path(path) as tmp:
        writer = iio.get_writer(tmp, format="FFMPEG", mode="I", fps=float(fps), codec="libx264",
                                pixelformat="yuv420p", macro_block_size=1, quality=8,
                                ffmpeg_log_level="error")
        try:
            for frame in frames:
                writer.append_data(_pad_even(_as_rgb(frame)))
        finally:
            writer.close()
    return path


def write_gif(frames: Iterable[FrameSource], path: Path, fps: float = 20.0) -> Path:
    """Write frames to a looping GIF at ``path`` (frame time 1/fps s, rounded by GIF to 10 ms); return the path.

    Note: Pillow merges consecutive identical frames into one longer frame.
    """
    path = Path(path)
    images: list[Image.Image] = [Image.fromarray(_as_rgb(f)).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
                                 for f in frames]
    if not images:
        raise ValueError("no frames to write")
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(1000.0 / float(fps), 10.0), loop=0, optimize=False)
    return path


def write_video(frames: Sequence[FrameSource], path: Path, fps: float = 20.0) -> Path:
    """Write an animation; the format follows ``path``'s suffix (``.mp4`` or ``.gif``). Returns the path written.

    When an MP4 is asked for but cannot be written here, a ``VideoFallbackWarning``
    says why and a GIF is written beside it (same name, ``.gif``), whose path is returned.
    """
    path = Path(path)
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return write_gif(frames, path, fps)
    if suffix != ".mp4":
        raise ValueError(f"unsupported video format {path.suffix!r}: use .mp4 or .gif")
    reason = mp4_unavailable_reason()
    if reason is not None:
        gif = path.with_suffix(".gif")
        warnings.warn(f"cannot write MP4 {path}: {reason}; writing GIF {gif} instead",
                      VideoFallbackWarning, stacklevel=2)
        return write_gif(frames, gif, fps)
    return write_mp4(frames, path, fps)
