"""ParaView output: VTK XML UnstructuredGrid (.vtu) snapshots and a .pvd time collection.

Only numpy and the standard library are used (no ``vtk`` / ``meshio``).

The file ``write_vtu`` writes:

* ``<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian"
  header_type="UInt64">`` with one ``<Piece>``.
* Every ``DataArray`` is ``format="binary"``: **inline**, uncompressed, base64.
  The element text is *one* base64 stream of ``[UInt64 little-endian byte count
  of the payload][payload bytes]``, which is exactly what VTK's own
  ``vtkXMLWriter`` produces for uncompressed binary data and what
  ``vtkXMLUnstructuredGridReader`` (ParaView, VisIt, meshio) reads.  Inline
  base64 was chosen over raw appended data because the file stays well-formed
  XML (readable with ``xml.etree``, safe to inspect/diff) at a 4/3 size cost.
* Points are 3D (z = 0), Float64, in m.  Cells: one ``VTK_VERTEX`` (type 1) per
  particle: ``connectivity`` = 0..N-1, ``offsets`` = 1..N (Int64), ``types``
  (UInt8).
* PointData: ``pressure`` (Float64, Pa), ``velocity`` (Float64, 3 components,
  m/s, z = 0), ``number_density`` (Float64, dimensionless particle number
  density), ``kind`` (Int8: 0 fluid, 1 pressure wall, 2 dummy wall,
  3 deactivated), ``surface`` (UInt8: 1 = free-surface particle).
* Optional FieldData ``TimeValue`` (Float64, 1 tuple, s): ParaView uses it as
  the time of a lone .vtu; inside a .pvd the ``timestep`` attribute wins.

All files are written atomically (``outputs.files.atomic_write_bytes``): the
bytes go to a temporary file in the target's directory (created if missing),
are ``fsync``-ed and then ``os.replace``-d onto the target, so a reader (or a
killed run) never sees a half-written file.  The directory itself is not
fsync-ed, so after a power loss the last rename may be lost (the previous
version of the file then remains).
"""

from __future__ import annotations

import base64
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import damaged
from .files import atomic_write_bytes

# what parsing a cut-short, overwritten or foreign file raises (binascii.Error is a ValueError)
_DAMAGED = (OSError, ET.ParseError, ValueError, TypeError, AttributeError, KeyError)

__all__ = ["write_vtu", "read_vtu", "PvdWriter", "read_pvd", "VTK_VERTEX"]

PathLike = str | os.PathLike[str]

#: VTK cell type id of a single-point cell.
VTK_VERTEX = 1

# VTK XML type name <-> little-endian numpy dtype.
_VTK_TO_NUMPY = {
    "Int8": np.dtype("i1"),
    "UInt8": np.dtype("u1"),
    "Int16": np.dtype("<i2"),
    "UInt16": np.dtype("<u2"),
    "Int32": np.dtype("<i4"),
    "UInt32": np.dtype("<u4"),
    "Int64": np.dtype("<i8"),
    "UInt64": np.dtype("<u8"),
    "Float32": np.dtype("<f4"),
    "Float64": np.dtype("<f8"),
}
_HEADER_DTYPES = {"UInt32": np.dtype("<u4"), "UInt64": np.dtype("<u8")}


# --------------------------------------------------------------------------
# .vtu
# --------------------------------------------------------------------------
def _b64_block(arr: np.ndarray) -> str:
    """Inline-binary encoding of one DataArray: base64( UInt64 LE byte count + raw LE bytes )."""
    payload = np.ascontiguousarray(arr).tobytes()
    header = np.array([len(payload)], dtype="<u8").tobytes()
    return base64.b64encode(header + payload).decode("ascii")


def _data_array(name: str, vtk_type: str, arr: np.ndarray, ncomp: int = 1, extra: str = "") -> str:
    arr = np.asarray(arr, dtype=_VTK_TO_NUMPY[vtk_type])
    comp = f' NumberOfComponents="{ncomp}"' if ncomp != 1 else ""
    return (
        f'<DataArray type="{vtk_type}" Name={quoteattr(name)}{comp}{extra} format="binary">'
        f"{_b64_block(arr)}</DataArray>"
    )


