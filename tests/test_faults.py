"""Faults a run survives: writes the file system refuses, damaged or missing run files,
degenerate settings.  Each ends in one line naming what is wrong and a non-zero exit (or a warning
where the setting is legal), never a traceback, and no output written before it is lost or changed.

The faults are injected in-process, no root needed: an output path through a regular file
(NotADirectoryError), and ``outputs.files._commit`` (the last step of every atomic write) raising
ENOSPC on its Nth call for a chosen kind of file.
"""

import errno
import json
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

import tmps
from tmps import cli
from tmps.errors import OutputError, RunFileError
from tmps.outputs import files
from tmps.outputs.series import read_series
from tmps.outputs.snapshots import list_snapshots, load_snapshot

SCENES = Path(__file__).resolve().parents[1] / "scenes"
HYDRO = str(SCENES / "hydrostatic.py")
# 500 fluid particles, 44 steps to 0.03 s: snapshots and checkpoints at 0, 0.01, 0.02, 0.03 s
SMALL = ["--l0", "4e-3", "--t-end", "0.03", "--snapshot-every", "0.01", "--checkpoint-every", "0.01", "--quiet",
         "--no-render"]
REAL_COMMIT = files._commit


def one_line(err: str) -> str:
    """The message of a command that must say one thing: exactly one non-empty stderr line, no traceback."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1, lines
    return lines[0]


def disk_full_on(monkeypatch, n: int, match) -> list:
    """From the ``n``-th (1-based) atomic write of a file whose name ``match``es on, the disk is full
    (OSError ENOSPC); returns the list of paths refused."""
    real, seen, refused = files._commit, [0], []

    def commit(tmp, path):
        if match(Path(path)):
            seen[0] += 1
            if seen[0] >= n:
                refused.append(Path(path))
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(tmp, path)

    monkeypatch.setattr(files, "_commit", commit)
    return refused


def file_bytes(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run (the state a disk-full run resumed must reach, bit for bit)."""
    out = tmp_path_factory.mktemp("faults") / "reference"
    assert cli.main(["run", HYDRO, "--out", str(out), *SMALL]) == 0
    return out


# ----------------------------------------------------------------------------- writes that fail

def test_an_output_folder_under_a_regular_file_is_refused_in_one_line_before_any_kernel_compiles(
        tmp_path, capsys, monkeypatch):
    (tmp_path / "notes.txt").write_text("mine\n")
    import tmps.runner

    monkeypatch.setattr(tmps.runner, "Runner", None)  # a run that got as far as building its solver fails here
    rc = cli.main(["run", HYDRO, "--out", str(tmp_path / "notes.txt" / "run"), *SMALL])
    line = one_line(capsys.readouterr().err)
    assert rc == 2
    assert "cannot write" in line and "notes.txt" in line and "Not a directory" in line and "choose another" in line
    assert (tmp_path / "notes.txt").read_text() == "mine\n"


@pytest.mark.slow
def test_a_full_disk_mid_run_stops_in_one_line_keeps_every_file_and_resumes_bit_for_bit(
        reference, tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    refused = disk_full_on(monkeypatch, 3, lambda p: p.parent.name == "snapshots")  # the snapshot at t = 0.02 s
    rc = cli.main(["run", HYDRO, "--out", str(out), *SMALL])
    line = one_line(capsys.readouterr().err)
    assert rc == 1 and refused and refused[0].name == "snap_000002.npz"
    assert f"cannot write {out / 'snapshots' / 'snap_000002.npz'}: No space left on device" in line
    assert "free some space" in line and f"--resume {out}" in line and "(t = 0.01" in line
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "failed" and "No space left on device" in man["reason"]
    assert [p.name for p in list_snapshots(out)] == ["snap_000000.npz", "snap_000001.npz"]
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]  # no temporary file left behind
    kept = {k: v for k, v in file_bytes(out).items() if k.startswith("snapshots/")}

    monkeypatch.setattr(files, "_commit", REAL_COMMIT)  # the space freed
    assert cli.main(["run", HYDRO, "--resume", str(out), "--quiet", "--no-render"]) == 0
    after = file_bytes(out)
    assert all(after[k] == v for k, v in kept.items())  # the files completed before the fault: unchanged
    assert json.loads((out / "manifest.json").read_text())["status"] == "finished"
    ref, got = list_snapshots(reference), list_snapshots(out)
    assert [p.name for p in got] == [p.name for p in ref]
    for a, b in zip(ref, got):
        za, zb = load_snapshot(a), load_snapshot(b)
        assert za.keys() == zb.keys()
        for k in za:
            assert np.array_equal(za[k], zb[k]), (b.name, k)  # bit for bit, the final state included
    assert (out / "series.csv").read_text() == (reference / "series.csv").read_text()


