"""A vertical pipe standing in a water tank (Tanaka, Mukai and Taruya 2004).

What is simulated: a 2D tank of water 70 mm deep with a vertical pipe of
10 mm inner width whose lower end is submerged.  Until t = 0 the pipe's top is
sealed, so the pipe holds no water above its lower end; at t = 0 the seal is
removed.  The pressure difference between the tank at the pipe's lower end
(rho g times the submergence) and the pipe (atmospheric) drives the water up
the pipe: the column rises, overshoots the tank level, oscillates about two
periods with decaying amplitude and settles (paper, sections V and VI).

    y
    ^         |<- w ->|
    |  tank   |  pipe |                   pipe_top  (pipe walls end here)
    |  wall   ||     ||
    |   |     ||     ||
    |   |~~~~~||     ||~~~~~~~~~~~~~~|    depth     (water surface at t = 0)
    |   |     ||     ||              |
    |   |     ||_____||              |    pipe_bottom (lower end, open)
    |   |                            |
    |   |____________________________|    floor y = 0
    +---|----------------------------|--> x
        0        x_c = pipe_x        width
    w = pipe_width (inner), each pipe wall pipe_wall thick; the pipe is empty
    above pipe_bottom at t = 0.

Expect (default, l0 = 1.38 mm, twice the paper's spacing): the column peaks
near 72 mm at about 0.21 s, the upward velocity vanishes at about 0.22 s, and
the column oscillates with a period of about 0.49 s and settles by 2 s.  The
scene's prediction is the rigid-column (U-tube) period
T = 2 pi sqrt((L + l_a) / (g (1 + A_p/A_r))), with the added length of a 2D
slot from potential flow l_a = 1.2 to 1.6 pipe widths (1.5 w, 14-15 mm, at
the default geometry; 1.2 w with 3 mm walls): 0.458 s (0.446 to 0.461 s over
that bracket).  The rigid-column equation integrated at the run's large
amplitude gives 0.461 to 0.466 s, and the oscillatory Stokes layer in the
pipe adds about 1.5 %.  How long the default and each preset take:
docs/performance.md, "Run times"; the validation at four resolutions:
docs/validation.md.

Variants through the geometry of tmps/geometry.py (``build_general``, whose
docstring has the sketch): ``tilt`` leans the pipe (degrees from the
vertical, about its lower end), ``end_width`` over ``end_length`` flares or
narrows its lower end; presets ``inclined`` (30 degrees, in a 200 mm tank),
``flared`` (20 mm mouth), ``narrowed`` (6 mm mouth).  The leaning pipe's
rigid-column estimate has cos(tilt) in the restoring head; measured 0.91 of
it at 30 degrees and l0 = 2 mm (tests/test_classroom.py), 0.83 at 1.38 mm:
the estimate borrows the vertical pipe's added length, which does not hold
for the leaning pipe's mouth.

Run:
    tmps run scenes/pipe_in_tank.py                   # default, 2 s
    tmps run scenes/pipe_in_tank.py --preset paper    # l0 = 0.69 mm, dt = 1e-5 s
    tmps run scenes/pipe_in_tank.py --preset classroom
"""

import math

import numpy as np

from tmps import geometry as geo
from tmps import observables as obs
from tmps.params import Param, common, with_surface_tension
from tmps.scene import GeometryError, layout_for, make_scene

NAME = "pipe_in_tank"