def _check_1d(name: str, a, n: int) -> np.ndarray:
    a = np.asarray(a)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return a


def write_vtu(path: PathLike, pos, vel, p, n, kind, surface, t: float | None = None) -> None:
    """Write one particle snapshot as a VTK XML UnstructuredGrid (.vtu), atomically.

    ``path`` is the output file (conventionally ending in ``.vtu``); its
    directory is created if missing.  pos (N, 2): positions (m), written as 3D
    Float64 points with z = 0; vel (N, 2): velocities (m/s), written as the
    3-component ``velocity`` array (z = 0); p (N,): pressure (Pa,
    ``pressure``, Float64); n (N,): particle number density (dimensionless,
    ``number_density``, Float64); kind (N,) ints: 0 fluid, 1 pressure wall,
    2 dummy wall, 3 deactivated (``kind``, Int8; values outside the Int8 range
    raise ``ValueError``, as do wrong shapes); surface (N,) bools: the
    free-surface flag (``surface``, UInt8 0/1); t: the simulation time (s),
    stored as FieldData ``TimeValue`` when given.

    Float inputs of lower precision (e.g. float32 from Taichi) are widened to
    Float64 exactly; ``read_vtu`` returns the stored Float64 values.
    """
    pos = np.asarray(pos)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"pos must have shape (N, 2), got {pos.shape}")
    N = pos.shape[0]
    vel = np.asarray(vel)
    if vel.shape != (N, 2):
        raise ValueError(f"vel must have shape ({N}, 2), got {vel.shape}")
    p = _check_1d("p", p, N)
    n = _check_1d("n", n, N)
    kind = _check_1d("kind", kind, N)
    surface = _check_1d("surface", surface, N)

    kind8 = kind.astype(np.int8)
    if not np.array_equal(kind8, kind):
        raise ValueError("kind values do not fit in Int8")

    points = np.zeros((N, 3), dtype="<f8")
    points[:, :2] = pos
    vel3 = np.zeros((N, 3), dtype="<f8")
    vel3[:, :2] = vel

    parts = [
        '<?xml version="1.0"?>\n',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n',
        "<UnstructuredGrid>\n",
    ]
    if t is not None:
        parts += [
            "<FieldData>\n",
            _data_array("TimeValue", "Float64", np.array([float(t)]), extra=' NumberOfTuples="1"'),
            "\n</FieldData>\n",
        ]
    parts += [
        f'<Piece NumberOfPoints="{N}" NumberOfCells="{N}">\n',
        '<PointData Scalars="pressure" Vectors="velocity">\n',
        _data_array("pressure", "Float64", p), "\n",
        _data_array("velocity", "Float64", vel3, 3), "\n",
        _data_array("number_density", "Float64", n), "\n",
        _data_array("kind", "Int8", kind8), "\n",
        _data_array("surface", "UInt8", surface.astype(bool).astype(np.uint8)), "\n",
        "</PointData>\n",
        "<Points>\n",
        _data_array("Points", "Float64", points, 3), "\n",
        "</Points>\n",
        "<Cells>\n",
        _data_array("connectivity", "Int64", np.arange(N, dtype="<i8")), "\n",
        _data_array("offsets", "Int64", np.arange(1, N + 1, dtype="<i8")), "\n",
        _data_array("types", "UInt8", np.full(N, VTK_VERTEX, dtype=np.uint8)), "\n",
        "</Cells>\n",
        "</Piece>\n",
        "</UnstructuredGrid>\n",
        "</VTKFile>\n",
    ]
    atomic_write_bytes(path, "".join(parts).encode("ascii"))


