"""``series.csv``: one row per output interval, columns fixed by the first row.

Rows are kept in memory and the whole file is rewritten atomically on
``flush`` (every few seconds of wall time and at the end), so the file on disk
is always complete.  Columns: ``t`` (s), ``step``, ``dt`` (s),
``cg_iterations``, ``cg_residual``, ``max_speed`` (m/s), then the scene's
observables in the order the scene returns them, then one column per probe
(``Scene.probes``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..errors import RunFileError, damaged
from .files import atomic_write_text


class SeriesWriter:
    """The rows of one run's series.csv; ``add`` rewrites the file when more than
    ``flush_every_s`` s of wall time have passed since the last write."""

    def __init__(self, path: str | Path, flush_every_s: float = 2.0):
        self.path = Path(path)
        self.columns: list[str] | None = None
        self.lines: list[str] = []
        self.flush_every_s = flush_every_s
        self._last_flush = time.monotonic()

    def add(self, row: dict) -> None:
        """Append one row (column name -> number); the first row fixes the columns, a later
        row lacking one of them raises ``KeyError`` (extra keys are ignored)."""
        if self.columns is None:
            self.columns = list(row)
        missing = [c for c in self.columns if c not in row]
        if missing:
            raise KeyError(f"series row lacks columns {missing}")
        self.lines.append(",".join(_fmt(row[c]) for c in self.columns))
        if time.monotonic() - self._last_flush > self.flush_every_s:
            self.flush()

    def flush(self) -> None:
        """Rewrite the whole file atomically (nothing before the first row)."""
        if self.columns is None:
            return
        atomic_write_text(self.path, ",".join(self.columns) + "\n" + "\n".join(self.lines) + "\n")
        self._last_flush = time.monotonic()

    def load_existing(self, keep_until: float = math.inf) -> None:
        """Continue an existing file (resume): keep its header and the rows with t <= keep_until (s)."""
        if not self.path.exists():
            return
        try:
            text = self.path.read_text(encoding="utf-8").splitlines()
            self.columns = text[0].split(",")
            t_col = self.columns.index("t")
            self.lines = [line for line in text[1:] if line and float(line.split(",")[t_col]) <= keep_until + 1e-12]
        except (OSError, ValueError, IndexError) as e:  # unreadable, empty, no t column, a cut row
            raise damaged(self.path, "the series", e) from None


def _fmt(v) -> str:
    """A csv cell: integers as integers, other numbers as ``repr(float)`` (exact), NaN as ``nan``."""
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    v = float(v)
    return "nan" if math.isnan(v) else repr(v)


def read_series(path: str | Path) -> dict[str, np.ndarray]:
    """Read a solver ``series.csv`` into ``{column name: float array}`` using the header row for names.

    Non-numeric cells become NaN; a header-only file gives empty arrays.  A missing,
    unreadable or empty file raises ``tmps.errors.RunFileError`` naming it.
    """
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except (OSError, ValueError) as e:  # missing, unreadable, not UTF-8
        raise damaged(path, "the series", e) from None
    if not lines:
        raise RunFileError(f"the series {path} is damaged (an empty csv: no header row)")
    names = [c.strip() for c in lines[0].strip().split(",")]
    rows = [_parse_floats(ln.strip().split(","), len(names)) for ln in lines[1:]]
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return {name: data[:, j] for j, name in enumerate(names)}


def _parse_floats(cells: list[str], width: int) -> list[float]:
    """Convert csv cells to floats (NaN where a cell is not a number), padded or cut to ``width``."""
    out = []
    for c in list(cells)[:width]:
        try:
            out.append(float(c))
        except ValueError:
            out.append(float("nan"))
    return out + [float("nan")] * (width - len(out))