# -- Parameters ---------------------------------------------------------------
PARAMETERS = {
    # the paper's model (tmps/schemes.py, paper2004): the classic scheme's sum gradient over-damps the
    # column: it rises to 64 mm, falls to 44 mm and stays, where this model oscillates 68 -> 31 -> 50 mm
    # as the paper's column does (l0 = 2 mm, 1 s; benchmarks/free_surface_study.py)
    **with_surface_tension(common(t_end=2.0, l0=1.38e-3, snapshot_every=0.01, series_every=1.0e-3,
                                  scheme="paper2004")),
    "width": Param(0.100, "m", "tank inner width", (0.02, 2.0)),
    "depth": Param(0.070, "m", "water depth at t = 0 outside the pipe", (0.01, 1.0)),
    "pipe_width": Param(0.010, "m", "pipe inner width w", (0.002, 0.5)),
    "pipe_wall": Param(0.008, "m", "pipe wall thickness (>= re_max l0, so inside and outside never "
                       "interact through it)", (0.0005, 0.1)),
    "pipe_bottom": Param(0.020, "m", "height of the pipe's lower end above the floor", (0.001, 1.0)),
    "pipe_top": Param(0.150, "m", "height of the pipe's top above the floor (also the tank walls' height)",
                      (0.02, 2.0)),
    "pipe_x": Param(0.0, "m", "pipe centre line x (0 = tank centre)", (0.0, 2.0)),
    "min_across": Param(4, "", "fewest particles allowed across the pipe's inner width", (1, 1000)),
    "tilt": Param(0.0, "deg", "pipe tilt from the vertical about the centre of its lower end (positive leans "
                  "right); 0 = the paper's vertical pipe", (-60.0, 60.0)),
    "end_width": Param(0.0, "m", "inner width at the pipe's lower end, widening (flared) or narrowing linearly "
                       "to pipe_width over end_length; 0 = a straight pipe", (0.0, 0.5)),
    "end_length": Param(0.015, "m", "length along the pipe of the flared or narrowed lower part", (0.001, 1.0)),
}
PRESETS = {
    # the paper's resolution and fixed time step (section V); 3 mm pipe walls, the thinnest that
    # is still thicker than the largest interaction radius at this l0 (the paper's figure of them is lost)
    "paper": {"l0": 0.69e-3, "dt": 1.0e-5, "pipe_wall": 3.0e-3},
    # coarse: 1 s simulated with frames, quickly (classroom demos); Courant 0.4 costs no
    # accuracy measured at l0 = 2 mm (docs/performance.md, "The pipe at l0 = 2 mm")
    "classroom": {"l0": 2.0e-3, "t_end": 1.0, "snapshot_every": 0.02, "courant": 0.4, "series_every": 5.0e-3},
    # the coarsest that builds: for the end-to-end CLI test
    "ci": {"pipe_width": 0.016, "pipe_wall": 0.016, "min_across": 3},
    # variants of the paper's case (scenes/README.md)
    "wide_pipe": {"pipe_width": 0.020},
    "deep": {"pipe_bottom": 0.010},  # submergence 60 mm instead of 50 mm
    "wide_tank": {"width": 0.200},
    "no_tension": {"surface_tension": False},
    "square": {"lattice": "square"},
    # the classroom variants of the geometry: an inclined pipe, a flared and a narrowed lower end
    "inclined": {"tilt": 30.0, "width": 0.2, "pipe_x": 0.06},  # a wider tank holds the leaning pipe
    "flared": {"end_width": 0.020},
    "narrowed": {"end_width": 0.006},
    "inclined_ci": {"tilt": 30.0, "width": 0.2, "pipe_x": 0.06, "l0": 2.0e-3, "t_end": 0.8},
}