def _decode_data_array(el: ET.Element, header_dtype: np.dtype) -> np.ndarray:
    """Decode one <DataArray> written by write_vtu (binary uncompressed; ascii also accepted)."""
    vtk_type = el.get("type")
    if vtk_type not in _VTK_TO_NUMPY:
        raise ValueError(f"unsupported DataArray type {vtk_type!r}")
    dtype = _VTK_TO_NUMPY[vtk_type]
    fmt = el.get("format", "ascii")
    text = (el.text or "").strip()
    if fmt == "binary":
        raw = base64.b64decode("".join(text.split()))
        hsize = header_dtype.itemsize
        if len(raw) < hsize:
            raise ValueError(f"DataArray {el.get('Name')!r}: truncated header")
        nbytes = int(np.frombuffer(raw[:hsize], dtype=header_dtype)[0])
        if len(raw) - hsize != nbytes:
            raise ValueError(
                f"DataArray {el.get('Name')!r}: header says {nbytes} bytes, found {len(raw) - hsize}"
            )
        arr = np.frombuffer(raw[hsize:], dtype=dtype).copy()
    elif fmt == "ascii":
        arr = np.array(text.split(), dtype=np.float64 if dtype.kind == "f" else np.int64).astype(dtype)
    else:
        raise ValueError(f"unsupported DataArray format {fmt!r} (only binary/ascii inline)")
    ncomp = int(el.get("NumberOfComponents", "1"))
    if ncomp != 1:
        arr = arr.reshape(-1, ncomp)
    # native byte order for the caller (values and dtype kind/size unchanged)
    return arr.astype(arr.dtype.newbyteorder("="), copy=False)


def read_vtu(path: PathLike) -> dict[str, np.ndarray]:
    """``_read_vtu``; a missing or damaged file raises ``tmps.errors.RunFileError`` naming it."""
    try:
        return _read_vtu(path)
    except _DAMAGED as e:
        raise damaged(path, "the ParaView piece", e) from None


def _read_vtu(path: PathLike) -> dict[str, np.ndarray]:
    """Read a .vtu written by ``write_vtu`` into a dict of numpy arrays.

    Minimal parser (xml.etree + base64 + numpy) of exactly that layout: one
    Piece, inline ``binary`` (uncompressed, UInt32 or UInt64 header) or
    ``ascii`` DataArrays.  Compressed or appended data raise ``ValueError``.

    The dict holds ``"points"`` ((N, 3) Float64, m); every PointData array by
    its name (``"pressure"`` (N,) Pa, ``"velocity"`` (N, 3) m/s,
    ``"number_density"`` (N,), ``"kind"`` (N,) int8, ``"surface"`` (N,)
    uint8); the cell arrays ``"connectivity"``, ``"offsets"``, ``"types"``;
    and every FieldData array by name (``"TimeValue"``: shape (1,), s) if
    present.
    """
    root = ET.parse(path).getroot()
    if root.tag != "VTKFile" or root.get("type") != "UnstructuredGrid":
        raise ValueError(f"{path}: not a VTK UnstructuredGrid file")
    if root.get("byte_order", "LittleEndian") != "LittleEndian":
        raise ValueError(f"{path}: only LittleEndian is supported")
    if root.get("compressor"):
        raise ValueError(f"{path}: compressed data is not supported")
    header_dtype = _HEADER_DTYPES[root.get("header_type", "UInt32")]
    grid = root.find("UnstructuredGrid")
    pieces = grid.findall("Piece")
    if len(pieces) != 1:
        raise ValueError(f"{path}: expected exactly one Piece, found {len(pieces)}")
    piece = pieces[0]
    npts = int(piece.get("NumberOfPoints"))

    out: dict[str, np.ndarray] = {}
    fd = grid.find("FieldData")
    if fd is not None:
        for el in fd.findall("DataArray"):
            out[el.get("Name")] = _decode_data_array(el, header_dtype)
    out["points"] = _decode_data_array(piece.find("Points/DataArray"), header_dtype).reshape(npts, 3)
    cells = piece.find("Cells")
    if cells is not None:
        for el in cells.findall("DataArray"):
            out[el.get("Name")] = _decode_data_array(el, header_dtype)
    pd = piece.find("PointData")
    if pd is not None:
        for el in pd.findall("DataArray"):
            arr = _decode_data_array(el, header_dtype)
            if arr.shape[0] != npts:
                raise ValueError(f"{path}: PointData {el.get('Name')!r} has {arr.shape[0]} tuples, expected {npts}")
            out[el.get("Name")] = arr
    return out