@pytest.mark.slow
def test_a_full_disk_before_any_checkpoint_says_to_run_again(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    disk_full_on(monkeypatch, 1, lambda p: p.parent.name == "checkpoint")
    rc = cli.main(["run", HYDRO, "--out", str(out), "--l0", "4e-3", "--t-end", "0.01", "--checkpoint-every", "0.005",
                   "--snapshot-every", "0.005",
                   "--quiet", "--no-render"])
    line = one_line(capsys.readouterr().err)
    assert rc == 1
    assert f"cannot write {out / 'checkpoint' / 'state.npz'}: No space left on device" in line
    assert "no checkpoint to resume from" in line and "run it again" in line
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"
    assert [p.name for p in list_snapshots(out)] == ["snap_000000.npz", "snap_000001.npz"]  # written before: kept
    assert not (out / "checkpoint" / "state.npz").exists()


@pytest.mark.slow
def test_a_manifest_the_disk_refuses_at_the_end_is_no_silent_success(tmp_path, capsys, monkeypatch):
    """The run's last write, the manifest saying "finished", refused: exit 1 and one line; the
    manifest keeps its last complete version ("running"), the series and snapshots are there."""
    out = tmp_path / "run"
    disk_full_on(monkeypatch, 2, lambda p: p.name == "manifest.json")
    rc = cli.main(["run", HYDRO, "--out", str(out), "--l0", "4e-3", "--t-end", "0.004", "--checkpoint-every", "0",
                   "--snapshot-every", "0",
                   "--quiet", "--no-render"])
    line = one_line(capsys.readouterr().err)
    assert rc == 1 and f"cannot write {out / 'manifest.json'}: No space left on device" in line
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    assert read_series(out / "series.csv")["t"][-1] == pytest.approx(0.004)
    assert len(list_snapshots(out)) == 2


@pytest.mark.parametrize("name,write", [
    ("series.csv", lambda d: _series(d).flush()),
    ("run.pvd", lambda d: __import__("tmps.outputs.vtk", fromlist=["PvdWriter"]).PvdWriter(d / "run.pvd")),
    ("snap.vtu", lambda d: __import__("tmps.outputs.vtk", fromlist=["write_vtu"]).write_vtu(
        d / "snap.vtu", np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros(2), np.zeros(2, np.int8),
        np.zeros(2, bool))),
    ("frame.png", lambda d: _png(d / "frame.png")),
    ("bench.csv", lambda d: __import__("tmps.bench", fromlist=["write_table"]).write_table([{"setting": "a"}], d)),
])
def test_every_writer_refuses_a_full_disk_with_the_file_and_keeps_the_old_version(tmp_path, monkeypatch, name,
                                                                                  write):
    old = tmp_path / name
    old.write_bytes(b"the version before")
    disk_full_on(monkeypatch, 1, lambda p: p.name == name)
    with pytest.raises(OutputError) as e:
        write(tmp_path)
    assert str(e.value) == f"cannot write {old}: No space left on device; free some space on that disk"
    assert isinstance(e.value, OSError) and e.value.errno == errno.ENOSPC
    assert old.read_bytes() == b"the version before"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]  # no temporary file


def _series(d):
    from tmps.outputs.series import SeriesWriter

    s = SeriesWriter(d / "series.csv")
    s.add({"t": 0.0, "step": 0})
    return s


def _png(path):
    from PIL import Image

    with files.atomic_path(path) as tmp:
        Image.new("RGB", (4, 4)).save(tmp, format="PNG")


@pytest.mark.slow
def test_tmps_render_into_an_unwritable_folder_is_one_line(reference, tmp_path, capsys):
    (tmp_path / "plain").write_text("")
    from tmps.render.command import render_argv

    rc, _ = render_argv(reference, ["--out", str(tmp_path / "plain" / "frames"), "--times", "0.01"])
    line = one_line(capsys.readouterr().err)
    assert rc == 1 and "cannot write" in line and "plain" in line and "Not a directory" in line


def test_tmps_bench_into_an_unwritable_folder_is_one_line(tmp_path, capsys):
    (tmp_path / "plain").write_text("")
    rc = cli.main(["bench", HYDRO, "--vary", "l0=4e-3", "--out", str(tmp_path / "plain" / "b")])
    line = one_line(capsys.readouterr().err)
    assert rc == 1 and line.startswith("tmps bench: cannot write") and "Not a directory" in line


