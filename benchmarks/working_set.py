"""The working set of each stage of a step: the bytes its kernels read and write, against the caches.

    python benchmarks/working_set.py [SCENE.py] [--l0 2e-3] [--preset paper] [--dt S] [--steps N]
                                     [--estimate] [--out FILE]

Builds the scene and ``tmps.stepper.Solver`` as ``tmps run`` does (CPU, the
scene's precision, f64 by default; one thread), takes ``--steps`` steps (default 5) at the fixed
``--dt`` (default: the scene's where it is fixed, else 1e-4 s), and then sizes, for every stage
of ``Solver.step``, the Taichi fields its kernels take at their call sites (``STAGES`` below: one
row per kernel launch, naming the call site in tmps/stepper.py, tmps/pressure_system.py or
tmps/surface_tension.py).  A stage's working set is the union of the
fields its kernels touch, each counted once, at the length the kernels walk:

    particle arrays  count x bytes per element (pos and vel are two f64: 16 bytes)
    list arrays      start (count + 1 int32); nbr at its list's total (the packed rows, not the
                     allocated capacity); the build's scratch rows at the full list's total
    matrix arrays    a_col and a_val at the nonzeros (sum of a_len: each row's entries sit at the
                     head of its neighbour-list row), row starts (the list's start), a_lo, a_len,
                     diag; the pair cache pair_f (w / r^2 of every full-list slot) at the list total
    other            the cell grid (cell_start), the deflation's coarse space (A Z at its filled
                     slots, E's band at m x (bandwidth + 1))

The solve is one serialized kernel; its row "per CG iteration" holds the arrays one deflated SSOR
iteration walks (both sweeps, the restriction and prolongation, the CG update), "x iterations"
that figure times the measured iterations (bytes streamed, not a working set).  The neighbour
row "check" is one ``max_displacement`` (three a step with the collision model), "build" one
rebuild with its cut lists; the builds a step are measured.

The cache sizes are read from /sys/devices/system/cpu/cpu0/cache.  The table is printed as
markdown; ``--out FILE`` also appends it to FILE as a section headed by the command, with the
machine and the date.

With ``--estimate`` (or where the step would take too long) the scene is built but not stepped:
list and matrix lengths are then the particle counts times the per-particle figures of a measured
run (``--per-particle``, the figures its table opens with), and the output says so.

Example (the 2 mm pipe and the paper's spacing):

    python benchmarks/working_set.py --l0 2e-3
    python benchmarks/working_set.py --preset paper
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

KIB = 1024

# One row per kernel launch of Solver.step (tmps/stepper.py), in step order:
#   (stage, call site, kernel, fields, when)
# fields: "category:expression" over s = ParticleState, nl = NeighbourList, L(r) = nl.within(r) as
# .start/.nbr, ps = PressureSystem, st = the surface-tension stage, sv = Solver, c = Constants;
# category P particle, L list, M matrix, O other (grid, coarse space).  Only the fields the kernel
# body reads or writes under the scene's static switches (an argument passed as a placeholder and
# not read, e.g. n_w = s.vel in pressure_gradient without stiffness walls, is left out).
# when: a Python expression over the same names; the row counts only where it is true.
STAGES = [
    # 1, 2c, 3a  Solver.refresh_neighbours -> NeighbourList.update (kernels/neighbours.py)
    ("neighbours, check", "neighbours.py NeighbourList.update", "max_displacement",
     "P:s.pos P:nl.pos_ref P:s.kind", "True"),
    ("neighbours, build", "neighbours.py NeighbourList.build", "lead_positions",
     "P:s.pos P:s.vel P:nl.pos_lead", "True"),
    ("neighbours, build", "neighbours.py NeighbourList.build", "bin_particles",
     "P:nl.pos_lead P:s.kind O:nl.cell_start P:nl.cell_ids", "True"),
    ("neighbours, build", "neighbours.py NeighbourList.build", "fill_strided",
     "P:nl.pos_lead P:s.kind O:nl.cell_start P:nl.cell_ids L:nl.scratch P:nl.count P:nl.pos_ref", "True"),
    ("neighbours, build", "neighbours.py NeighbourList.build", "scan_compact",
     "L:nl.scratch P:nl.count L:nl.start L:nl.nbr", "True"),
    ("neighbours, build", "neighbours.py NeighbourList._cut (short)", "filter_scan_compact",
     "P:nl.pos_ref L:nl.start L:nl.nbr L:nl.scratch P:nl.count_s L:nl.start_s L:nl.nbr_s",
     "nl.r_short is not None"),
    ("neighbours, build", "neighbours.py NeighbourList._cut (close)", "filter_scan_compact",
     "P:nl.pos_ref L:nl.start_s L:nl.nbr_s L:nl.scratch P:nl.count_c L:nl.start_c L:nl.nbr_c",
     "nl.r_close is not None"),
    # 2  Solver.explicit_acceleration, 2b Solver.predict
    ("explicit", "stepper.py Solver.explicit_acceleration", "explicit.explicit_acceleration",
     "P:s.pos P:s.vel P:s.kind L:L(c.r_visc).start L:L(c.r_visc).nbr P:s.acc", "True"),
    ("explicit", "stepper.py Solver.predict", "explicit.predict", "P:s.pos P:s.vel P:s.kind P:s.acc", "True"),
    # 2a  Solver.add_surface_tension -> ChordTension.compute (tmps/surface_tension.py)
    ("surface tension", "surface_tension.py ChordTension.compute", "outer_layer",
     "P:s.pos P:s.kind P:s.surface L:L(max(st.r_normal,st.r_cone)).start L:L(max(st.r_normal,st.r_cone)).nbr "
     "P:st.outer P:st.normal", "st is not None and st.model == 'chord'"),
    ("surface tension", "surface_tension.py ChordTension.compute", "surface_tension_force",
     "P:s.pos P:s.kind P:st.outer L:L(st.r_st*(1+1e-6)).start L:L(st.r_st*(1+1e-6)).nbr P:st.force P:st.partners",
     "st is not None and st.model == 'chord'"),
    ("surface tension", "surface_tension.py ChordTension.compute", "spread_weights",
     "P:s.pos P:s.kind L:nl.start L:nl.nbr P:st.force P:st.normal P:st.wsum",
     "st is not None and st.model == 'chord'"),
    ("surface tension", "surface_tension.py ChordTension.compute", "spread_force",
     "P:s.pos P:s.kind L:nl.start L:nl.nbr P:st.force P:st.normal P:st.wsum P:st.acc",
     "st is not None and st.model == 'chord'"),
    ("surface tension", "stepper.py Solver.add_surface_tension", "explicit.add_acceleration",
     "P:s.kind P:st.acc P:s.acc", "st is not None"),
    # 2d  Solver.collide
    ("collision", "stepper.py Solver.collide", "collision.collision_velocity",
     "P:s.pos P:s.vel P:s.kind L:L(c.r_col).start L:L(c.r_col).nbr P:s.dvel", "sv.num.collision.enabled"),
    ("collision", "stepper.py Solver.collide", "correction.apply_velocity_change",
     "P:s.pos P:s.vel P:s.kind P:s.dvel", "sv.num.collision.enabled"),
    # 3  Solver.number_density
    ("number density", "stepper.py Solver.number_density", "density.number_density",
     "P:s.pos P:s.kind L:L(c.r_pnd).start L:L(c.r_pnd).nbr P:s.pnd", "True"),
    # 4  Solver.judge_surface (the rule 'and' walks the annulus only where the density says surface)
    ("surface", "stepper.py Solver.judge_surface", "surface.judge_surface",
     "P:s.pos P:s.kind P:s.pnd L:nl.start L:nl.nbr P:s.surface", "not sv.num.surface.freeze"),
    # 5a-c  Solver.build_pressure_equation -> PressureSystem.assemble, .apply_dirichlet
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.divergence_and_matrix",
     "P:s.pos P:s.vel P:s.kind P:s.surface L:nl.start L:nl.nbr P:s.div M:ps.pair_f M:ps.a_lo M:ps.a_len "
     "M:ps.a_col M:ps.a_val M:ps.diag", "ps.keeps_pairs"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.divergence_and_matrix (spp_w)",
     "P:ps.spp_w", "ps.keeps_pairs and ps.fs == FS['spp']"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.velocity_divergence",
     "P:s.pos P:s.vel P:s.kind L:nl.start L:nl.nbr P:s.div", "not ps.keeps_pairs and c.source == 'mixed'"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.fill_matrix",
     "P:s.pos P:s.kind P:s.surface L:nl.start L:nl.nbr M:ps.a_lo M:ps.a_len M:ps.a_col M:ps.a_val M:ps.diag",
     "not ps.keeps_pairs"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.fill_matrix (spp_w)",
     "P:ps.spp_w", "not ps.keeps_pairs and ps.fs == FS['spp']"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.source_term",
     "P:s.kind P:s.surface P:s.pnd P:s.div P:ps.b", "True"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.wall_neumann_rhs_wall_normals",
     "P:s.pos P:s.vel P:s.kind L:nl.start L:nl.nbr P:ps.n_w P:ps.b", "ps.n_w is not None"),
    ("pressure assembly", "pressure_system.py PressureSystem.assemble", "pressure.wall_neumann_rhs",
     "P:s.pos P:s.vel P:s.kind L:nl.start L:nl.nbr P:ps.grad_w P:ps.b", "ps.n_w is None and ps.grad_w is not None"),
    ("pressure assembly", "pressure_system.py PressureSystem.apply_dirichlet", "pressure.mask_unknowns",
     "P:s.kind P:s.surface P:ps.p_solve", "True"),
    # 5d  Solver.solve_pressure -> PressureSystem.solve (deflated SSOR CG, the serial path)
    ("solve, once a solve", "pressure_system.py PressureSystem.solve", "linsolve_deflated.coarse_cells",
     "P:s.pos P:s.kind P:s.surface P:ps.coarse_cell", "ps.deflated"),
    ("solve, once a solve", "pressure_system.py PressureSystem.solve", "pcg_ssor_deflated: coarse_setup",
     "M:nl.start M:ps.a_len M:ps.a_col M:ps.a_val M:ps.diag P:ps.coarse_cell O:ps.coarse_map P:ps.coarse_agg "
     "P:ps.coarse_az_n O:ps.coarse_az_col O:ps.coarse_az_val O:ps.coarse_band", "ps.deflated"),
    ("solve, once a solve", "pressure_system.py PressureSystem.solve", "pcg_ssor_deflated: start, end, check",
     "M:nl.start M:ps.a_lo M:ps.a_len M:ps.a_col M:ps.a_val M:ps.diag P:ps.b P:ps.p_solve P:ps.cg_q P:ps.cg_r "
     "P:ps.cg_z P:ps.cg_d P:ps.ssor_xh P:ps.ssor_t P:ps.coarse_agg P:ps.coarse_az_n O:ps.coarse_az_col "
     "O:ps.coarse_az_val O:ps.coarse_band O:ps.coarse_c0 O:ps.coarse_e", "ps.deflated"),
    ("solve, per CG iteration", "pressure_system.py PressureSystem.solve",
     "pcg_ssor_deflated: upper_solve_restrict, coarse_solve, lower_solve_prolong, cg_update",
     "M:nl.start M:ps.a_lo M:ps.a_len M:ps.a_col M:ps.a_val M:ps.diag P:ps.cg_d P:ps.ssor_t P:ps.cg_q "
     "P:ps.ssor_xh P:ps.cg_r P:ps.cg_z P:ps.coarse_az_n O:ps.coarse_az_col O:ps.coarse_az_val "
     "O:ps.coarse_e O:ps.coarse_band", "ps.deflated"),
    ("solve, per CG iteration", "pressure_system.py PressureSystem.solve", "pcg_ssor: eisenstat_product, cg_update",
     "M:nl.start M:ps.a_lo M:ps.a_len M:ps.a_col M:ps.a_val M:ps.diag P:ps.cg_d P:ps.ssor_t P:ps.cg_q "
     "P:ps.ssor_xh P:ps.cg_r P:ps.cg_z", "not ps.deflated and ps.settings.precond == 'ssor' and ps.path == 'serial'"),
    ("solve, per CG iteration", "pressure_system.py PressureSystem.solve", "pcg_jacobi / parallel: matvec, cg_update",
     "M:nl.start M:ps.a_len M:ps.a_col M:ps.a_val M:ps.diag P:ps.cg_d P:ps.cg_q P:ps.p_solve P:ps.cg_r P:ps.cg_z",
     "not ps.deflated and not (ps.settings.precond == 'ssor' and ps.path == 'serial')"),
    ("solve, once a solve", "pressure_system.py PressureSystem._store_pressure", "pressure.store_pressure",
     "P:ps.p_solve P:s.kind P:s.p", "True"),
    # 6  Solver.correct (pressure_gradient or corrected_pressure_gradient), then the velocity change
    ("correction", "stepper.py Solver.correct", "correction.(corrected_)pressure_gradient",
     "P:s.pos P:s.p P:s.kind L:nl.start L:nl.nbr P:s.dvel", "True"),
    ("correction", "stepper.py Solver.correct", "correction.pressure_gradient (pair cache)",
     "M:ps.pair_f", "ps.keeps_pairs and sv.wk_grad == sv.wk"),
    ("correction", "stepper.py Solver.correct", "correction.pressure_gradient (stiffness walls)",
     "P:ps.n_w", "ps.n_w is not None and sv.num.pressure.gradient_stiffness > 0"),
    ("correction", "stepper.py Solver.correct", "correction.apply_velocity_change",
     "P:s.pos P:s.vel P:s.kind P:s.dvel", "True"),
    # 7  Solver.boundary_and_health
    ("boundary", "stepper.py Solver.boundary_and_health", "diagnostics.step_end",
     "P:s.pos P:s.vel P:s.dvel P:s.p P:s.pnd P:ST_ACC P:s.kind P:s.surface P:sv.surface_prev", "True"),
]
ORDER = ["neighbours, check", "neighbours, build", "explicit", "surface tension", "collision", "number density",
         "surface", "pressure assembly", "solve, once a solve", "solve, per CG iteration", "correction", "boundary"]
TOP = 14  # arrays listed one by one in the output
CATS = {"P": "particle", "L": "list", "M": "matrix", "O": "other"}


def caches() -> dict[str, int]:
    """{'L1d': bytes, 'L2': ..., 'L3': ...} of cpu0, from sysfs."""
    out = {}
    for d in sorted(Path("/sys/devices/system/cpu/cpu0/cache").glob("index*")):
        level, kind, size = ((d / f).read_text().strip() for f in ("level", "type", "size"))
        if kind == "Instruction":
            continue
        mult = {"K": KIB, "M": KIB * KIB}.get(size[-1], 1)
        out[f"L{level}" + ("d" if level == "1" else "")] = int(size.rstrip("KM")) * mult
    return out


def cache_line() -> int:
    """Bytes of a cache line of cpu0 (64 where sysfs does not say)."""
    try:
        return int(Path("/sys/devices/system/cpu/cpu0/cache/index0/coherency_line_size").read_text())
    except (OSError, ValueError):
        return 64


def machine_line(cache: dict[str, int]) -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{model}, {os.cpu_count()} cores, L1d {cache.get('L1d', 0) // KIB} KiB, "
            f"L2 {cache.get('L2', 0) // KIB} KiB a core, L3 {cache.get('L3', 0) // KIB} KiB; "
            f"{platform.system()} {platform.release()}")


def element_bytes(f) -> int:
    """Bytes of one element of a Taichi field (a vec2 of f64: 16)."""
    import numpy as np
    from taichi.lang.util import to_numpy_type

    return int(np.dtype(to_numpy_type(f.dtype)).itemsize) * getattr(f, "n", 1) * getattr(f, "m", 1)


def dtype_name(f) -> str:
    n = getattr(f, "n", 1) * getattr(f, "m", 1)
    base = str(f.dtype).split(".")[-1]
    return f"{n} x {base}" if n > 1 else base


def field_names(sv) -> dict[int, str]:
    """{id(field): 'owner.attribute'} of every Taichi field the solver holds (the first owner that holds it)."""
    from taichi.lang.field import Field

    out = {}
    for prefix, obj in (("s", sv.state), ("nl", sv.nl), ("ps", sv.pressure), ("st", sv.surface_tension), ("sv", sv)):
        for attr, v in vars(obj or SimpleNamespace()).items():
            if isinstance(v, Field) and id(v) not in out:
                out[id(v)] = f"{prefix}.{attr}"
    return out


def lines_touched(start, length, elem: int, line: int) -> int:
    """Bytes of the distinct cache lines that rows start[i] .. start[i] + length[i] of an array of
    ``elem``-byte elements cover (the rows ascend and do not overlap)."""
    import numpy as np

    keep = length > 0
    lo = (start[keep].astype(np.int64) * elem) // line
    hi = ((start[keep].astype(np.int64) + length[keep]) * elem - 1) // line
    if lo.size == 0:
        return 0
    mark = np.zeros(int(hi.max()) + 2, dtype=np.int64)
    np.add.at(mark, lo, 1)
    np.add.at(mark, hi + 1, -1)
    return int((np.cumsum(mark) > 0).sum()) * line


def names(sv):
    """The evaluation namespace of ``STAGES``' expressions."""
    nl = sv.nl

    def L(r):
        start, nbr = nl.within(r)
        return SimpleNamespace(start=start, nbr=nbr)

    from tmps.kernels.pressure import FREE_SURFACES

    st = sv.surface_tension
    return dict(s=sv.state, nl=nl, L=L, ps=sv.pressure, st=st, sv=sv, c=sv.const, FS=FREE_SURFACES,
                ST_ACC=st.acc if st is not None else sv.state.acc)


