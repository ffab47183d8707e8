"""Properties of the ParaView writers in tmps.outputs.vtk."""

import base64
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tmps.outputs import vtk
from tmps.outputs.vtk import PvdWriter, read_pvd, read_vtu, write_vtu


def _particles(N=37, seed=0, float_dtype=np.float64):
    rng = np.random.default_rng(seed)
    return dict(
        pos=rng.uniform(-1.0, 1.0, (N, 2)).astype(float_dtype),
        vel=rng.normal(size=(N, 2)).astype(float_dtype),
        p=rng.normal(1e3, 500.0, N).astype(float_dtype),
        n=rng.uniform(5.0, 7.0, N).astype(float_dtype),
        kind=rng.integers(0, 3, N).astype(np.int8),
        surface=rng.random(N) < 0.3,
    )


def test_vtu_round_trip_preserves_arrays(tmp_path):
    d = _particles()
    f = tmp_path / "frame.vtu"
    write_vtu(f, **d, t=0.125)
    r = read_vtu(f)
    N = len(d["p"])

    assert r["points"].dtype == np.float64 and r["points"].shape == (N, 3)
    np.testing.assert_array_equal(r["points"][:, :2], d["pos"])
    np.testing.assert_array_equal(r["points"][:, 2], 0.0)
    assert r["velocity"].dtype == np.float64 and r["velocity"].shape == (N, 3)
    np.testing.assert_array_equal(r["velocity"][:, :2], d["vel"])
    np.testing.assert_array_equal(r["velocity"][:, 2], 0.0)
    for key, name in (("p", "pressure"), ("n", "number_density")):
        assert r[name].dtype == np.float64
        np.testing.assert_array_equal(r[name], d[key])
    assert r["kind"].dtype == np.int8
    np.testing.assert_array_equal(r["kind"], d["kind"])
    assert r["surface"].dtype == np.uint8
    np.testing.assert_array_equal(r["surface"], d["surface"].astype(np.uint8))
    assert r["TimeValue"].dtype == np.float64
    np.testing.assert_array_equal(r["TimeValue"], [0.125])


def test_vtu_cells_are_one_vertex_per_particle(tmp_path):
    d = _particles(N=11)
    f = tmp_path / "frame.vtu"
    write_vtu(f, **d)
    r = read_vtu(f)
    np.testing.assert_array_equal(r["connectivity"], np.arange(11))
    np.testing.assert_array_equal(r["offsets"], np.arange(1, 12))
    np.testing.assert_array_equal(r["types"], np.full(11, vtk.VTK_VERTEX))
    assert "TimeValue" not in r  # t not given -> no FieldData


def test_vtu_float32_input_is_widened_exactly(tmp_path):
    d = _particles(float_dtype=np.float32)
    f = tmp_path / "frame.vtu"
    write_vtu(f, **d)
    r = read_vtu(f)
    assert r["pressure"].dtype == np.float64
    np.testing.assert_array_equal(r["pressure"], d["p"].astype(np.float64))
    np.testing.assert_array_equal(r["points"][:, :2], d["pos"].astype(np.float64))


def test_vtu_empty_particle_set_round_trips(tmp_path):
    d = _particles(N=0)
    f = tmp_path / "empty.vtu"
    write_vtu(f, **d, t=0.0)
    r = read_vtu(f)
    assert r["points"].shape == (0, 3)
    assert r["velocity"].shape == (0, 3)
    assert r["kind"].shape == (0,) and r["kind"].dtype == np.int8


def test_vtu_is_valid_xml_with_vtk_header_attributes(tmp_path):
    d = _particles(N=5)
    f = tmp_path / "frame.vtu"
    write_vtu(f, **d, t=1.5)
    root = ET.parse(f).getroot()  # raises if not well-formed XML
    assert root.tag == "VTKFile"
    assert root.attrib == {
        "type": "UnstructuredGrid",
        "version": "1.0",
        "byte_order": "LittleEndian",
        "header_type": "UInt64",
    }
    piece = root.find("UnstructuredGrid/Piece")
    assert piece.get("NumberOfPoints") == "5" and piece.get("NumberOfCells") == "5"
    types = {el.get("Name"): el.get("type") for el in piece.iter("DataArray")}
    assert types == {
        "pressure": "Float64",
        "velocity": "Float64",
        "number_density": "Float64",
        "kind": "Int8",
        "surface": "UInt8",
        "Points": "Float64",
        "connectivity": "Int64",
        "offsets": "Int64",
        "types": "UInt8",
    }
    for el in root.iter("DataArray"):
        assert el.get("format") == "binary"
    tv = root.find("UnstructuredGrid/FieldData/DataArray")
    assert tv.get("Name") == "TimeValue" and tv.get("NumberOfTuples") == "1"


