"""The live classroom view (``--gui``): its keys as a function of the key presses, its refusals,
a run stopped from it resuming bit for bit, and its saved view matching ``tmps render``'s frame
of the same snapshot (walls within 2 px, median fluid colour difference <= 12/255): in-process
with a scripted window, and under a virtual display (Xvfb) with real key presses."""

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tmps import cli
from tmps.outputs.snapshots import STATE_ARRAYS, list_snapshots, load_snapshot
from tmps.render import live
from tmps.render.compare import particle_area, picture_difference
from tmps.render.controls import Actions, Controls, handle, status_line
from tmps.render.xvfb import VirtualDisplay, missing_reason

SCENES = Path(__file__).resolve().parents[1] / "scenes"
HYDRO = str(SCENES / "hydrostatic.py")
# 500 fluid particles, 44 steps to 0.03 s: snapshots and checkpoints every 0.01 s
SMALL = ["--l0", "4e-3", "--t-end", "0.03", "--snapshot-every", "0.01", "--checkpoint-every", "0.01", "--quiet",
         "--no-render"]
SIZE = (480, 400)


# ----------------------------------------------------------------------------- keys, without a display

def test_space_pauses_and_resumes():
    s, a = handle(Controls(), [" "])
    assert s.paused and a == Actions()
    s, a = handle(s, [" "])
    assert not s.paused and a == Actions()


def test_the_step_key_runs_one_view_only_while_paused():
    s, _ = handle(Controls(), ["n"])
    assert not s.stepping  # running: nothing to step
    s, _ = handle(Controls(paused=True), ["Right"])
    assert s.paused and s.stepping
    s, _ = handle(s, [" "])  # resuming ends a step
    assert not s.paused and not s.stepping


def test_field_keys_switch_the_field_and_tab_cycles():
    s, a = handle(Controls(), ["v"])
    assert s.field == "velocity" and a.redraw
    s, a = handle(s, ["v"])
    assert s.field == "velocity" and not a.redraw  # the same field: nothing to redraw
    assert handle(Controls(), ["w"])[0].field == "vorticity"
    assert handle(Controls(), ["3", "1"])[0].field == "pressure"
    assert [handle(Controls(field=f), ["Tab"])[0].field for f in ("pressure", "velocity", "vorticity")] == \
        ["velocity", "vorticity", "pressure"]


def test_the_save_key_counts_each_press():
    assert handle(Controls(), ["s", "x", "s"])[1].saves == 2


def test_escape_or_closing_the_window_stops_and_nothing_after_it_applies():
    for key in ("Escape", "WMClose"):
        s, a = handle(Controls(), ["s", key, " ", "v"])
        assert a.stop == key and a.saves == 1 and not s.paused and s.field == "pressure"


def test_unknown_keys_change_nothing():
    assert handle(Controls(), ["q", "Shift_L", "a"]) == (Controls(), Actions())


def test_the_status_line_says_paused_and_shows_the_keys():
    line = status_line(Controls(paused=True, field="vorticity"), 0.25)
    assert "vorticity PAUSED t = 0.250 s" in line and "space" in line and "Esc" in line


# ----------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("text", ["800", "800x", "axb", "10x10", "800x600x2", "99999x600"])
def test_a_bad_gui_size_is_refused_in_one_line_before_any_kernel_compiles(text, tmp_path, capsys, monkeypatch):
    import tmps.runner

    monkeypatch.setattr(tmps.runner, "Runner", None)
    rc = cli.main(["run", HYDRO, "--out", str(tmp_path / "r"), "--gui", "--gui-size", text, *SMALL])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert [ln for ln in err.splitlines() if ln.strip()] == [ln for ln in err.splitlines() if "--gui-size" in ln]
    assert not (tmp_path / "r" / "series.csv").exists()


def test_gui_size_without_gui_is_refused(tmp_path, capsys):
    assert cli.main(["run", HYDRO, "--out", str(tmp_path / "r"), "--gui-size", "600x400", *SMALL]) == 2
    assert "give --gui too" in capsys.readouterr().err