def walked_lengths(sv, measured: bool, per_particle: dict | None):
    """{id(field): elements walked} for the fields walked at less than their allocated length, and the
    figures behind them (list totals, nonzeros, coarse sizes): measured on the stepped solver, or
    estimated from ``per_particle`` (figures per particle of a measured run) where not stepped."""
    nl, ps, n = sv.nl, sv.pressure, sv.state.count
    fig = {}
    if measured:
        fig["list_total"] = int(nl.start.to_numpy()[-1])
        if nl.r_short is not None:
            fig["short_total"] = int(nl.start_s.to_numpy()[-1])
        if nl.r_close is not None:
            fig["close_total"] = int(nl.start_c.to_numpy()[-1])
        fig["nnz"] = int(ps.a_len.to_numpy().sum())
        if ps.deflated:
            fig["az_filled"] = int(ps.coarse_az_n.to_numpy().sum())
            info = ps.info.to_numpy()
            fig["coarse_m"], fig["coarse_bw"] = int(info[4]), int(info[5])
        fig["unknowns"] = int(ps.unknowns(sv.state).sum())
        start, a_len = nl.start.to_numpy()[:-1], ps.a_len.to_numpy()
        line = cache_line()
        fig["a_val_lines_bytes"] = lines_touched(start, a_len, 8, line)
        fig["a_col_lines_bytes"] = lines_touched(start, a_len, 4, line)
    else:
        for k, v in per_particle.items():
            if k not in ("coarse_bw",):
                fig[k] = int(round(v * n))
        if ps.deflated:  # the band's width follows the grid's shorter side (PressureSystem._alloc_coarse)
            fig["coarse_bw"] = min(ps.coarse_nx, ps.coarse_ny) + 1
    walk = {id(nl.nbr): fig["list_total"], id(nl.scratch): fig["list_total"], id(ps.a_col): fig["nnz"],
            id(ps.a_val): fig["nnz"]}
    if ps.pair_f is not ps.a_val:
        walk[id(ps.pair_f)] = fig["list_total"]
    if nl.r_short is not None:
        walk[id(nl.nbr_s)] = fig["short_total"]
    if nl.r_close is not None:
        walk[id(nl.nbr_c)] = fig["close_total"]
    if ps.deflated:
        walk[id(ps.coarse_az_col)] = walk[id(ps.coarse_az_val)] = fig["az_filled"]
        walk[id(ps.coarse_band)] = fig["coarse_m"] * (fig["coarse_bw"] + 1)
        walk[id(ps.coarse_c0)] = walk[id(ps.coarse_e)] = fig["coarse_m"]
    return walk, fig


