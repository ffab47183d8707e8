"""Atomic file writes: write to a temporary name in the same folder, then rename.

A crash or a kill therefore never leaves a half-written output file: a reader
sees either the previous complete version or the new one.  The folder is
created if missing.  ``atomic_write_bytes`` (and the text, json and npz
writers built on it) also fsyncs the file before the rename; ``atomic_path``
does not, so what its writer wrote survives a killed process but not
necessarily a power loss.  Neither fsyncs the folder.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0o600; outputs are readable like open() would make them
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); on success it replaces ``path``.

    For writers that want a file name (images, videos): readers never see a
    half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically, UTF-8 encoded."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj) -> None:
    """Write ``obj`` to ``path`` atomically as indented JSON (numpy scalars and arrays, paths allowed)."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


# deflate level of compressed npz files: 1 instead of numpy's 6 (zlib's default) compresses a
# snapshot in two thirds of the time for 1 % more bytes (the paper preset's 21k particles: 31 ms
# a snapshot at 6; the 2 mm pipe's: 3.3 -> 2.3 ms, 92.6 -> 93.4 KB)
NPZ_LEVEL = 1


def atomic_savez(path: str | os.PathLike, compress: bool = True, **arrays) -> None:
    """The arrays to ``path`` atomically as an npz file, deflated at ``NPZ_LEVEL`` (``compress``)
    or stored: the file ``np.savez_compressed`` (``np.savez``) writes, each array an ``.npy``
    member, read by ``np.load`` alike."""
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", method, compresslevel=NPZ_LEVEL if compress else None) as zf:
        for name, value in arrays.items():
            with zf.open(name + ".npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)
    atomic_write_bytes(path, buf.getvalue())


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