def test_vtu_binary_block_is_uint64_byte_count_then_payload(tmp_path):
    # The layout VTK expects for uncompressed inline binary: one base64 stream of
    # [UInt64 LE byte count][little-endian payload].
    d = _particles(N=3)
    f = tmp_path / "frame.vtu"
    write_vtu(f, **d)
    root = ET.parse(f).getroot()
    el = next(e for e in root.iter("DataArray") if e.get("Name") == "pressure")
    raw = base64.b64decode(el.text.strip())
    assert int.from_bytes(raw[:8], "little") == 3 * 8 == len(raw) - 8
    np.testing.assert_array_equal(np.frombuffer(raw[8:], "<f8"), d["p"])


def test_vtu_rejects_mismatched_shapes(tmp_path):
    d = _particles(N=4)
    d["p"] = d["p"][:3]
    with pytest.raises(ValueError):
        write_vtu(tmp_path / "bad.vtu", **d)
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_leaves_no_temp_file(tmp_path):
    d = _particles(N=8)
    write_vtu(tmp_path / "a.vtu", **d)
    write_vtu(tmp_path / "a.vtu", **d)  # overwrite
    pvd = PvdWriter(tmp_path / "run.pvd")
    pvd.add(0.0, tmp_path / "a.vtu")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.vtu", "run.pvd"]
    assert oct(os.stat(tmp_path / "a.vtu").st_mode & 0o777) == oct(0o644)


def test_failed_atomic_write_keeps_old_file_and_removes_temp(tmp_path, monkeypatch):
    d = _particles(N=8)
    f = tmp_path / "a.vtu"
    write_vtu(f, **d, t=1.0)
    before = f.read_bytes()

    def boom(src, dst):
        raise OSError("simulated crash during rename")

    monkeypatch.setattr(vtk.os, "replace", boom)
    with pytest.raises(OSError):
        write_vtu(f, **_particles(N=8, seed=1), t=2.0)
    assert f.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.vtu"]


def test_pvd_lists_added_times_in_order_relative_to_pvd(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    pvd = PvdWriter(out / "run.pvd")
    assert read_pvd(out / "run.pvd") == []  # valid (empty) from construction
    times = [0.0, 0.01, 0.1 + 0.2, 1.0 / 3.0]
    for i, t in enumerate(times):
        pvd.add(t, out / f"frame_{i:06d}.vtu")
        # valid after every add: a killed run keeps what was written so far
        assert [e[0] for e in read_pvd(out / "run.pvd")] == times[: i + 1]
    entries = read_pvd(out / "run.pvd")
    assert entries == [(t, f"frame_{i:06d}.vtu") for i, t in enumerate(times)]  # exact float round trip
    assert pvd.entries == entries
    root = ET.parse(out / "run.pvd").getroot()
    assert root.get("type") == "Collection" and root.get("version") == "1.0"


def test_pvd_survives_reopen_and_append(tmp_path):
    pvd = PvdWriter(tmp_path / "run.pvd")
    pvd.add(0.0, tmp_path / "f0.vtu")
    pvd.add(0.5, tmp_path / "f1.vtu")
    del pvd

    resumed = PvdWriter(tmp_path / "run.pvd", resume=True)
    assert resumed.entries == [(0.0, "f0.vtu"), (0.5, "f1.vtu")]
    resumed.add(1.0, tmp_path / "f2.vtu")
    assert read_pvd(tmp_path / "run.pvd") == [(0.0, "f0.vtu"), (0.5, "f1.vtu"), (1.0, "f2.vtu")]


def test_pvd_resume_from_older_checkpoint_replaces_stale_entries(tmp_path):
    pvd = PvdWriter(tmp_path / "run.pvd")
    for i, t in enumerate([0.0, 0.1, 0.2, 0.3]):
        pvd.add(t, tmp_path / f"f{i}.vtu")
    resumed = PvdWriter(tmp_path / "run.pvd", resume=True)
    resumed.add(0.2, tmp_path / "g2.vtu")  # restart from checkpoint at t=0.15
    assert read_pvd(tmp_path / "run.pvd") == [(0.0, "f0.vtu"), (0.1, "f1.vtu"), (0.2, "g2.vtu")]
    resumed.truncate_after(0.1)
    assert read_pvd(tmp_path / "run.pvd") == [(0.0, "f0.vtu"), (0.1, "f1.vtu")]


def test_pvd_without_resume_starts_empty(tmp_path):
    pvd = PvdWriter(tmp_path / "run.pvd")
    pvd.add(0.0, tmp_path / "f0.vtu")
    assert PvdWriter(tmp_path / "run.pvd").entries == []
    assert read_pvd(tmp_path / "run.pvd") == []


def test_pvd_resume_on_missing_file_starts_empty(tmp_path):
    pvd = PvdWriter(tmp_path / "new.pvd", resume=True)
    assert pvd.entries == []
    pvd.add(0.0, tmp_path / "sub" / "f0.vtu")
    assert read_pvd(tmp_path / "new.pvd") == [(0.0, "sub/f0.vtu")]