def stage_sets(sv, walk):
    """{stage: {id: (name, category, field, elements)}} and {stage: [kernels]} of the rows that apply."""
    ns, canon = names(sv), field_names(sv)
    sets, kernels = {}, {}
    for stage, _site, kern, fields, when in STAGES:
        if not eval(when, {}, ns):
            continue
        kernels.setdefault(stage, []).append(kern)
        got = sets.setdefault(stage, {})
        for item in fields.split():
            cat, expr = item.split(":", 1)
            f = eval(expr, {}, ns)
            if id(f) not in got:
                n = walk.get(id(f), int(f.shape[0]) * (int(f.shape[1]) if len(f.shape) > 1 else 1))
                got[id(f)] = (canon.get(id(f), expr), cat, f, n)
    return sets, kernels


def measure(args):
    """Build the scene and the solver, step it (unless estimating): (scene, solver, run figures).  The
    scene's own precision (``--set precision=f32`` sizes the f32 particle state), on one CPU thread."""
    import _scene_args

    forced = {"l0": args.l0} if args.l0 is not None else {}
    a = SimpleNamespace(scene=args.scene, preset=args.preset, set=args.set)
    scene = _scene_args.load(a, "working_set", **forced)
    if args.dt is None:
        dt = scene.values.get("dt")
        args.dt = dt if isinstance(dt, (int, float)) else 1.0e-4
    from tmps import backend

    backend.init(arch="cpu", precision=scene.numerics.backend.precision, threads=1,
                 fast_math=scene.numerics.backend.fast_math)
    from tmps.stepper import Solver

    t0 = time.perf_counter()
    sv = Solver(scene)
    sv.initialise()
    its, builds0 = [], sv.nl.builds
    stepped = 0
    if not args.estimate:
        for _ in range(args.steps):
            its.append(sv.step(args.dt).cg_iterations)
            stepped += 1
            if time.perf_counter() - t0 > args.budget:
                break
    return scene, sv, dict(steps=stepped, iterations=its, builds=sv.nl.builds - builds0,
                           seconds=time.perf_counter() - t0)


