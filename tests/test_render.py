"""Tests of tmps.render on synthetic snapshots and run directories (no solver, no display)."""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tmps import render
from tmps.kinds import DUMMY, FLUID, WALL
from tmps.render import video as video_mod
from tmps.render.data import every_indices, nearest_indices, read_xy_csv
from tmps.render.raster import colormap_lut

L0 = 0.002  # m
DOMAIN = ((-0.01, -0.01), (0.06, 0.05))  # m


# ----------------------------------------------------------------------------- synthetic data

def make_snapshot(t=0.1, nx=20, ny=15, l0=L0, vel=(0.0, 0.0), walls=True):
    """A fluid block nx*ny at spacing l0 on a floor of one wall row and two dummy rows; p = 100 Pa * depth / height."""
    fx, fy = np.meshgrid((np.arange(nx) + 0.5) * l0, (np.arange(ny) + 0.5) * l0)
    pos = [np.stack([fx.ravel(), fy.ravel()], axis=1)]
    kind = [np.full(nx * ny, FLUID, np.int8)]
    if walls:
        for row, k in ((-0.5, WALL), (-1.5, DUMMY), (-2.5, DUMMY)):
            x = (np.arange(-3, nx + 3) + 0.5) * l0
            pos.append(np.stack([x, np.full_like(x, row * l0)], axis=1))
            kind.append(np.full(len(x), k, np.int8))
    pos = np.concatenate(pos)
    kind = np.concatenate(kind)
    n = len(pos)
    height = ny * l0
    p = np.where(kind == FLUID, 100.0 * (height - pos[:, 1]) / height, 0.0)
    v = np.zeros((n, 2))
    v[kind == FLUID] = vel
    return {"t": float(t), "step": 10, "pos": pos, "vel": v, "p": p, "n": np.full(n, 6.0), "kind": kind,
            "surface": np.zeros(n, bool)}


def make_run(run_dir: Path, n_snap=4, dt_out=0.05, series=True):
    """Write a small run directory shaped like the solver's: manifest, series.csv, snapshots/snap_NNNNNN.npz."""
    (run_dir / "snapshots").mkdir(parents=True)
    for i in range(n_snap):
        s = make_snapshot(t=i * dt_out, nx=10, ny=8, vel=(0.1 * i, -0.05))
        np.savez(run_dir / "snapshots" / f"snap_{i:06d}.npz", **s)
    manifest = {"scene": "pipe", "status": "done", "params": {"l0": L0},
                "counts": {"fluid": 80, "wall": 16, "dummy": 32}, "domain": [[-0.008, -0.008], [0.028, 0.024]]}
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    if series:
        t = np.arange(n_snap * 5) * dt_out / 5
        rows = ["t,dt,cg_iterations,cg_residual,max_speed,column_length,tank_level,pipe_mean_velocity,p_inside,p_outside"]
        for tt in t:
            rows.append(f"{tt},1e-4,40,1e-9,{0.1 + tt},{0.05 * (1 - np.exp(-tt / 0.05))},{0.1 - 0.02 * tt},"
                        f"{tt},{100 - tt},50")
        (run_dir / "series.csv").write_text("\n".join(rows) + "\n")
    return run_dir


def parse(argv):
    """Parse ``tmps render`` arguments the way the CLI will."""
    parser = argparse.ArgumentParser(prog="tmps render")
    render.add_render_arguments(parser)
    return parser.parse_args([str(a) for a in argv])


def isolated_particles(values, l0=L0):
    """Fluid particles far apart (10 l0) with pressures ``values`` (Pa), plus their positions."""
    n = len(values)
    pos = np.stack([(np.arange(n) * 10 + 2) * l0, np.full(n, 10 * l0)], axis=1)
    return {"t": 0.25, "pos": pos, "vel": np.zeros((n, 2)), "p": np.asarray(values, float),
            "kind": np.full(n, FLUID, np.int8)}


# ----------------------------------------------------------------------------- frames

def test_pressure_frame_has_requested_size():
    """A frame has exactly the (width, height) asked for."""
    r = render.FrameRenderer(DOMAIN, L0, "pressure", render.FrameOptions(size=(320, 240)))
    img = r.render(make_snapshot())
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8


def test_pressure_colour_at_particle_matches_colormap():
    """The pixel at a particle's position has the colour map's colour for its pressure (0..100 Pa, clamped outside)."""
    values = [0.0, 25.0, 50.0, 100.0, 250.0, -40.0]  # Pa; the last two clamp to the ends
    snap = isolated_particles(values)
    r = render.FrameRenderer(((0, 0), (0.13, 0.04)), L0, "pressure", render.FrameOptions(size=(800, 300)))
    img = r.render(snap)
    rows, cols = r.view.pixel_index(snap["pos"])
    lut = colormap_lut("jet")
    for v, row, col in zip(values, rows, cols):
        frac = np.clip(v / 100.0, 0, 1)
        expected = lut[int(round(frac * 255))]
        assert tuple(img[row, col]) == tuple(expected), f"p = {v} Pa"
    assert tuple(img[rows[0], cols[0]]) != tuple(img[rows[3], cols[3]])  # blue end differs from red end


def test_pressure_range_option_changes_colour():
    """A narrower pressure range moves a particle's colour to the map's end."""
    snap = isolated_particles([50.0])
    r = render.FrameRenderer(((0, 0), (0.03, 0.04)), L0, "pressure",
                             render.FrameOptions(size=(200, 200), p_range=(0.0, 50.0)))
    row, col = (a[0] for a in r.view.pixel_index(snap["pos"]))
    assert tuple(r.render(snap)[row, col]) == tuple(colormap_lut("jet")[-1])