def build(p):
    if p.tilt != 0.0 or p.end_width > 0.0:
        return build_general(p)
    # -- Geometry -------------------------------------------------------------
    xc = p.pipe_x if p.pipe_x > 0 else p.width / 2
    w, T, y_low = p.pipe_width, p.pipe_wall, p.pipe_bottom
    lay = layout_for(p)
    _check_geometry(p, lay.re_max * p.l0, w, (xc - w / 2 - T, xc + w / 2 + T))
    t_tank = lay.wall_thickness
    geo.tank(lay, p.width, p.pipe_top, t_tank)
    channel = geo.vertical_pipe(lay, xc, w, T, y_low, p.pipe_top)
    lay.fluid.append(geo.Box(0.0, 0.0, p.width, p.depth))
    lay.exclude.append(channel)  # sealed top: no water in the pipe above its lower end
    particles = lay.build()
    domain = geo.Box(0.0, 0.0, p.width, p.pipe_top + 0.5 * p.depth)

    # -- Physics: the rigid-column (U-tube) estimate ----------------------------
    A_p = w  # pipe cross-section per unit depth (m)
    A_r = p.width - w - 2 * T  # free-surface width outside the pipe (m)
    level_eq = (A_r * p.depth + A_p * y_low) / (A_r + A_p)  # both surfaces at rest (m)
    L_eq = level_eq - y_low  # column length at rest (m)

    def rigid_column_period(l_a: float) -> float:
        """T = 2 pi / omega, omega^2 = g (1 + A_p/A_r) / (L + l_a) (s), l_a in m: the
        column of length L plus the added length l_a of the water that feeds it."""
        return 2 * math.pi / math.sqrt(p.g * (1 + A_p / A_r) / (L_eq + l_a))

    # added length of a 2D slot from a potential-flow solve of this geometry:
    # 1.2 w (3 mm walls) to 1.6 w; 1.5 w (14.3-15.0 mm) at the default 8 mm walls
    predictions = {
        "column_length_eq_m": L_eq,
        "rigid_column_period_s": rigid_column_period(1.5 * w),
        "rigid_column_period_low_s": rigid_column_period(1.2 * w),
        "rigid_column_period_high_s": rigid_column_period(1.6 * w),
    }

    # -- Outputs --------------------------------------------------------------
    h = geo.row_pitch(p.lattice, p.l0)
    gap = 2.5 * p.l0  # a jump larger than this separates a droplet from the column
    xl, xr = xc - w / 2, xc + w / 2
    probe_r = max(2.1 * p.l0, 1.5e-3)
    probe_dy = 3.0e-3
    p_in_at = (xc, y_low + probe_dy)
    p_out_at = (xl - T - 5.0e-3, y_low + probe_dy)
    out_l = (4 * p.l0, xl - T - 4 * p.l0)
    out_r = (xr + T + 4 * p.l0, p.width - 4 * p.l0)

    level_strips = [(a, a + 2 * p.l0) for lo, hi in (out_l, out_r) for a in np.arange(lo, hi - 2 * p.l0, 2 * p.l0)]

    def observables(s):
        y_start = y_low - 3 * p.l0
        f = obs.SortedFluid(s)  # the fluid sorted by x once; every strip below is a slice of it
        centre = f.strip_surface(xc - w / 4, xc + w / 4, y_start, gap, h / 2)
        near_wall = np.nanmean([f.strip_surface(xl, xl + 1.5 * p.l0, y_start, gap, h / 2),
                                f.strip_surface(xr - 1.5 * p.l0, xr, y_start, gap, h / 2)])
        levels = f.strip_surfaces(level_strips, 0.0, gap, h / 2)
        inside = f.strip(xl, xr)
        inside = inside[s["pos"][inside, 1] > y_low]
        return {
            "column_length": max(0.0, centre - y_low),
            "tank_level": float(np.nanmedian(levels)),
            "pipe_mean_velocity": float(np.mean(s["vel"][inside, 1])) if inside.size else 0.0,
            "p_inside": f.probe_pressure(p_in_at, probe_r),
            "p_outside": f.probe_pressure(p_out_at, probe_r),
            "meniscus": centre - near_wall
        }

    info = {
        "pipe_x": xc, "A_p": A_p, "A_r": A_r, "level_eq": level_eq, "column_length_eq": L_eq,
        "probe_inside": p_in_at, "probe_outside": p_out_at, "probe_radius": probe_r,
        "column_length_definition": "centre-strip (|x - x_c| < w/4) connected top + pitch/2 - pipe_bottom",
    }
    return make_scene(NAME, vars(p), particles, domain, observables=observables,
                      u_ref=math.sqrt(2 * p.g * (p.depth - y_low)), info=info, predictions=predictions,
                      error_metric=column_length_error, **column_summary(L_eq))


