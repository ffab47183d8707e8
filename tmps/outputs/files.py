"""Atomic file writes: write to a temporary name in the same folder, then rename.

A crash or a kill therefore never leaves a half-written output file: a reader
sees either the previous complete version or the new one.  The folder is
created if missing.  ``atomic_write_bytes`` (and the text, json and npz
writers built on it) also fsyncs the file before the rename; ``atomic_path``
does not, so what its writer wrote survives a killed process but not
necessarily a power loss.  Neither fsyncs the folder.

A write the file system refuses (a full disk, a read-only or missing folder, a
path through a file) raises ``tmps.errors.OutputError``, naming the file, the
operating system's reason and what to do; the previous version of the file, if
any, is left as it was and no temporary file stays behind.  Every output of
tmps goes through here, so this is the one place that turns an ``OSError`` of
a write into that message.
"""

from __future__ import annotations

import errno
import io
import json
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import OutputError


def make_dir(path: str | os.PathLike) -> Path:
    """Create the folder ``path`` (and its parents) if missing; OutputError where it cannot be."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError as e:  # a file of that name
        raise OutputError(path, OSError(errno.EEXIST, e.strerror or "File exists")) from None
    except OSError as e:
        raise OutputError(path, e) from None
    return path


def check_writable(folder: str | os.PathLike) -> None:
    """Create ``folder`` and write and remove a small file in it: OutputError where the
    file system refuses (before a run spends time on work it could not keep)."""
    folder = make_dir(folder)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmps_probe_", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise OutputError(folder, e) from None


def _commit(tmp: str, path: Path) -> None:
    """Make the complete temporary file ``tmp`` the file ``path`` (readable like open() makes files)."""
    os.chmod(tmp, 0o644)  # mkstemp makes 0o600
    os.replace(tmp, path)


def _is_ours(e: OSError, *names) -> bool:
    """True when ``e`` is about one of the files this write makes (or names no file)."""
    return e.filename is None or str(e.filename) in {str(n) for n in names}


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    path = Path(path)
    make_dir(path.parent)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        _commit(tmp, path)
    except OSError as e:
        _remove(tmp)
        raise OutputError(path, e) from None
    except BaseException:
        _remove(tmp)
        raise


def _remove(tmp: str | None) -> None:
    if tmp is not None and os.path.exists(tmp):
        try:
            os.unlink(tmp)
        except OSError:
            pass


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); on success it replaces ``path``.

    For writers that want a file name (images, videos): readers never see a
    half-written file.  An ``OSError`` of the writer about that file (or about no
    file) becomes an OutputError naming ``path``."""
    path = Path(path)
    make_dir(path.parent)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=path.suffix)
        os.close(fd)
    except OSError as e:
        raise OutputError(path, e) from None
    try:
        yield Path(tmp)
        _commit(tmp, path)
    except OutputError:
        raise
    except OSError as e:
        if not _is_ours(e, tmp, path):
            raise
        raise OutputError(path, e) from None
    finally:
        _remove(tmp)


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