def test_colorbar_ends_have_colormap_end_colours():
    """The colour bar's top row is the colour map's last colour and its bottom row the first."""
    for what, cmap in (("pressure", "jet"), ("velocity", "viridis")):
        opts = render.FrameOptions(size=(400, 300), pressure_cmap="jet", speed_cmap="viridis")
        r = render.FrameRenderer(DOMAIN, L0, what, opts)
        img = r.render(make_snapshot(vel=(0.2, 0.0)))
        c0, r0, c1, r1 = r.layout.colorbar
        mid = (c0 + c1) // 2
        lut = colormap_lut(cmap)
        assert tuple(img[r0, mid]) == tuple(lut[-1]), what
        assert tuple(img[r1 - 1, mid]) == tuple(lut[0]), what
        assert c1 <= 400 and r1 <= 300


def test_disc_diameter_is_l0_in_pixels():
    """A particle is drawn as a disc of diameter l0 at the frame's scale."""
    l0 = 0.004  # m; a 0.1 m wide view at about 500 px -> about 5000 px/m -> discs about 20 px across
    snap = {"t": 0.0, "pos": np.array([[0.05, 0.05]]), "vel": np.zeros((1, 2)), "p": np.array([100.0]),
            "kind": np.full(1, FLUID, np.int8)}
    opts = render.FrameOptions(size=(500, 500), layers=frozenset({"fluid"}))
    r = render.FrameRenderer(((0, 0), (0.1, 0.1)), l0, "pressure", opts)
    img = r.render(snap)
    painted = np.any(img != 255, axis=2)
    radius_px = 0.5 * l0 * r.view.scale
    assert radius_px == pytest.approx(10.0, rel=0.05)  # only small margins around the particle area
    assert painted.sum() == pytest.approx(np.pi * radius_px ** 2, rel=0.08)
    rows = np.nonzero(painted.any(axis=1))[0]
    assert rows.max() - rows.min() + 1 == pytest.approx(2 * radius_px, abs=1.5)


def test_walls_grey_and_dummies_lighter_or_hidden():
    """Pressure walls are grey, dummies lighter grey, and hiding the dummies leaves background."""
    snap = make_snapshot()
    wall = np.nonzero(snap["kind"] == WALL)[0][5]
    dummy = np.nonzero(snap["kind"] == DUMMY)[0][5]
    opts = render.FrameOptions(size=(400, 300))
    r = render.FrameRenderer(DOMAIN, L0, "pressure", opts)
    img = r.render(snap)
    rw, cw = (a[wall] for a in r.view.pixel_index(snap["pos"]))
    rd, cd = (a[dummy] for a in r.view.pixel_index(snap["pos"]))
    assert tuple(img[rw, cw]) == opts.wall_color
    assert tuple(img[rd, cd]) == opts.dummy_color
    assert sum(opts.dummy_color) > sum(opts.wall_color)
    hidden = render.FrameRenderer(DOMAIN, L0, "pressure", opts.without("dummies")).render(snap)
    assert tuple(hidden[rd, cd]) == opts.background