def build_general(p):
    r"""The pipe tilted by ``tilt`` and/or with a flared or narrowed lower end,
    built from shapes in the pipe's own frame (s along the axis from the lower end's
    centre, n across), then turned and moved into place:

              n ^        the channel: the lower part widens (or narrows) linearly from
        ______|______    end_width at s = 0 to pipe_width at s = end_length, then runs
        |    |     |     straight to the top; the walls are the channel widened by
        |   w|     |     pipe_wall on each side.  The whole pipe turns by ``tilt`` about
         \   |    /      (pipe_x, pipe_bottom), clockwise for positive tilt.
          \__|___/  -> s
          end_width

    The column length is measured along the axis (``column_length``) and as a height
    (``column_height`` = the vertical rise of the column's top above the lower end).
    The rigid-column estimate with the tilt: a displacement z along the axis lifts the
    column by z cos(tilt) and lowers the tank by z w / A_r, so
    T = 2 pi sqrt((L + l_a) / (g (cos(tilt) + w / A_r))), L the axial length at rest
    (volume conservation with the pipe's horizontal section w / cos(tilt)), l_a = 1.5 w
    (the vertical pipe's added length; a flared or narrowed end changes it, so the
    estimate is only quoted for the straight pipe)."""
    xc = p.pipe_x if p.pipe_x > 0 else p.width / 2
    w, T, y_low = p.pipe_width, p.pipe_wall, p.pipe_bottom
    th = math.radians(p.tilt)
    lay = layout_for(p)
    w_end = p.end_width if p.end_width > 0 else w
    length = (p.pipe_top - y_low) / math.cos(th)  # along the axis, up to the tank walls' height
    e = min(p.end_length, 0.5 * length) if p.end_width > 0 else 0.0

    def outline(extra):  # the channel widened by ``extra`` on each side, in the pipe's frame (n, s)
        pts = [(-(w_end / 2 + extra), 0.0), (w_end / 2 + extra, 0.0)]
        if e > 0:
            pts += [(w / 2 + extra, e)]
        pts += [(w / 2 + extra, length), (-(w / 2 + extra), length)]
        if e > 0:
            pts += [(-(w / 2 + extra), e)]
        return geo.Polygon(pts, name="pipe channel" if extra == 0 else "pipe wall")

    place = lambda sh: sh.rotated(-p.tilt).translated(xc, y_low)  # noqa: E731  (pipe frame -> tank)
    channel = place(outline(0.0))
    walls = place(outline(T) - outline(0.0))
    (cx0, _), (cx1, _) = walls.bounds
    _check_geometry(p, lay.re_max * p.l0, min(w, w_end), (cx0, cx1))
    geo.tank(lay, p.width, p.pipe_top, lay.wall_thickness)
    lay.solid.append(walls)
    lay.open.append(channel)
    lay.fluid.append(geo.Box(0.0, 0.0, p.width, p.depth))
    lay.exclude.append(channel)  # sealed top: no water in the pipe at t = 0
    particles = lay.build()
    domain = geo.Box(0.0, 0.0, p.width, p.pipe_top + 0.5 * p.depth)

    # -- Physics: the rigid-column estimate with the tilt -----------------------
    probe = geo.lattice_points("square", p.l0 / 2, (0.0, p.depth - 0.01), (p.width, p.depth + 0.04))
    in_walls = walls.contains(probe) | channel.contains(probe)
    px0, px1 = (probe[in_walls, 0].min(), probe[in_walls, 0].max()) if in_walls.any() else (xc, xc)
    A_r = p.width - (px1 - px0)  # free surface outside the pipe near the water level (m)
    A_h = w / math.cos(th)  # the pipe's horizontal section (m)
    level_eq = (A_r * p.depth + A_h * y_low) / (A_r + A_h)
    L_eq = (level_eq - y_low) / math.cos(th)
    predictions = {"column_length_eq_m": float(L_eq), "column_height_eq_m": float(level_eq - y_low)}
    if p.end_width == 0.0:
        predictions["rigid_column_period_s"] = 2 * math.pi * math.sqrt((L_eq + 1.5 * w)
                                                                       / (p.g * (math.cos(th) + w / A_r)))

    # -- Outputs --------------------------------------------------------------
    h = geo.row_pitch(p.lattice, p.l0)
    gap = 2.5 * p.l0
    axis = np.array([math.sin(th), math.cos(th)])  # along the pipe, upward
    normal = np.array([math.cos(th), -math.sin(th)])
    origin = np.array([xc, y_low])
    level_strips = [(a, a + 2 * p.l0) for lo, hi in ((4 * p.l0, px0 - 4 * p.l0), (px1 + 4 * p.l0,
                                                                                  p.width - 4 * p.l0))
                    for a in np.arange(lo, hi - 2 * p.l0, 2 * p.l0)]

    def observables(s):
        fluid = s["kind"] == geo.FLUID
        rel = s["pos"][fluid] - origin
        along, across = rel @ axis, rel @ normal
        central = np.abs(across) < w / 4
        top = obs.connected_top(along[central], -3 * p.l0, gap)
        L = max(0.0, top + h / 2) if np.isfinite(top) else 0.0
        levels = obs.strip_surfaces(s, level_strips, 0.0, gap, h / 2)
        return {"column_length": L, "column_height": L * math.cos(th),
                "tank_level": float(np.nanmedian(levels)) if levels else float("nan")}

    info = {"pipe_x": xc, "tilt_deg": p.tilt, "A_h": A_h, "A_r": A_r, "level_eq": level_eq,
            "column_length_definition": "along the pipe's axis: the connected top of the central half "
                                        "(|n| < w/4) above the lower end, + pitch/2"}
    return make_scene(NAME, vars(p), particles, domain, observables=observables,
                      u_ref=math.sqrt(2 * p.g * (p.depth - y_low)), info=info, predictions=predictions,
                      error_metric=column_length_error, **column_summary(float(L_eq)))