def test_gui_parses_a_field_and_bare_gui_is_pressure():
    import argparse

    sub = argparse.ArgumentParser().add_subparsers(dest="command")
    cli._add_run(sub)
    parser = sub.choices["run"]
    assert parser.parse_args(["s.py", "--gui"]).gui == "pressure"
    assert parser.parse_args(["s.py", "--gui", "vorticity"]).gui == "vorticity"
    assert parser.parse_args(["s.py"]).gui is None


def test_saved_views_are_numbered_after_those_there_and_never_overwritten(tmp_path):
    first = live.next_view_path(tmp_path, "vorticity", 0.25)
    assert first.name == "view_001_vorticity_t0.250000s.png" and live.saved_view(first) == ("vorticity", 0.25)
    first.parent.mkdir()
    first.write_bytes(b"x")
    (first.parent / "view_007_pressure_t0.100000s.png").write_bytes(b"x")
    assert live.next_view_path(tmp_path, "pressure", 0.1).name == "view_008_pressure_t0.100000s.png"


# ----------------------------------------------------------------------------- a scripted window

class ScriptedWindow:
    """Stands in for ``live.TaichiWindow``: after its n-th view is drawn, its next poll
    returns the keys ``script[n]`` (once)."""

    script: dict = {}
    opened: list = []

    def __init__(self, title, size):
        self.size, self.views, self.closed, self.lines = size, 0, False, []
        self.todo = dict(self.script)
        ScriptedWindow.opened.append(self)

    def set_view(self, rgb):
        assert rgb.shape == (self.size[1], self.size[0], 3) and rgb.dtype == np.uint8
        self.views += 1

    def keys(self):
        return list(self.todo.pop(self.views, []))

    def show(self, line):
        self.lines.append(line)

    def close(self):
        self.closed = True


@pytest.fixture
def scripted(monkeypatch):
    """Runs whose live view is a ScriptedWindow (a display is pretended; none is opened)."""
    monkeypatch.setenv("DISPLAY", ":scripted")
    monkeypatch.setattr(live, "TaichiWindow", ScriptedWindow)
    monkeypatch.setattr(live, "BUDGET", 1e9)  # every snapshot drawn, however slow this machine
    ScriptedWindow.opened = []
    return ScriptedWindow


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run without the live view."""
    out = tmp_path_factory.mktemp("live") / "reference"
    assert cli.main(["run", HYDRO, "--out", str(out), *SMALL]) == 0
    return out


def rendered_frame(run: Path, t: float, what: str, size) -> np.ndarray:
    """``tmps render``'s frame of the snapshot at ``t`` (s), at ``size``."""
    import imageio.v3 as iio

    sub = run / f"render_{what}_{t:.6f}"
    assert cli.main(["render", str(run), "--what", what, "--times", repr(t), "--size", f"{size[0]}x{size[1]}",
                     "--out", str(sub), "--piv-format", "none"]) == 0
    return iio.imread(sub / f"{what}_000000.png")[..., :3]


def assert_same_picture(view: np.ndarray, frame: np.ndarray, area) -> None:
    """The live view's match with the frames: walls within 2 px, median fluid colour difference at most 12/255."""
    wall_px, fluid_diff = picture_difference(view, frame, area)
    assert wall_px <= 2 and fluid_diff <= 12, (wall_px, fluid_diff)


@pytest.mark.slow
def test_a_run_stopped_from_the_live_view_is_interrupted_and_resumes_bit_for_bit(scripted, reference, tmp_path):
    out = tmp_path / "cut"
    scripted.script = {2: ["WMClose"]}  # the window closed at the view of t = 0.01 s
    assert cli.main(["run", HYDRO, "--out", str(out), "--gui", *SMALL]) == 1
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and "stopped from the live view (its window closed)" in man["reason"]
    assert 0 < man["t"] < 0.03 and (out / "checkpoint" / "state.npz").exists()
    assert scripted.opened[0].closed
    assert cli.main(["run", HYDRO, "--resume", str(out), "--quiet", "--no-render"]) == 0
    ref, got = list_snapshots(reference), list_snapshots(out)
    assert [p.name for p in got] == [p.name for p in ref]
    for a, b in zip(ref, got):
        za, zb = load_snapshot(a), load_snapshot(b)
        for k in STATE_ARRAYS:
            assert np.array_equal(za[k], zb[k]), (b.name, k)
    assert (out / "series.csv").read_text() == (reference / "series.csv").read_text()


