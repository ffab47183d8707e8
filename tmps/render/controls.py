"""The live view's keys: what a list of key presses does to the view's state.

A pure function of the state and the events (``handle``), so the teacher's controls are
tested without a display; ``live`` feeds it the window's key presses and carries out
the actions it returns.

    space        pause / resume
    n, Right     while paused: run to the next view, then pause again
    s            save the view shown as a PNG in the run folder (views/, numbered)
    p, v, w      show pressure, velocity or vorticity (1, 2, 3 too; Tab cycles)
    Escape       stop the run as Ctrl-C does (status interrupted, checkpoint written);
                 closing the window does the same
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

from .options import KINDS

PAUSE = " "
STEP = ("n", "Right")
SAVE = "s"
STOP = ("Escape", "WMClose")  # WMClose: Taichi's event for the window's close button
CYCLE = "Tab"
FIELD_KEYS = {"p": "pressure", "v": "velocity", "w": "vorticity", "1": "pressure", "2": "velocity",
              "3": "vorticity"}
HELP = "space pause  n step  s save  p/v/w field  Esc stop"


@dataclass(frozen=True)
class Controls:
    """What the keys have set: ``paused``, the ``field`` shown (one of ``options.KINDS``) and
    ``stepping`` (run to the next view, then pause)."""

    paused: bool = False
    field: str = "pressure"
    stepping: bool = False


@dataclass(frozen=True)
class Actions:
    """What one batch of key presses asks for: redraw the view (its field changed), save it
    (how many times), stop the run (``stop``: the key that asked, '' for none)."""

    redraw: bool = False
    saves: int = 0
    stop: str = ""


def handle(state: Controls, events: Iterable[str]) -> tuple[Controls, Actions]:
    """Apply key presses (Taichi key names: ' ', 'n', 'Right', 's', 'p', 'Tab', 'Escape',
    'WMClose', ...) in order; return the new state and the actions.  Unknown keys are ignored;
    nothing after a stop key is applied."""
    redraw, saves = False, 0
    for key in events:
        if key in STOP:
            return state, Actions(redraw=redraw, saves=saves, stop=key)
        if key == PAUSE:
            state = replace(state, paused=not state.paused, stepping=False)
        elif key in STEP and state.paused:
            state = replace(state, stepping=True)
        elif key == SAVE:
            saves += 1
        elif key in FIELD_KEYS or key == CYCLE:
            field = FIELD_KEYS.get(key) or KINDS[(KINDS.index(state.field) + 1) % len(KINDS)]
            if field != state.field:
                state, redraw = replace(state, field=field), True
    return state, Actions(redraw=redraw, saves=saves)


def status_line(state: Controls, t: float | None) -> str:
    """The line under the view: the field, paused or running, the keys."""
    mode = "PAUSED" if state.paused and not state.stepping else "running"
    when = f" t = {t:.3f} s" if t is not None else ""
    return f"{state.field} {mode}{when} | {HELP}"