# ----------------------------------------------------------------------------- damaged or missing files

@pytest.fixture
def damaged_run(reference, tmp_path):
    """A copy of the reference run, to damage."""
    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    return out


def cut_short(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def test_tmps_render_skips_a_damaged_snapshot_with_a_warning_and_renders_the_rest(damaged_run, capsys):
    cut_short(damaged_run / "snapshots" / "snap_000001.npz")
    assert cli.main(["render", str(damaged_run), "--what", "pressure"]) == 0
    err = capsys.readouterr().err
    warned = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(warned) == 1 and "snap_000001.npz is damaged" in warned[0] and "BadZipFile" in warned[0]
    assert "Traceback" not in err
    frames = sorted((damaged_run / "frames").glob("pressure_*.png"))
    assert len(frames) == 3  # snapshots 0, 2 and 3
    index = (damaged_run / "frames" / "index.csv").read_text()
    assert "snap_000001" not in index and "snap_000002" in index


def test_tmps_render_with_every_snapshot_damaged_refuses_frames_in_one_line_but_plots(damaged_run, capsys):
    for f in list_snapshots(damaged_run):
        cut_short(f)
    assert cli.main(["render", str(damaged_run)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert [ln for ln in err.splitlines() if "warning" not in ln] == [
        f"tmps render: error: no readable snapshot left in {damaged_run / 'snapshots'}: all 4 are damaged"]
    assert not (damaged_run / "frames").exists()
    assert cli.main(["render", str(damaged_run), "--plot"]) == 0  # the series needs no snapshot
    assert (damaged_run / "plots" / "series.png").is_file()


@pytest.mark.parametrize("name,read,what", [
    ("manifest.json", lambda r: r.manifest, "the manifest"),
    ("series.csv", lambda r: r.series, "the series"),
    ("snapshots/snap_000002.npz", lambda r: r.snapshot(0.02), "the snapshot"),
])
def test_tmps_load_raises_run_file_error_naming_a_damaged_file(damaged_run, name, read, what):
    target = damaged_run / name
    target.write_bytes(b"\xff\xfe not what was written" if name != "series.csv" else b"")
    run = tmps.load(damaged_run)
    with pytest.raises(tmps.RunFileError, match=f"^{what} {target}") as e:
        read(run)
    assert "damaged" in str(e.value)


def test_tmps_load_of_a_folder_without_a_run_raises_run_file_error(tmp_path):
    with pytest.raises(tmps.RunFileError, match="not a run folder"):
        tmps.load(tmp_path)
    with pytest.raises(FileNotFoundError):  # RunFileMissing is one too
        tmps.load(tmp_path)


def test_a_damaged_checkpoint_or_manifest_refuses_resume_in_one_line_and_changes_nothing(damaged_run, capsys):
    cut_short(damaged_run / "checkpoint" / "state.npz")
    before = file_bytes(damaged_run)
    assert cli.main(["run", HYDRO, "--resume", str(damaged_run), "--quiet", "--no-render"]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"the checkpoint {damaged_run / 'checkpoint' / 'state.npz'} cannot be read" in line
    (damaged_run / "manifest.json").write_text('{"scene": "hydrostatic", "par')
    before["manifest.json"] = (damaged_run / "manifest.json").read_bytes()
    assert cli.main(["run", HYDRO, "--resume", str(damaged_run), "--quiet", "--no-render"]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"the manifest {damaged_run / 'manifest.json'} is damaged (JSONDecodeError" in line
    assert file_bytes(damaged_run) == before


def test_damaged_and_missing_paraview_files_name_the_file(tmp_path):
    from tmps.outputs.vtk import PvdWriter, read_pvd, read_vtu

    pvd = tmp_path / "run.pvd"
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection"><Collection><DataSet timestep="0.0" fi')
    with pytest.raises(RunFileError, match=f"^the ParaView collection {pvd} is damaged \\(ParseError"):
        read_pvd(pvd)
    with pytest.raises(RunFileError, match="ParaView collection"):
        PvdWriter(pvd, resume=True)
    with pytest.raises(RunFileError, match=f"^the ParaView piece {tmp_path / 'snap_000000.vtu'} is missing"):
        read_vtu(tmp_path / "snap_000000.vtu")


def test_a_damaged_series_names_the_file(tmp_path):
    (tmp_path / "series.csv").write_bytes(b"t,step\n0.0,0\n\xff\xfe\n")
    with pytest.raises(RunFileError, match="the series .*series.csv is damaged \\(UnicodeDecodeError"):
        read_series(tmp_path / "series.csv")
    assert isinstance(RunFileError("x"), ValueError)


# ----------------------------------------------------------------------------- degenerate settings

def test_a_fluid_too_few_particles_across_is_refused_with_the_count_and_the_least(tmp_path, capsys, monkeypatch):
    import tmps.runner

    monkeypatch.setattr(tmps.runner, "Runner", None)  # never reached: refused before any kernel compiles
    rc = cli.main(["run", str(SCENES / "droplet.py"), "--l0", "0.004", "--out", str(tmp_path / "d"), "--quiet"])
    line = one_line(capsys.readouterr().err)
    assert rc == 2
    assert line == ("tmps run: the fluid is 3 particles across (3 wide, 3 rows) and 7 in all at l0 = 0.004 m; "
                    "a run needs at least 9 across (2 re_max + 1, re_max = 4 l0) and 74 in all: choose l0 <= "
                    "0.0012 m or a larger fluid region")
    assert not (tmp_path / "d").exists()


def test_too_few_particles_in_all_is_refused_even_when_wide_enough():
    from helpers import lattice_block, scene_from_particles
    from tmps.geometry import GeometryError
    from tmps.sanity import check_resolution

    l0 = 1e-3
    wide = scene_from_particles(lattice_block("staggered", l0, 0.02, 0.008), l0=l0)  # 21 x 10 rows: fine
    check_resolution(wide)
    ring = lattice_block("staggered", l0, 0.02, 0.02)
    keep = np.abs(ring.pos - 0.01).max(axis=1) > 0.0095  # a hollow square: 20 wide, 20 rows, few particles
    ring.pos, ring.vel, ring.kind = ring.pos[keep], ring.vel[keep], ring.kind[keep]
    with pytest.raises(GeometryError, match=r"\b(\d+) in all at l0 = 0.001 m; .* and 74 in all"):
        check_resolution(scene_from_particles(ring, l0=l0))


def test_every_scene_default_and_preset_is_fine_enough():
    from tmps.scene import load_module, load_scene

    for path in sorted(SCENES.glob("*.py")):
        mod = load_module(path)
        for preset in [None, *getattr(mod, "PRESETS", {})]:
            load_scene(mod, preset=preset)  # raises on a degenerate one


def test_suspect_settings_warn_in_one_line_each():
    from tmps.scene import load_scene
    from tmps.sanity import suspect_settings

    assert suspect_settings(load_scene(HYDRO)) == []
    lines = suspect_settings(load_scene(HYDRO, overrides={"t_end": 0.01, "courant": 0.8}))
    assert len(lines) == 2
    assert lines[0].startswith("snapshot_every = 0.1 s is longer than the run (t_end = 0.01 s)")
    assert lines[1].startswith("courant = 0.8 is above 0.5")
    drop = load_scene(SCENES / "droplet.py", overrides={"capillary_factor": 0.5})
    assert [ln.split(" with")[0] for ln in suspect_settings(drop)] == ["capillary_factor = 0.5"]
    assert suspect_settings(load_scene(SCENES / "droplet.py", overrides={"capillary_factor": 0.25})) == []


def test_a_zero_length_run_is_a_geometry_preview_that_says_so(tmp_path, capsys):
    out = tmp_path / "preview"
    rc = cli.main(["run", HYDRO, "--out", str(out), "--l0", "4e-3", "--t-end", "0", "--set", "courant=0.8",
                   "--no-render", "--quiet", "--checkpoint-every", "0"])
    cap = capsys.readouterr()
    assert rc == 0
    assert "tmps: warning: courant = 0.8 is above 0.5" in cap.err
    assert "t_end = 0: a geometry preview, no step is taken" in cap.err and "Traceback" not in cap.err
    assert cap.out.startswith("preview: hydrostatic") and "0 steps" in cap.out
    assert [p.name for p in list_snapshots(out)] == ["snap_000000.npz"]
    assert [p.name for p in (out / "frames").iterdir()] == ["run_pressure_000000.png"]
    man = json.loads((out / "manifest.json").read_text())
    assert man["steps"] == 0 and man["reason"].startswith("geometry preview")


def test_zipfile_bad_zip_is_what_a_cut_snapshot_raises_without_the_reader():
    """The reader's wrap is needed: numpy itself raises BadZipFile, no ValueError or OSError."""
    assert not issubclass(zipfile.BadZipFile, (ValueError, OSError))