@pytest.mark.slow
def test_the_saved_view_is_tmps_renders_frame_of_its_snapshot(scripted, tmp_path):
    out = tmp_path / "run"
    # views at t = 0, 0.01, 0.02 s (then vorticity, redrawn), 0.03 s: save at 0.01 s, switch at 0.02 s,
    # save at 0.03 s
    scripted.script = {2: ["s"], 3: ["w"], 5: ["s"]}
    size = f"{SIZE[0]}x{SIZE[1]}"
    assert cli.main(["run", HYDRO, "--out", str(out), "--gui", "--gui-size", size, *SMALL]) == 0
    views = sorted((out / live.VIEWS).glob("view_*.png"))
    assert [v.name[:8] for v in views] == ["view_001", "view_002"]
    snap_times = [float(load_snapshot(p)["t"]) for p in list_snapshots(out)]
    import imageio.v3 as iio

    assert [live.saved_view(v)[0] for v in views] == ["pressure", "vorticity"]
    for view in views:
        what, t = live.saved_view(view)
        assert min(abs(t - s) for s in snap_times) < 1e-6  # a view is a snapshot's
        assert_same_picture(iio.imread(view)[..., :3], rendered_frame(out, t, what, SIZE),
                            particle_area(out, what, SIZE))
    assert any("vorticity running" in ln for ln in scripted.opened[0].lines)


class Scene:
    name, numerics = "s", type("N", (), {"l0": 1e-3})


def bare_view(monkeypatch, tmp_path, keys=(), render_s: float = 0.0):
    """A LiveView whose window returns ``keys`` (one list per poll) and whose render takes
    ``render_s`` seconds and counts its calls (``view.drawn``)."""
    todo = iter(keys)

    class Window(ScriptedWindow):
        def keys(self):
            return next(todo, [])

    view = live.LiveView(Scene, tmp_path, window=Window)
    view.drawn = 0

    def render():
        view.drawn += 1
        time.sleep(render_s)
        return np.zeros((SIZE[1], SIZE[0], 3), np.uint8)

    monkeypatch.setattr(view, "render", render)
    monkeypatch.setattr(view, "frame_setup", lambda snap: (None, 1e-3, type("O", (), {"size": SIZE})))
    return view


def host():
    return {"pos": np.zeros((1, 2))}


def test_a_paused_view_waits_steps_one_view_and_stops_on_a_signal(monkeypatch, tmp_path):
    """The pause loop in isolation: paused, it polls until a step (then runs to the next
    snapshot's view and pauses again) or until the run's stop signals arrive."""
    monkeypatch.setattr(live, "PAUSED_PUMP_S", 0.0)
    monkeypatch.setattr(live, "BUDGET", 1e9)
    view = bare_view(monkeypatch, tmp_path, [[" "], [], ["n"]])
    view.update(0.0, host, snapshot=True)  # first view; the space press pauses; 'n' steps
    assert view.controls.paused and view.controls.stepping
    view.update(0.001, host, snapshot=False)  # stepping: no wait between snapshots
    stop = {"n": 0}

    def interrupted():
        stop["n"] += 1
        return stop["n"] > 3

    view.interrupted = interrupted
    view.update(0.002, host, snapshot=True)  # the next view: paused again, waits until the signal
    assert view.controls.paused and not view.controls.stepping and stop["n"] == 4 and view.drawn == 2


def test_after_a_redraw_the_snapshots_of_its_budget_gap_are_not_drawn_but_the_first_delays_none(
        monkeypatch, tmp_path):
    monkeypatch.setattr(live, "BUDGET", 0.2)  # a redraw of c seconds, then none for 4 c
    view = bare_view(monkeypatch, tmp_path, render_s=0.02)
    view.update(0.0, host, snapshot=True)
    view.update(0.01, host, snapshot=True)  # at once: the first redraw (imports, window) delays nothing
    assert view.drawn == 2
    assert view.next_redraw - time.monotonic() >= 0.05  # at least 4 x 0.02 s minus this line's delay
    view.update(0.02, host, snapshot=True)
    assert view.drawn == 2
    time.sleep(max(0.0, view.next_redraw - time.monotonic()) + 0.01)
    view.update(0.03, host, snapshot=True)
    assert view.drawn == 3
    view.update(0.035, host, snapshot=False)  # no snapshot, no redraw
    assert view.drawn == 3