# --------------------------------------------------------------------------
# .pvd
# --------------------------------------------------------------------------
def read_pvd(path: PathLike) -> list[tuple[float, str]]:
    """``_read_pvd``; a missing or damaged file raises ``tmps.errors.RunFileError`` naming it."""
    try:
        return _read_pvd(path)
    except _DAMAGED as e:
        raise damaged(path, "the ParaView collection", e) from None


def _read_pvd(path: PathLike) -> list[tuple[float, str]]:
    """Read a .pvd collection; return ``[(t, filename), ...]`` in file order.

    ``t`` is the ``timestep`` attribute (s, as float); ``filename`` is the
    ``file`` attribute exactly as stored, i.e. relative to the .pvd's directory
    for files written by ``PvdWriter``
    (use ``os.path.join(os.path.dirname(path), filename)`` to open it).
    """
    root = ET.parse(path).getroot()
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ValueError(f"{path}: not a VTK Collection (.pvd) file")
    coll = root.find("Collection")
    if coll is None:
        return []
    return [(float(ds.get("timestep")), ds.get("file")) for ds in coll.findall("DataSet")]


class PvdWriter:
    """Maintain a ParaView .pvd time collection, rewritten atomically after every ``add``.

    A run killed at any moment therefore leaves a valid .pvd that lists every
    snapshot added so far.

    ``path`` is the .pvd file (its directory is created if missing).  With
    ``resume`` False (the default) the collection starts empty and is written
    at once, replacing any existing file at ``path``; with ``resume`` True the
    entries of an existing ``path`` are loaded and appended to, for runs
    resumed from a checkpoint (where ``path`` does not exist, it starts empty
    as with False).

    Time policy: entries are kept sorted by time.  ``add`` at time ``t``
    first drops every existing entry with time ``>= t``: after a restart from
    a checkpoint older than the last snapshot of the killed run, those later
    snapshots are stale and will be rewritten by the resumed run.
    """

    def __init__(self, path: PathLike, resume: bool = False):
        self.path = Path(path)
        self._entries: list[tuple[float, str]] = []
        if resume and self.path.exists():
            self._entries = sorted(read_pvd(self.path), key=lambda e: e[0])
        else:
            self._write()

    @property
    def entries(self) -> list[tuple[float, str]]:
        """Copy of the current ``[(t [s], filename relative to the .pvd directory), ...]``."""
        return list(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def add(self, t: float, vtu_path: PathLike) -> None:
        """Append snapshot ``vtu_path`` at simulation time ``t`` (s) and rewrite the .pvd atomically.

        ``vtu_path`` is a filesystem path (absolute, or relative to the current
        working directory, i.e. the path the .vtu was written to); it is stored
        relative to the .pvd's directory with '/' separators, so the output
        folder can be moved as a whole.  Entries with time ``>= t`` are dropped
        first (see the class docstring).
        """
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"time must be finite, got {t}")
        rel = os.path.relpath(os.path.abspath(vtu_path), os.path.abspath(self.path.parent))
        rel = rel.replace(os.sep, "/")
        self._entries = [e for e in self._entries if e[0] < t]
        self._entries.append((t, rel))
        self._write()

    def truncate_after(self, t: float) -> None:
        """Drop all entries with time ``> t`` (s) and rewrite the .pvd atomically."""
        self._entries = [e for e in self._entries if e[0] <= float(t)]
        self._write()

    def _write(self) -> None:
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
            "<Collection>",
        ]
        for t, fname in self._entries:
            # repr(float) round-trips exactly through float()
            lines.append(f'<DataSet timestep="{t!r}" group="" part="0" file={quoteattr(fname)}/>')
        lines += ["</Collection>", "</VTKFile>", ""]
        atomic_write_bytes(self.path, "\n".join(lines).encode("utf-8"))
