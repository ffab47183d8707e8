"""The two errors of files: a write the file system refuses, and a run file that is damaged or missing.

``OutputError`` is raised by the one place every output goes through
(``outputs.files``: the atomic writers and the folders they make): it names
the file, the operating system's reason and what to do.  ``RunFileError`` is
raised by every reader of a run folder (manifest, series, snapshots,
checkpoint, ParaView files): it names the file and what is wrong with it.
The commands turn either into one line on stderr and a non-zero exit.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

# what to do, by the operating system's reason
_ADVICE = {
    errno.ENOSPC: "free some space on that disk",
    errno.EDQUOT: "free some space (the disk quota is used up)",
    errno.EACCES: "make that folder writable or choose another one",
    errno.EPERM: "make that folder writable or choose another one",
    errno.EROFS: "choose a folder on a writable disk",
    errno.ENOTDIR: "a part of that path is a file, not a folder: choose another folder",
    errno.EEXIST: "a file stands where a folder is needed: choose another folder",
    errno.EISDIR: "a folder stands where the file should go: move it away",
    errno.ENAMETOOLONG: "choose a shorter path",
}


class OutputError(OSError):
    """A file could not be written: ``path``, the OS ``reason`` (strerror) and ``advice``.
    An ``OSError`` (with the cause's ``errno``), so code that catches those catches it."""

    def __init__(self, path: str | os.PathLike, cause: OSError):
        text = (cause.strerror or str(cause)).strip()
        reason = text.splitlines()[0] if text else type(cause).__name__  # one line (ffmpeg's may hold its log)
        super().__init__(cause.errno, reason)
        self.path, self.reason = Path(path), reason
        self.advice = _ADVICE.get(cause.errno, "check that disk and folder")

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.reason}; {self.advice}"

    def __reduce__(self):  # picklable across render worker processes
        return _rebuild_output_error, (str(self.path), self.errno, self.reason)


def _rebuild_output_error(path: str, err: int | None, reason: str) -> OutputError:
    return OutputError(path, OSError(err, reason))


class RunFileError(ValueError):
    """A file of a run folder (manifest, series, snapshot, checkpoint, ParaView file) is
    damaged or missing; the message names the file and what is wrong with it."""


class RunFileMissing(RunFileError, FileNotFoundError):
    """A run file that should be there is not (also a ``FileNotFoundError``)."""


def damaged(path: str | os.PathLike, what: str, cause: BaseException) -> RunFileError:
    """The RunFileError of a file that cannot be read: ``what`` it is, and why (the cause's type and message)."""
    why = str(cause).strip().splitlines()[0] if str(cause).strip() else ""
    why = f"{type(cause).__name__}: {why}" if why else type(cause).__name__
    if isinstance(cause, FileNotFoundError):
        return RunFileMissing(f"{what} {path} is missing")
    return RunFileError(f"{what} {path} is damaged ({why})")