def test_pausing_shows_the_last_snapshot_though_the_budget_skipped_it(monkeypatch, tmp_path):
    monkeypatch.setattr(live, "BUDGET", 0.2)
    monkeypatch.setattr(live, "PUMP_S", 0.0)  # a poll at every update
    view = bare_view(monkeypatch, tmp_path, [[], [], [], [" "]], render_s=0.02)
    view.interrupted = lambda: True  # the pause loop returns at once
    for t in (0.0, 0.01, 0.02):  # the third is within the second's budget gap: not drawn
        view.update(t, host, snapshot=True)
    assert view.drawn == 2 and view.snapshot["t"] == 0.01 and view.latest["t"] == 0.02
    view.update(0.025, host, snapshot=False)  # the space press
    assert view.controls.paused and view.drawn == 3 and view.snapshot["t"] == 0.02


# ----------------------------------------------------------------------------- a real window, under Xvfb

def xdotool(display: VirtualDisplay, *args: str) -> str:
    return subprocess.run(["xdotool", *args], env=display.env(), capture_output=True, text=True,
                          timeout=30).stdout


def wait_for(check, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = check()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.slow
@pytest.mark.skipif(bool(missing_reason()) or shutil.which("xdotool") is None,
                    reason=missing_reason() or "xdotool is not installed (Debian: apt-get install xdotool)")
def test_under_xvfb_the_keys_pause_step_and_save_closing_stops_and_the_saved_view_is_the_rendered_frame(tmp_path):
    out = tmp_path / "run"
    args = ["--l0", "4e-3", "--t-end", "2", "--snapshot-every", "0.01", "--checkpoint-every", "0.01"]
    with VirtualDisplay((1024, 900)) as display:
        proc = subprocess.Popen([sys.executable, "-m", "tmps.cli", "run", HYDRO, "--out", str(out), *args,
                                 "--quiet", "--no-render", "--gui", "--gui-size", f"{SIZE[0]}x{SIZE[1]}"],
                                env=display.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            win = wait_for(lambda: xdotool(display, "search", "--name", "tmps: hydrostatic").split(), 120,
                           "the live window")[0]
            key = lambda k: xdotool(display, "windowfocus", "--sync", win, "key", k)  # noqa: E731
            count = lambda: len(list_snapshots(out))  # noqa: E731
            wait_for(lambda: count() >= 3, 120, "the run to step (its kernels compiled)")
            key("space")
            time.sleep(1.5)
            paused = count()
            time.sleep(1.5)
            assert count() == paused, "the run went on while paused"
            key("n")  # one view more (the next snapshot's), then paused again
            wait_for(lambda: count() == paused + 1, 60, "the step to the next view")
            time.sleep(1.5)
            assert count() == paused + 1, "the run went on after one step"
            t_paused = json.loads((out / "manifest.json").read_text())
            key("s")
            saved = wait_for(lambda: sorted((out / live.VIEWS).glob("view_*.png")), 30, "the saved view")
            shot = np.asarray(display.grab())  # the window on the screen holds the saved view
            display.close_window(int(win))  # the close button's message
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 1, err
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and "live view (its window closed)" in man["reason"], man["reason"]
    assert t_paused["status"] == "running" and (out / "checkpoint" / "state.npz").exists()
    import imageio.v3 as iio

    view = iio.imread(saved[0])[..., :3]
    assert view.shape == (SIZE[1], SIZE[0], 3)
    what, t = live.saved_view(saved[0])
    assert what == "pressure" and t == pytest.approx(float(load_snapshot(list_snapshots(out)[-1])["t"]), abs=1e-6)
    assert_same_picture(view, rendered_frame(out, t, "pressure", SIZE), particle_area(out, "pressure", SIZE))
    # the view is on the screen pixel for pixel (the window at the top left, within its border: Xvfb has
    # no window manager)
    h, w = view.shape[:2]
    assert any(np.array_equal(shot[r:r + h, c:c + w], view) for r in range(4) for c in range(4)), \
        "the saved view is not what the window shows"