def report(args):
    """(markdown, label, run figures) of one scene."""
    import numpy as np

    cache = caches()
    scene, sv, run = measure(args)
    n, nl = sv.state.count, sv.nl
    measured = run["steps"] > 0
    walk, fig = walked_lengths(sv, measured, None if measured else args.per_particle)
    sets, kernels = stage_sets(sv, walk)
    its = float(np.mean(run["iterations"])) if run["iterations"] else args.iterations
    l2, l3 = cache.get("L2", 0), cache.get("L3", 0)
    lists = {id(nl.nbr): "full"}
    if nl.r_short is not None:
        lists[id(nl.nbr_s)] = "short"
    if nl.r_close is not None:
        lists[id(nl.nbr_c)] = "close"

    def totals(items):
        by = {c: 0 for c in CATS}
        for _name, cat, f, k in items:
            by[cat] += k * element_bytes(f)
        return by

    rows = []
    for stage in ORDER:
        if stage not in sets:
            continue
        walked = "+".join(v for k, v in lists.items() if k in sets[stage])
        rows.append((stage, len(kernels[stage]), walked, totals(sets[stage].values())))
        if stage == "solve, per CG iteration":
            rows.append((f"solve, x {its:.1f} iterations (streamed)", None, "",
                         {c: v * its for c, v in rows[-1][3].items()}))
    union = {}
    for stage in sets:
        union.update(sets[stage])
    rows.append(("step, all distinct arrays", None, "", totals(union.values())))

    lines = [f"### {scene.name}, l0 = {sv.num.l0 * 1e3:.2f} mm: {n:,} particles, {fig['unknowns']:,} unknowns", ""]
    if measured:
        src = (f"measured after {run['steps']} steps at dt = {args.dt:g} s ({run['builds']} list builds in them, "
               f"CG iterations {run['iterations']})")
    else:
        src = ("NOT stepped: list and matrix lengths estimated as the particle count times the per-particle "
               f"figures {args.per_particle} of a measured run; CG iterations taken as {its:g}")
    lines += [f"Lengths {src}.  Neighbour-list entries: full {fig['list_total']:,} ({fig['list_total'] / n:.1f} a "
              f"particle), short {fig.get('short_total', 0):,} ({fig.get('short_total', 0) / n:.1f}), close "
              f"{fig.get('close_total', 0):,}; matrix off-diagonal nonzeros {fig['nnz']:,} ({fig['nnz'] / n:.1f} a "
              f"particle, {fig['nnz'] / max(fig['list_total'], 1):.0%} of the full list's slots)"
              + (f"; coarse space {fig['coarse_m']:,} cells, half-bandwidth {fig['coarse_bw']}, A Z "
                 f"{fig['az_filled']:,} entries." if sv.pressure.deflated else "; no coarse space."), ""]
    if "a_val_lines_bytes" in fig:
        lines += [f"a_val and a_col hold row i in the full list's slots start[i] .. start[i] + a_len[i]: the "
                  f"{cache_line()}-byte lines they cover are {fig['a_val_lines_bytes'] / KIB:,.0f} KiB and "
                  f"{fig['a_col_lines_bytes'] / KIB:,.0f} KiB, against {fig['nnz'] * 8 / KIB:,.0f} and "
                  f"{fig['nnz'] * 4 / KIB:,.0f} KiB of entries (the tables count the entries).", ""]
    lines += ["| stage | launches | lists walked | particle KiB | list KiB | matrix KiB | other KiB | total KiB "
              "| / L2 | / L3 |", "|---|---|---|---|---|---|---|---|---|---|"]
    for stage, k, walked, by in rows:
        tot = sum(by.values())
        lines.append(f"| {stage} | {k if k is not None else ''} | {walked} | {by['P'] / KIB:,.0f} | "
                     f"{by['L'] / KIB:,.0f} | {by['M'] / KIB:,.0f} | {by['O'] / KIB:,.0f} | **{tot / KIB:,.0f}** | "
                     f"{tot / l2:.1f} | {tot / l3:.2f} |")
    lines += ["", "Per call: \"neighbours, check\" runs at each of the step's list refreshes (three with the collision "
              "model), \"neighbours, build\" where one is due; \"surface\" walks its rows only where the density "
              "rule flags the particle (rule and), so its list figure is an upper bound.", ""]
    ranked = sorted(union.values(), key=lambda v: -v[3] * element_bytes(v[2]))
    lines += [f"The {TOP} largest arrays (elements walked; allocated KiB where it differs):", "",
              "| array | type | bytes/element | elements | KiB | allocated KiB |", "|---|---|---|---|---|---|"]
    for name, cat, f, k in ranked[:TOP]:
        b = element_bytes(f)
        alloc = int(np.prod(f.shape)) * b
        lines.append(f"| {name} ({CATS[cat]}) | {dtype_name(f)} | {b} | {k:,} | {k * b / KIB:,.0f} | "
                     + (f"{alloc / KIB:,.0f}" if alloc != k * b else "") + " |")
    rest = ranked[TOP:]
    lines.append(f"| the other {len(rest)} (per-particle f64, vec2 f64 and i32 fields; the grid) | | | | "
                 f"{sum(k * element_bytes(f) for _n, _c, f, k in rest) / KIB:,.0f} | |")
    lines.append("")
    return "\n".join(lines), run


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene", nargs="?", default="scenes/pipe_in_tank.py")
    p.add_argument("--preset")
    p.add_argument("--l0", type=float, help="particle spacing (m); default the scene's or the preset's")
    p.add_argument("--dt", type=float, help="fixed time step (s); default the scene's where fixed, else 1e-4")
    p.add_argument("--steps", type=int, default=5, help="steps before the lengths are read")
    p.add_argument("--budget", type=float, default=20.0, help="stop stepping once this many seconds have gone")
    p.add_argument("--estimate", action="store_true", help="do not step: estimate the lengths (module docstring)")
    p.add_argument("--per-particle", help="NAME=VALUE,... per-particle figures of a measured run, for --estimate: "
                   "list_total, short_total, close_total, nnz, az_filled, coarse_m, unknowns")
    p.add_argument("--iterations", type=float, default=0.0, help="CG iterations a solve, for --estimate")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--out", help="also write the table (markdown) here, with the machine, command and date")
    a = p.parse_args(argv)
    if a.estimate and not a.per_particle:
        p.error("--estimate needs --per-particle (the figures of a measured run: its table's first lines)")
    a.per_particle = {k: float(v) for k, v in (s.split("=", 1) for s in (a.per_particle or "").split(",") if s)}
    table, run = report(a)
    print(table)
    print(f"({run['seconds']:.1f} s from the solver's construction)")
    if a.out:
        cmd = "python benchmarks/working_set.py " + " ".join(argv if argv is not None else sys.argv[1:])
        with open(a.out, "a") as f:  # appends: one section a scene
            f.write(f"## `{cmd}`\n\n{datetime.date.today().isoformat()}, {machine_line(caches())}; "
                    f"{run['seconds']:.1f} s from the solver's construction.\n\n" + table.replace("### ", "", 1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