def test_ghosts_and_nan_particles_are_not_drawn_and_do_not_move_the_view():
    """Ghost particles (kind 3) and blown-up (NaN) particles are neither drawn nor part of the default view."""
    snap = make_snapshot()
    clean = render.FrameRenderer(DOMAIN, L0, "velocity", render.FrameOptions(size=(300, 240))).render(snap)
    n = len(snap["pos"])
    extra = {"pos": np.array([[0.03, 0.02], [np.nan, np.nan], [5.0, 5.0]]), "vel": np.array([[1.0, 0], [0, 0], [0, 0]]),
             "p": np.array([50.0, np.nan, 0.0]), "kind": np.array([3, 0, 3], np.int8)}
    dirty = {k: np.concatenate([snap[k], extra[k]]) if k in extra else snap[k] for k in snap}
    dirty["n"] = np.ones(n + 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        img = render.FrameRenderer(DOMAIN, L0, "velocity", render.FrameOptions(size=(300, 240))).render(dirty)
        dom = render.data.domain_from_particles(dirty["pos"], dirty["kind"], L0)
    assert np.array_equal(img, clean)
    lo, hi = snap["pos"].min(axis=0) - L0, snap["pos"].max(axis=0) + L0
    assert np.allclose(dom, [lo, hi])


def test_time_label_is_drawn_only_in_label_area():
    """The time label changes with t, only above the particle area, and disappears with its layer."""
    r = render.FrameRenderer(DOMAIN, L0, "pressure", render.FrameOptions(size=(400, 300)))
    a = r.render(make_snapshot(t=0.1))
    b = r.render(make_snapshot(t=0.35))
    diff_rows = np.nonzero(np.any(a != b, axis=(1, 2)))[0]
    assert diff_rows.size > 0, "changing t must change the label"
    assert diff_rows.max() < r.layout.view.clip[1], "only the label row may differ"
    nolabel = render.FrameRenderer(DOMAIN, L0, "pressure", render.FrameOptions(size=(400, 300)).without("labels"))
    c = nolabel.render(make_snapshot(t=0.1))
    d = nolabel.render(make_snapshot(t=0.35))
    assert np.array_equal(c, d)


def test_velocity_frame_colours_by_speed_and_draws_arrows():
    """Velocity frames colour fluid by speed and the arrow layer adds arrows."""
    snap = make_snapshot(vel=(0.3, 0.0))
    opts = render.FrameOptions(size=(400, 300), speed_range=(0.0, 0.3), speed_cmap="viridis")
    with_arrows = render.FrameRenderer(DOMAIN, L0, "velocity", opts).render(snap)
    r = render.FrameRenderer(DOMAIN, L0, "velocity", opts.without("arrows"))
    plain = r.render(snap)
    rows, cols = r.view.pixel_index(snap["pos"][:1])
    assert tuple(plain[rows[0], cols[0]]) == tuple(colormap_lut("viridis")[-1])
    black = np.all(with_arrows == 0, axis=2) & ~np.all(plain == 0, axis=2)
    assert black.sum() > 50, "arrows should add dark pixels"


def test_particle_arrows_one_per_window():
    """Per-particle arrows pick one fluid particle per occupied window."""
    snap = make_snapshot(vel=(0.1, 0.1))
    opts = render.FrameOptions(size=(400, 300), arrows="particles", window=0.01)
    r = render.FrameRenderer(DOMAIN, L0, "velocity", opts)
    anchors, vel = r.arrow_vectors(snap)
    # fluid block 0.04 m x 0.03 m from the domain origin (-0.01, -0.01): windows 1..4 in x, 1..3 in y
    assert len(anchors) == 4 * 3
    assert np.allclose(vel, (0.1, 0.1))


def test_render_frame_writes_png_from_arrays_fast(tmp_path):
    """render_frame writes a numbered PNG of the asked size from in-memory arrays, quickly for 20k particles."""
    # about 20k particles
    snap = make_snapshot(nx=160, ny=125, l0=0.0005)
    snap["l0"] = 0.0005
    out_dir = tmp_path
    opts = render.FrameOptions(size=(800, 600))
    first = render.render_frame(snap, render.frame_path(out_dir, 0), options=opts)
    assert first.name == "frame_000000.png"
    with Image.open(first) as im:
        assert im.size == (800, 600)
    t0 = time.perf_counter()
    for k in range(1, 4):
        render.render_frame(snap, render.frame_path(out_dir, k), options=opts)
    per_frame = (time.perf_counter() - t0) / 3
    assert per_frame < 0.5, f"{per_frame * 1e3:.0f} ms per frame"  # ~20 ms here; generous for shared CI cores


def test_render_frame_needs_l0():
    """render_frame refuses arrays without a particle spacing."""
    snap = make_snapshot()
    with pytest.raises(ValueError, match="l0"):
        render.render_frame(snap, "never_written.png")


# ----------------------------------------------------------------------------- PIV grid

def test_piv_uniform_velocity_equals_velocity_in_occupied_windows_and_nan_elsewhere():
    """A uniform velocity grids to itself where windows hold particles and to NaN / count 0 elsewhere."""
    rng = np.random.default_rng(0)
    pos = rng.uniform([0.0, 0.0], [0.03, 0.02], size=(500, 2))  # m, fills the lower-left 3 x 2 windows
    vel = np.tile([0.12, -0.07], (500, 1))  # m/s
    f = render.piv_grid(pos, vel, window=0.01, origin=(0.0, 0.0), shape=(4, 5))
    assert f.u.shape == (4, 5)
    occupied = f.count > 0
    assert occupied[:2, :3].all() and not occupied[2:, :].any() and not occupied[:, 3:].any()
    assert np.allclose(f.u[occupied], 0.12, atol=1e-14) and np.allclose(f.v[occupied], -0.07, atol=1e-14)
    assert np.isnan(f.u[~occupied]).all() and np.isnan(f.v[~occupied]).all()
    assert (f.count[~occupied] == 0).all() and f.count.sum() == 500
    assert np.allclose(f.x[0, :], [0.005, 0.015, 0.025, 0.035, 0.045])
    assert np.allclose(f.y[:, 0], [0.005, 0.015, 0.025, 0.035])


def test_piv_window_mean_and_outside_particles_ignored():
    """Each window holds the mean of its particles; particles off the grid are ignored."""
    pos = np.array([[0.001, 0.001], [0.009, 0.002], [0.015, 0.001], [-0.001, 0.0], [0.5, 0.5]])
    vel = np.array([[1.0, 0.0], [3.0, 2.0], [5.0, 5.0], [100.0, 100.0], [100.0, 100.0]])
    f = render.piv_grid(pos, vel, 0.01, (0.0, 0.0), (1, 2))
    assert f.count.tolist() == [[2, 1]]
    assert f.u.tolist() == [[2.0, 5.0]] and f.v.tolist() == [[1.0, 5.0]]


def test_piv_default_window_is_15_of_512_of_field_of_view():
    """The default window is 15/512 of the field of view's longer side."""
    assert render.default_window(((0, 0), (0.1, 0.15))) == pytest.approx(0.15 * 15 / 512)


def test_piv_field_written_as_csv_and_npz(tmp_path):
    """The gridded field is written as plain csv (NaN where empty) and as npz."""
    snap = make_snapshot(vel=(0.2, 0.0))
    f = render.piv_from_snapshot(snap, DOMAIN, 0.01)
    csv_path = render.write_piv_field(f, tmp_path / "piv.csv", t=0.1)
    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert data.dtype.names == ("x", "y", "u", "v", "count")
    assert len(data) == f.count.size
    assert np.array_equal(np.isnan(data["u"]), data["count"] == 0)
    assert np.allclose(data["u"][data["count"] > 0], 0.2)
    z = np.load(render.write_piv_field(f, tmp_path / "piv.npz", t=0.1))
    assert np.array_equal(z["count"], f.count) and float(z["t"]) == 0.1


# ----------------------------------------------------------------------------- videos

def _distinct_frames(n, size=(64, 48)):
    """n frames that differ from each other (a bright bar moving right)."""
    frames = []
    for k in range(n):
        f = np.zeros((size[1], size[0], 3), np.uint8)
        f[:, 4 * k:4 * k + 4] = (255, 200, 0)
        frames.append(f)
    return frames


def test_gif_has_n_frames(tmp_path):
    """A GIF written from N frames has N frames at the asked frame time."""
    out = render.write_video(_distinct_frames(7), tmp_path / "a.gif", fps=10)
    with Image.open(out) as im:
        assert im.n_frames == 7
        assert im.info["duration"] == 100


def test_mp4_has_n_frames_or_warns_and_falls_back(tmp_path):
    """With ffmpeg an MP4 of N frames opens with N frames; without, the fallback warns and writes a GIF."""
    frames = _distinct_frames(9, size=(63, 47))  # odd size: the writer pads to even
    if render.mp4_available():
        import imageio.v2 as iio

        out = render.write_video(frames, tmp_path / "a.mp4", fps=12)
        assert out.suffix == ".mp4"
        reader = iio.get_reader(out)
        try:
            assert sum(1 for _ in reader) == 9
            assert reader.get_meta_data()["fps"] == pytest.approx(12)
        finally:
            reader.close()
    else:
        with pytest.warns(render.VideoFallbackWarning):
            out = render.write_video(frames, tmp_path / "a.mp4", fps=12)
        assert out.suffix == ".gif" and Image.open(out).n_frames == 9


def test_mp4_unavailable_warns_and_writes_gif(tmp_path, monkeypatch):
    """When MP4 cannot be written, a VideoFallbackWarning says why and a GIF is written instead."""
    monkeypatch.setattr(video_mod, "mp4_unavailable_reason", lambda: "imageio-ffmpeg is not installed")
    with pytest.warns(render.VideoFallbackWarning, match="imageio-ffmpeg is not installed"):
        out = render.write_video(_distinct_frames(5), tmp_path / "b.mp4", fps=5)
    assert out == tmp_path / "b.gif" and not (tmp_path / "b.mp4").exists()
    with Image.open(out) as im:
        assert im.n_frames == 5


def test_video_from_png_files(tmp_path):
    """Videos can be made from frame PNG files."""
    paths = []
    for k, f in enumerate(_distinct_frames(4)):
        paths.append(render.frame_path(tmp_path, k))
        Image.fromarray(f).save(paths[-1])
    with Image.open(render.write_video(paths, tmp_path / "c.gif")) as im:
        assert im.n_frames == 4 and im.size == (64, 48)


# ----------------------------------------------------------------------------- plots

def test_levels_plot_from_series_csv_with_overlays(tmp_path):
    """A levels plot is drawn from series.csv with another run's series and experimental points overlaid."""
    run = make_run(tmp_path / "run", n_snap=2)
    other = make_run(tmp_path / "other", n_snap=2)
    exp = tmp_path / "exp.csv"
    exp.write_text("# measured\nt,level\n0.0,0.0\n0.05,0.03\n0.1,0.045\n")
    series = render.read_series(run / "series.csv")
    assert set(series) >= {"t", "column_length", "tank_level"} and len(series["t"]) == 10
    overlays = [render.load_overlay(str(other / "series.csv")), render.load_overlay(f"experiment={exp}")]
    assert overlays[0].series is not None and overlays[0].label == "other"
    assert overlays[1].label == "experiment" and overlays[1].t.tolist() == [0.0, 0.05, 0.1]
    out = render.plot_levels(series, tmp_path / "plots" / "levels.png", overlays=overlays)
    with Image.open(out) as im:
        assert im.size[0] > 300 and im.size[1] > 200
        colours = np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)
    assert len(colours) > 3, "the plot should hold lines, not a blank canvas"