def column_summary(L_rest: float) -> dict:
    """tmps study's key figures of a run (``summary``): the column's first peak and its time,
    its first period, its second maximum (``observables.first_swings`` about the rest length
    L_rest, m); the first period is drawn against the rigid-column estimate."""
    def summary(series: dict) -> dict:
        f = obs.first_swings(series["t"], series["column_length"], L_rest)
        return {"first_peak_m": f["first_peak"], "first_peak_t_s": f["first_peak_t"],
                "first_period_s": f["first_period"], "second_max_m": f["second_max"]}

    return {"summary": summary, "summary_predictions": {"first_period_s": "rigid_column_period_s"}}


def column_length_error(series: dict, ref: dict) -> dict:
    """tmps bench's metric: RMS of the column-length difference to the reference run
    over the run, relative to the reference's peak; first-peak height and time differences."""
    t, L = series["t"], series["column_length"]
    tr, Lr = ref["t"], ref["column_length"]
    m = tr <= t[-1] + 1e-12
    diff = np.interp(tr[m], t, L) - Lr[m]
    peak_r, peak = int(np.argmax(Lr)), int(np.argmax(L))
    return {"error": float(np.sqrt(np.mean(diff**2)) / Lr.max()),
            "peak_m": float(L[peak]), "peak_t": float(t[peak]),
            "peak_err": float((L[peak] - Lr[peak_r]) / Lr[peak_r]), "peak_t_err": float(t[peak] - tr[peak_r])}


def _check_geometry(p, re_max_m, narrowest, x_span):
    """Refuse geometries the method cannot resolve, with a clear error before any kernel.
    ``narrowest`` (m) is the pipe's narrowest inner width, ``x_span`` (m) the x extent of
    its walls (the vertical pipe's, or the tilted one's from its shapes)."""
    T = p.pipe_wall
    if not (p.pipe_bottom < p.depth):
        raise GeometryError(f"pipe_bottom = {p.pipe_bottom} m must lie below the water depth {p.depth} m "
                            "(the pipe's lower end must be submerged)")
    if not (p.pipe_top > p.depth):
        raise GeometryError(f"pipe_top = {p.pipe_top} m must be above the water depth {p.depth} m")
    if x_span[0] <= 0 or x_span[1] >= p.width:
        raise GeometryError(f"the pipe (its walls spanning x = {x_span[0]:.4g} to {x_span[1]:.4g} m, tilt "
                            f"{p.tilt:g} deg) does not fit in the tank of width {p.width} m")
    if T < re_max_m:
        raise GeometryError(f"pipe_wall = {T} m is thinner than the largest interaction radius "
                            f"{re_max_m:.4g} m (= re_max l0): fluid inside and outside would interact through "
                            f"the wall; use pipe_wall >= {re_max_m:.4g} or a smaller l0")
    across = narrowest / p.l0
    if across < p.min_across:
        raise GeometryError(f"only {across:.1f} particles across the pipe (its narrowest inner width / l0); at "
                            f"least min_across = {p.min_across} are needed: use l0 <= "
                            f"{narrowest / p.min_across:.3g} m")