def test_levels_plot_refuses_series_without_level_columns(tmp_path):
    """A series without column_length / tank_level gives a clear error, not an empty plot."""
    with pytest.raises(ValueError, match="column_length"):
        render.plot_levels({"t": np.arange(3.0), "dt": np.ones(3)}, tmp_path / "x.png")


def test_xy_csv_skips_comments_and_header(tmp_path):
    """Experimental csv files may hold '#' comments, a header, blank lines and spaces."""
    f = tmp_path / "exp.csv"
    f.write_text("# source\n# more\ntau,H\n0.56,0.94\n\n0.77 , 0.89  # note\n")
    t, v = read_xy_csv(f)
    assert t.tolist() == [0.56, 0.77] and v.tolist() == [0.94, 0.89]


# ----------------------------------------------------------------------------- contact sheet

def test_contact_sheet_has_one_panel_per_time_and_expected_size(tmp_path):
    """A contact sheet has one panel per snapshot in a grid of the expected size, each with its own label."""
    snaps = [make_snapshot(t=t, vel=(t, 0)) for t in (0.01, 0.05, 0.1, 0.2, 0.3, 0.5)]
    lay = render.render_contact_sheet(snaps, tmp_path / "sheet.png", l0=L0, domain=DOMAIN, what="velocity",
                                      options=render.FrameOptions(size=(150, 130)), ncols=3)
    assert len(lay.panels) == 6
    with Image.open(tmp_path / "sheet.png") as im:
        assert im.size == lay.size
        assert lay.size[1] == 2 * 130 and lay.size[0] > 3 * 150
        img = np.asarray(im.convert("RGB"))
    for (c0, r0, c1, r1) in lay.panels:
        assert c1 - c0 == 150 and r1 - r0 == 130
        assert np.any(np.all(img[r0:r1, c0:c1] == (128, 128, 128), axis=2)), "each panel shows walls"
    labels = [img[r0:r0 + 10, c0:c1] for (c0, r0, c1, r1) in lay.panels]
    assert not np.array_equal(labels[0], labels[1]), "panels carry their own time labels"


# ----------------------------------------------------------------------------- snapshot selection

def test_every_and_nearest_select_expected_snapshots():
    """--every and nearest-time selection pick the expected snapshots."""
    times = np.arange(11) * 0.01
    assert every_indices(times, 0.03) == [0, 3, 6, 9]
    assert nearest_indices(times, [0.021, 0.5, -1]) == [2, 10, 0]


# ----------------------------------------------------------------------------- command line

def test_command_writes_frames_video_sheet_and_plots(tmp_path, capsys):
    """tmps render writes numbered frames, an index, PIV files, a GIF, a sheet and plots, and says which snapshot each sheet time used."""
    run = make_run(tmp_path / "run", n_snap=4)
    rc = render.render_command(parse([run, "--what", "both", "--video", "gif", "--sheet", "--times", "0.01,0.1",
                                      "--plot", "--size", "160x120", "--fps", "5"]))
    assert rc == 0
    frames = run / "frames"
    assert sorted(p.name for p in frames.glob("pressure_*.png")) == [f"pressure_{k:06d}.png" for k in range(4)]
    assert len(list(frames.glob("velocity_*.png"))) == 4 and len(list(frames.glob("piv_*.csv"))) == 4
    with Image.open(frames / "pressure_000000.png") as im:
        assert im.size == (160, 120)
    index = np.genfromtxt(frames / "index.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert np.allclose(index["t"], [0.0, 0.05, 0.1, 0.15]) and index["snapshot"][3] == "snap_000003.npz"
    with Image.open(run / "anim_pressure.gif") as im:
        assert im.n_frames == 4
    assert (run / "plots" / "levels.png").is_file() and (run / "plots" / "series.png").is_file()
    with Image.open(run / "plots" / "sheet_pressure.png") as im:
        assert im.size[1] == 120
    err = capsys.readouterr().err
    assert "t = 0.01 s -> snap_000000.npz at t = 0.0000 s" in err


def test_command_every_selects_frames_and_removes_stale_ones(tmp_path):
    """--every renders fewer frames and removes frames left from an earlier, longer render in RUN_DIR/frames."""
    run = make_run(tmp_path / "run", n_snap=4)
    assert render.render_command(parse([run, "--size", "120x100"])) == 0
    assert len(list((run / "frames").glob("pressure_*.png"))) == 4
    assert render.render_command(parse([run, "--every", "0.1", "--size", "120x100"])) == 0
    assert sorted(p.name for p in (run / "frames").glob("pressure_*.png")) == ["pressure_000000.png",
                                                                               "pressure_000001.png"]


def test_command_refuses_to_overwrite_files_outside_run_dir(tmp_path, capsys):
    """Existing files outside the run directory are not overwritten unless --overwrite is given."""
    run = make_run(tmp_path / "run", n_snap=2)
    other = tmp_path / "other_run" / "frames"
    other.mkdir(parents=True)
    precious = other / "pressure_000000.png"
    precious.write_bytes(b"user data")
    rc = render.render_command(parse([run, "--out", other, "--size", "120x100"]))
    assert rc == 1 and precious.read_bytes() == b"user data"
    assert "refusing to overwrite" in capsys.readouterr().err
    assert render.render_command(parse([run, "--out", other, "--size", "120x100", "--overwrite"])) == 0
    assert precious.read_bytes() != b"user data"


def test_command_mp4_fallback_is_reported(tmp_path, capsys, monkeypatch):
    """tmps render --video mp4 without ffmpeg says so on stderr and writes the GIF."""
    run = make_run(tmp_path / "run", n_snap=3)
    monkeypatch.setattr(video_mod, "mp4_unavailable_reason", lambda: "no ffmpeg here")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = render.render_command(parse([run, "--video", "mp4", "--size", "120x100"]))
    assert rc == 0 and (run / "anim.gif").is_file() and not (run / "anim.mp4").exists()
    assert "no ffmpeg here" in capsys.readouterr().err


def test_command_reports_missing_run_dir(tmp_path, capsys):
    """A missing run directory gives exit status 1 and a message."""
    assert render.render_command(parse([tmp_path / "nope"])) == 1
    assert "not found" in capsys.readouterr().err


def _lattice_flow(u_of_xy, n=60, h=1e-3):
    g = (np.arange(n) + 0.5) * h
    x, y = np.meshgrid(g, g)
    pos = np.stack([x.ravel(), y.ravel()], axis=1)
    return pos, u_of_xy(pos)


def test_vorticity_of_a_solid_body_rotation_is_twice_its_rate_everywhere_inside():
    from tmps.render.piv import piv_grid, vorticity

    omega = 3.0  # 1/s
    c = np.array([0.03, 0.03])
    pos, vel = _lattice_flow(lambda p: omega * np.stack([-(p[:, 1] - c[1]), p[:, 0] - c[0]], axis=1))
    f = piv_grid(pos, vel, 0.004, (0.0, 0.0), (15, 15))
    w = vorticity(f)
    assert np.isfinite(w).all()
    np.testing.assert_allclose(w, 2 * omega, rtol=1e-9)  # exact for a linear field, edges included


def test_vorticity_of_a_uniform_flow_is_zero_and_empty_windows_stay_nan():
    from tmps.render.piv import piv_grid, vorticity

    pos, vel = _lattice_flow(lambda p: np.tile([0.2, -0.1], (len(p), 1)))
    f = piv_grid(pos, vel, 0.004, (0.0, 0.0), (20, 20))  # the grid reaches beyond the particles
    w = vorticity(f)
    assert np.nanmax(np.abs(w)) < 1e-9
    assert np.isnan(w[~f.valid]).all() and np.isfinite(w[f.valid]).all()


def test_a_vorticity_frame_uses_a_range_centred_on_zero():
    from tmps.render.frame import FrameRenderer

    omega = 3.0
    c = np.array([0.03, 0.03])
    pos, vel = _lattice_flow(lambda p: omega * np.stack([-(p[:, 1] - c[1]), p[:, 0] - c[0]], axis=1))
    snap = {"pos": pos, "vel": vel, "p": np.zeros(len(pos)), "kind": np.full(len(pos), FLUID, np.int8), "t": 0.1}
    r = FrameRenderer(((0.0, 0.0), (0.06, 0.06)), 1e-3, "vorticity")
    lo, hi = r.value_range(snap)
    assert lo == -hi and hi >= 2 * omega  # a round number at or above the frame's |omega|
    img = r.render(snap)
    assert img.shape[2] == 3 and img.std() > 10


def _disordered_block(l0=1e-3, sigma=0.15, seed=3):
    from tmps import geometry as geo

    pts = geo.lattice_points("staggered", l0, (0.0, 0.0), (0.05, 0.03))
    rng = np.random.default_rng(seed)
    pts = pts + rng.normal(0.0, sigma * l0, pts.shape)
    return {"pos": pts, "vel": np.zeros_like(pts), "p": np.full(len(pts), 50.0),
            "kind": np.full(len(pts), FLUID, np.int8), "t": 0.0}


def _background_inside(img, renderer, lo, hi):
    g = np.linspace(0.0, 1.0, 300)
    X, Y = np.meshgrid(lo[0] + g * (hi[0] - lo[0]), lo[1] + g * (hi[1] - lo[1]))
    c, r = renderer.layout.view.to_pixel(np.stack([X.ravel(), Y.ravel()], axis=1))
    px = np.unique(np.stack([np.floor(r).astype(int), np.floor(c).astype(int)], axis=1), axis=0)
    return float((img[px[:, 0], px[:, 1]] == 255).all(axis=1).mean())


def test_coverage_aware_discs_leave_under_one_percent_background_in_a_disordered_fluid():
    """A lattice jittered by 0.15 l0 (like a flow that has lost its lattice), discs about 3 px
    across: true-size discs leave gaps, coverage-aware ones under 1 % (measured 0.0-0.1 %
    on the pipe run)."""
    from tmps.render.frame import FrameOptions, FrameRenderer

    snap = _disordered_block()
    dom = ((-0.005, -0.005), (0.055, 0.035))
    frac = {}
    for cover in (False, True):
        r = FrameRenderer(dom, 1e-3, "pressure", FrameOptions(size=(240, 180), cover=cover))
        frac[cover] = _background_inside(r.render(snap), r, (0.002, 0.002), (0.048, 0.028))
    assert frac[True] < 0.01
    assert frac[False] > 5 * max(frac[True], 0.002)  # the gaps were there to close


def test_coverage_aware_discs_keep_the_free_surface_within_a_quarter_particle():
    """The painted top edge of a flat surface moves out by at most 0.25 l0 (the radius grows
    from 0.5 l0 to 0.7 l0 where a particle has neighbours at l0)."""
    from tmps.render.frame import FrameOptions, FrameRenderer, cover_radii

    snap = _disordered_block(sigma=0.0)
    top = snap["pos"][:, 1].max()
    radii = cover_radii(snap["pos"], 1e-3)
    x = snap["pos"][:, 0]
    surface = (snap["pos"][:, 1] > top - 0.1e-3) & (x > 0.003) & (x < 0.047)  # corners round off by 0.4 l0
    assert np.all(radii[surface] <= 0.75e-3 + 1e-12)  # 0.5 l0 + 0.25 l0
    r = FrameRenderer(((-0.005, -0.005), (0.055, 0.035)), 1e-3, "pressure", FrameOptions(size=(600, 420)))
    img = r.render(snap)
    c, rows = r.layout.view.to_pixel(np.array([[0.025, top + 0.75e-3 + 0.5e-3]]))
    assert (img[int(rows[0]), int(c[0])] == 255).all()  # above the surface + 0.75 l0 (+ a pixel): background


# ----------------------------------------------------------------------------- smooth view, time means, streamlines

def _pixel_centres(renderer):
    """(x, y) in m of the pixel centres of a renderer's particle area (its clip rectangle)."""
    v = renderer.layout.view
    c0, r0, c1, r1 = v.clip
    rows, cols = np.mgrid[r0:r1, c0:c1]
    return v.xmin + (cols + 0.5 - v.ox) / v.scale, v.ymax - (rows + 0.5 - v.oy) / v.scale


def test_smooth_view_reproduces_a_linear_field_inside_the_fluid_and_is_masked_outside():
    """Shepard interpolation is a weighted mean of the values within the support R: exact for a
    constant, and for f = a + g.x off by |g . (mean position - x)| <= |g| R everywhere (the
    surface included).  Deep inside a regular lattice the weighted mean position is close to x:
    measured 0.008 |g| l0, asserted 0.05 |g| l0.  The mask is the discs' outline: every pixel
    within the true radius l0 / 2 of a particle shows fluid, none farther than the largest
    disc (0.9 l0) plus half a pixel diagonal."""
    from scipy.spatial import cKDTree
    from tmps.render import smooth
    from tmps.render.frame import FrameOptions, FrameRenderer

    snap = make_snapshot(nx=40, ny=30, walls=False)
    pos = snap["pos"]
    grad = np.array([1500.0, -2500.0])  # Pa/m
    for a, g in ((42.0, np.zeros(2)), (20.0, grad)):
        snap = {**snap, "pos": pos.copy(), "p": a + pos @ g}  # a new pos array: the pixel cache is keyed by it
        r = FrameRenderer(((-0.01, -0.01), (0.09, 0.07)), L0, "pressure",
                          FrameOptions(field="smooth", size=(640, 480)))
        x, y = _pixel_centres(r)
        value, mask = r.smooth_image([snap])
        err = np.abs(value - (a + g[0] * x + g[1] * y))[mask]
        if not g.any():
            assert err.max() < 42.0 * 1e-6  # exact (float32 storage)
            continue
        R = smooth.SUPPORT_L0 * L0
        assert err.max() <= np.hypot(*g) * R
        lo, hi = pos.min(axis=0) + R, pos.max(axis=0) - R
        deep = mask & (x > lo[0]) & (x < hi[0]) & (y > lo[1]) & (y < hi[1])
        assert deep.sum() > 1000
        assert np.abs(value - (a + g[0] * x + g[1] * y))[deep].max() < 0.05 * np.hypot(*g) * L0
    d, _ = cKDTree(pos).query(np.stack([x.ravel(), y.ravel()], axis=1))
    d = d.reshape(x.shape)
    half_diag = 0.5 * np.sqrt(2) / r.layout.view.scale
    assert mask[d <= 0.5 * L0].all()
    assert not mask[d > 0.9 * L0 + half_diag].any()


def test_smooth_frame_of_ten_thousand_particles_takes_well_under_a_second():
    """426 x 600 px, 10k fluid particles 3 px apart: measured 0.1 s on the 2-core machine."""
    from tmps.render.frame import FrameOptions, FrameRenderer

    snap = make_snapshot(nx=100, ny=100, walls=False)
    for what in ("pressure", "velocity"):
        r = FrameRenderer(((-0.01, -0.01), (0.21, 0.21)), L0, what, FrameOptions(field="smooth", size=(426, 600)))
        t0 = time.perf_counter()
        img = r.render(snap)
        assert time.perf_counter() - t0 < 1.0
        assert img.shape == (600, 426, 3)


def test_a_time_mean_over_identical_snapshots_equals_one_snapshot():
    from tmps.render.frame import FrameOptions, FrameRenderer

    snap = make_snapshot(vel=(0.1, -0.05))
    snap["vel"][:, 0] += snap["pos"][:, 1] * 5.0  # a shear, so the field is not uniform
    copies = [{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in snap.items()} for _ in range(3)]
    for what in ("pressure", "velocity", "vorticity"):
        opts = FrameOptions(field="smooth", size=(320, 240), speed_range=(0.0, 0.5), vorticity_range=10.0)
        one = FrameRenderer(DOMAIN, L0, what, opts).smooth_image([snap])
        mean = FrameRenderer(DOMAIN, L0, what, opts).smooth_image(copies)
        np.testing.assert_array_equal(mean[1], one[1])
        np.testing.assert_allclose(mean[0][one[1]], one[0][one[1]], rtol=1e-6, atol=1e-9)


def test_a_time_mean_of_two_uniform_pressures_is_their_average_and_is_labelled():
    from tmps.render.frame import FrameOptions, FrameRenderer

    a, b = make_snapshot(t=0.3), make_snapshot(t=0.5)
    a["p"][:], b["p"][:] = 20.0, 60.0
    r = FrameRenderer(DOMAIN, L0, "pressure", FrameOptions(field="smooth", size=(320, 240), average_s=0.2))
    value, mask = r.smooth_image([a, b])
    assert mask.sum() > 1000
    np.testing.assert_allclose(value[mask], 40.0, rtol=1e-6)
    assert r.mean_label([a, b]) == "mean over 0.300\u20130.500 s, 2 snapshots"
    img = r.render(a, over=[a, b])
    top = img[r.layout.mean_label_xy[1] - 3:r.layout.mean_label_xy[1] + 3, r.layout.mean_label_xy[0]:]
    assert (top < 100).any()  # the second label row is drawn


def test_a_centred_window_holds_the_snapshots_within_half_of_it():
    from tmps.render.smooth import centred_window

    times = np.arange(11) * 0.05  # s
    assert centred_window(times, 0.25, 0.2) == [3, 4, 5, 6, 7]
    assert centred_window(times, 0.0, 0.2) == [0, 1, 2]  # shorter at the run's start
    assert centred_window(times, 0.25, 0.01) == [5]  # narrower than the snapshot spacing: the frame alone


def test_streamlines_of_a_solid_body_rotation_keep_their_radius():
    """The PIV field of a rotation on a lattice centred in its windows is linear, and bilinear
    interpolation reproduces it exactly, so only the integrator errs: matplotlib's RK12 keeps
    each step's error below 0.003 of the grid (0.003 x 16 windows = 0.05 window here).
    Asserted: every line's radius varies by under 0.1 window (measured 0.02)."""
    from tmps.render.piv import piv_grid, streamlines

    window, n, omega = 0.006, 17, 3.0  # m, windows, 1/s
    l0 = window / 3
    origin = (-0.5 * n * window, -0.5 * n * window)
    g = origin[0] + (np.arange(3 * n) + 0.5) * l0
    x, y = np.meshgrid(g, g)
    pos = np.stack([x.ravel(), y.ravel()], axis=1)
    vel = omega * np.stack([-pos[:, 1], pos[:, 0]], axis=1)
    lines = streamlines(piv_grid(pos, vel, window, origin, (n, n)))
    assert len(lines) > 10
    for line in lines:
        radius = np.hypot(line[:, 0], line[:, 1])
        assert np.ptp(radius) < 0.1 * window
    assert max(np.ptp(np.arctan2(ln[:, 1], ln[:, 0])) for ln in lines) > 3.0  # they do go round


def test_streamlines_of_a_uniform_flow_are_straight_lines_along_it():
    from tmps.render.piv import piv_grid, streamlines

    u = np.array([0.3, 0.1])  # m/s
    pos, _ = _lattice_flow(lambda p: p)
    f = piv_grid(pos, np.tile(u, (len(pos), 1)), 0.004, (0.0, 0.0), (18, 18))  # the outer windows empty
    lines = streamlines(f)
    assert lines
    along = u / np.hypot(*u)
    across = np.array([-along[1], along[0]])
    for line in lines:
        assert np.ptp((line - line[0]) @ across) < 1e-9
        assert np.all(np.diff(line @ along) >= 0) and np.ptp(line @ along) > 0.004  # in the flow's direction
        inside = (line >= 0.0) & (line <= 0.004 * 15)  # never into the empty windows beyond the particles
        assert inside.all()


def test_streamlines_are_drawn_only_on_velocity_and_vorticity_frames():
    from tmps.render.frame import FrameOptions, FrameRenderer

    snap = make_snapshot(vel=(0.1, 0.0))
    for what, drawn in (("velocity", True), ("vorticity", True), ("pressure", False)):
        base = FrameOptions(size=(320, 240), speed_range=(0.0, 0.5), arrows="particles").without("arrows")
        plain = FrameRenderer(DOMAIN, L0, what, base).render(snap)
        lined = FrameRenderer(DOMAIN, L0, what, replace_opts(base, streamlines=True)).render(snap)
        assert (plain != lined).any() == drawn, what


def replace_opts(options, **changes):
    from dataclasses import replace

    return replace(options, **changes)


def test_default_frame_size_gives_a_particle_three_pixels_up_to_a_cap():
    from tmps.render.frame import MAX_DEFAULT_HEIGHT, MIN_PARTICLE_PX, FrameOptions, FrameRenderer

    dom = ((-0.0093, -0.0091), (0.1094, 0.185))  # the pipe run's field of view, m
    coarse = FrameRenderer(dom, 1.38e-3, "pressure")  # the default run: 3.8 px at the smallest height
    assert coarse.layout.size[1] == 600
    paper = FrameRenderer(dom, 0.69e-3, "velocity")
    assert paper.layout.view.scale * 0.69e-3 >= MIN_PARTICLE_PX - 1e-9
    assert 600 < paper.layout.size[1] < MAX_DEFAULT_HEIGHT
    assert FrameRenderer(dom, 0.1e-3, "pressure").layout.size[1] == MAX_DEFAULT_HEIGHT
    print_ = FrameRenderer(dom, 1.38e-3, "pressure", FrameOptions(scale=2.0))
    assert print_.layout.size[1] == 1200 and print_.layout.font_px == 2 * coarse.layout.font_px
    assert FrameRenderer(dom, 1.38e-3, "pressure", FrameOptions(size=(400, 300), scale=1.5)).layout.size == (600, 450)


@pytest.mark.parametrize("args,needle", [
    (["--average", "-1"], "argument --average: expected a positive number, got '-1'"),
    (["--field", "foo"], "argument --field: invalid choice: 'foo'"),
    (["--average", "0.1"], "--average 0.1 needs --field smooth"),
    (["--scale", "0"], "argument --scale: expected a positive number"),
    (["--scale", "100"], "px on a side; choose a smaller --scale or --size"),
])
def test_bad_smooth_and_average_options_get_one_line_and_a_non_zero_exit(tmp_path, args, needle):
    import os
    import subprocess
    import sys

    run = make_run(tmp_path / "run", n_snap=2)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    r = subprocess.run([sys.executable, "-m", "tmps.cli", "render", str(run), *args], capture_output=True,
                       text=True, timeout=120, env=env)
    assert r.returncode != 0
    assert needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (run / "frames").exists()


def test_command_writes_smooth_mean_frames_with_streamlines(tmp_path):
    run = make_run(tmp_path / "run", n_snap=2)
    assert render.render_command(parse([run, "--what", "all", "--field", "smooth", "--average", "0.1",
                                        "--streamlines", "--size", "320x240"])) == 0
    for w in ("pressure", "velocity", "vorticity"):
        frames = sorted((run / "frames").glob(f"{w}_*.png"))
        assert len(frames) == 2 and Image.open(frames[0]).size == (320, 240)


def test_vorticity_sheet_panels_share_the_colour_bar_range(tmp_path):
    """A slow rotation beside one ten times faster: one range (the faster's) for both panels
    and the bar, so the slow panel is paler (each panel once took its own range)."""
    from tmps.render.sheet import render_contact_sheet

    c = np.array([0.03, 0.03])
    snaps = []
    for omega in (30.0, 3.0):  # 1/s
        pos, vel = _lattice_flow(lambda p: omega * np.stack([-(p[:, 1] - c[1]), p[:, 0] - c[0]], axis=1))
        snaps.append({"pos": pos, "vel": vel, "p": np.zeros(len(pos)), "kind": np.full(len(pos), FLUID, np.int8),
                      "t": 0.1})
    out = tmp_path / "sheet.png"
    lay = render_contact_sheet(snaps, out, l0=1e-3, domain=((0.0, 0.0), (0.06, 0.06)), what="vorticity")
    img = np.asarray(Image.open(out)).astype(int)
    depth = []
    for c0, r0, c1, r1 in lay.panels:
        centre = img[(r0 + r1) // 2, (c0 + c1) // 2]
        depth.append(np.abs(255 - centre).sum())  # distance from white, the colour of 0
    assert depth[0] > 3 * depth[1]


def test_frames_take_the_scenes_own_pressure_range_unless_one_is_given():
    """A scene may name its frames' pressure range (manifest info.p_range_pa): the droplet names
    0 to 2 sigma/R rounded up to 5 Pa (30 Pa for water at R = 5 mm, whose Laplace pressure is
    14.55 Pa, against the default 0-100 Pa that drew it in one shade); scenes that name none get
    0-100 Pa; --p-range still overrides both."""
    from tmps.render.command import DEFAULT_P_RANGE, frame_options, scene_p_range
    from tmps.scene import load_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "droplet.py", overrides={})
    assert scene.info["p_range_pa"] == [0.0, 30.0]
    assert scene_p_range({"info": scene.info}) == (0.0, 30.0)
    assert scene_p_range({"info": {"semi_axes": [1, 1]}}) == DEFAULT_P_RANGE == (0.0, 100.0)
    args = parse(["RUN"])
    assert args.p_range is None and frame_options(args).p_range == DEFAULT_P_RANGE
    args = parse(["RUN", "--p-range=-10,50"])
    assert frame_options(args).p_range == (-10.0, 50.0)
