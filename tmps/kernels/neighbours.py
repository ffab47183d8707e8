"""Neighbour search: a cell grid and a Verlet list in CSR form.

The list of particle i holds every active particle j != i with
|x_ij| < r_list = (re_max + skin) l0 at build time.  Every stage recomputes
r_ij from the current positions and applies its own radius, so the list only
has to be a superset: it stays valid while no particle has moved more than
skin/2 since the build (Verlet 1967).  ``NeighbourList.update`` rebuilds it
when that bound is reached.

Only fluid and pressure-wall particles get a list (dummies compute nothing).

The lead.  A list built at the current positions x_i is stale once some particle has moved
skin/2; a flow whose fastest particles cover that in one step rebuilds every step.  Given the
velocities and the step (``update(..., vel, dt)``), the list is built instead at the reference
positions x_i + s_i, s_i = LEAD_STEPS dt u_i shortened to LEAD_CAP skin: where each particle
will be.  The rule stays the same, measured from the reference: the list holds every pair
within r_list there, so it is a superset of the pairs within re_max while every particle is
within skin/2 of its reference; at the build each is within LEAD_CAP skin < skin/2 of it, and a
particle moving on at u stays valid until it is skin/2 past it, nearly twice the travel of a
reference at x_i.  Measured (``neighbour_builds`` in the manifest): the 2 mm pipe, 1 s, 761 ->
483 builds in 2,477 steps; the 2 mm dam break 900 -> 474 in 1,055; the paper preset with
--dt auto, 0.3 s, 1,218 -> 762 in 2,154 (there a build was due nearly every step).  The lists
hold other pairs, in another order, so sums change at round-off.

Determinism: the cell binning is a serial counting sort in particle order, and
each particle fills its own list segment walking cells in a fixed order, so
the order of j in every list (and so every floating-point sum) is the same on
every run and thread count.
"""


import numpy as np
import taichi as ti

from .. import backend

from ..kinds import DEACTIVATED, FLUID, WALL
from .launch import kernel

# relative slack of ``NeighbourList.within``'s radius test: the round-off of l0 times a multiple
# (a few ulps), far below any particle's motion within a step
RADIUS_ROUNDOFF = 1.0e-12

# the build's reference positions lead the particles by LEAD_STEPS steps of their own velocity, at
# most LEAD_CAP skin (under the skin/2 at which the list would be stale at once); module docstring
LEAD_STEPS = 2.0
LEAD_CAP = 0.45


@ti.func
def cell_xy(x, origin, inv_h, nx: ti.i32, ny: ti.i32):
    """Cell coordinates of point x, clamped to the grid."""
    cx = ti.cast(ti.floor((x[0] - origin[0]) * inv_h), ti.i32)
    cy = ti.cast(ti.floor((x[1] - origin[1]) * inv_h), ti.i32)
    return ti.math.clamp(cx, 0, nx - 1), ti.math.clamp(cy, 0, ny - 1)


@kernel
def bin_particles(pos: ti.template(), kind: ti.template(), origin: ti.math.vec2, inv_h: float,
                  nx: ti.i32, ny: ti.i32, cell_start: ti.template(), cell_ids: ti.template()):
    """Counting sort of active particles into cells (serial, deterministic)."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        for c in range(nx * ny + 1):
            cell_start[c] = 0
        for i in range(pos.shape[0]):
            if kind[i] != DEACTIVATED:
                cx, cy = cell_xy(pos[i], origin, inv_h, nx, ny)
                cell_start[cy * nx + cx + 1] += 1
        for c in range(nx * ny):
            cell_start[c + 1] += cell_start[c]
        # cell_start[c] is now the first slot of cell c; fill in particle order
        for m in range(nx * ny):
            c = nx * ny - m
            cell_start[c] = cell_start[c - 1]
        for i in range(pos.shape[0]):
            if kind[i] != DEACTIVATED:
                cx, cy = cell_xy(pos[i], origin, inv_h, nx, ny)
                c = cy * nx + cx + 1
                cell_ids[cell_start[c]] = i
                cell_start[c] += 1
        cell_start[0] = 0


@ti.func
def walk_cells(i, pos, origin, inv_h, nx: ti.i32, ny: ti.i32, cell_start, cell_ids, r_list, nbr, k0: ti.i32,
               write: ti.template(), trash: ti.i32, limit: ti.i32) -> ti.i32:
    """Visit the 3x3 cells around particle i in a fixed order (rows dy = -1, 0, 1, each from
    dx = -1 to 1); count the j != i within r_list and, with ``write``, store the first ``limit``
    of them at nbr[k0], nbr[k0 + 1], ...  The three cells of a row are consecutive in the cell
    numbering, so their particles are one run of cell_ids: one loop per row, not per cell."""
    n = 0
    cx, cy = cell_xy(pos[i], origin, inv_h, nx, ny)
    x_lo, x_hi = ti.max(cx - 1, 0), ti.min(cx + 1, nx - 1)
    for dy in range(-1, 2):
        uy = cy + dy
        if 0 <= uy < ny:
            for s in range(cell_start[uy * nx + x_lo], cell_start[uy * nx + x_hi + 1]):
                j = cell_ids[s]
                x_ij = pos[j] - pos[i]
                ok = j != i and x_ij.dot(x_ij) < r_list * r_list
                if ti.static(write):
                    # branchless store: a rejected j goes to the spare last slot, which no
                    # list uses (capacity > total); a branchy store measured 3x the count pass
                    nbr[ti.select(ok and n < limit, k0 + n, trash)] = j
                n += ti.cast(ok, ti.i32)  # branchless count: a branchy list fill measured 2.5x slower
    return n


@kernel
def fill_strided(pos: ti.template(), kind: ti.template(), origin: ti.math.vec2, inv_h: float,
                 nx: ti.i32, ny: ti.i32, cell_start: ti.template(), cell_ids: ti.template(),
                 r_list: float, stride: ti.i32, scratch: ti.template(), count: ti.template(),
                 pos_ref: ti.template()):
    """One walk that counts and stores: the neighbours of i go to scratch[i stride :], at most
    ``stride`` of them (count[i] is the true count, so an overflow shows); remember x_i."""
    for i in pos:
        pos_ref[i] = pos[i]
        n = 0
        if kind[i] == FLUID or kind[i] == WALL:
            n = walk_cells(i, pos, origin, inv_h, nx, ny, cell_start, cell_ids, r_list, scratch, i * stride,
                           True, scratch.shape[0] - 1, stride)
        count[i] = n


@kernel
def compact_strided(scratch: ti.template(), stride: ti.i32, count: ti.template(), start: ti.template(),
                    nbr: ti.template()):
    """nbr[start[i] :] = the count[i] neighbours fill_strided left at scratch[i stride :]."""
    for i in count:
        for m in range(count[i]):
            nbr[start[i] + m] = scratch[i * stride + m]


@kernel
def scan_compact(scratch: ti.template(), stride: ti.i32, count: ti.template(), start: ti.template(),
                 nbr: ti.template()) -> ti.math.ivec2:
    """start[i] = sum_{k<i} count[k] (serial), start[N] = the total, and then ``compact_strided`` in the
    same kernel: nbr = the rows packed, where every row fits the stride and the total fits nbr with
    its spare slot (else nbr is left as it was); returns (total, max count).  One instance to
    compile and one launch instead of two (with ``filter_scan_compact`` the list kernels' first
    calls went 0.40 -> 0.33 s: benchmarks/results/speed/FINDINGS_startup.md, second sitting).
    The serial scan is written out here and in ``filter_scan_compact``, not shared through a
    ti.func, so that each kernel's code stays what was measured bit for bit."""
    total = 0
    most = 0
    ti.loop_config(serialize=True)
    for _ in range(1):
        start[0] = 0
        for i in range(count.shape[0]):
            start[i + 1] = start[i] + count[i]
            most = ti.max(most, count[i])
        total = start[count.shape[0]]
    for i in count:
        if most <= stride and total < nbr.shape[0]:
            for m in range(count[i]):
                nbr[start[i] + m] = scratch[i * stride + m]
    return ti.math.ivec2(total, most)


@kernel
def filter_scan_compact(pos_ref: ti.template(), start: ti.template(), nbr: ti.template(), r_short: float,
                        stride: ti.i32, scratch: ti.template(), count: ti.template(), start_cut: ti.template(),
                        nbr_cut: ti.template()) -> ti.i32:
    """A list cut from another, in its order (the short list from the full one, the close list from
    the short one), in one kernel: the j of i's row within r_short at the build's positions (pos_ref)
    go to scratch[i stride :] (at most the row's length, so they fit whenever the full list did),
    count[i] = their number, start_cut its scan, and the rows are packed into nbr_cut
    (``compact_strided``) where the total fits it with its spare slot (else nbr_cut is left as it
    was: start_cut and the scratch rows hold the cut); returns the total.  (Three kernels before,
    filter, scan and pack: three instances to compile for each cut list.)"""
    for i in count:
        n = 0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            x_ij = pos_ref[j] - pos_ref[i]
            ok = x_ij.dot(x_ij) < r_short * r_short
            scratch[ti.select(ok, i * stride + n, scratch.shape[0] - 1)] = j  # branchless, as walk_cells
            n += ti.cast(ok, ti.i32)
        count[i] = n
    total = 0
    ti.loop_config(serialize=True)
    for _ in range(1):
        start_cut[0] = 0
        for i in range(count.shape[0]):
            start_cut[i + 1] = start_cut[i] + count[i]
        total = start_cut[count.shape[0]]
    for i in count:
        if total < nbr_cut.shape[0]:
            for m in range(count[i]):
                nbr_cut[start_cut[i] + m] = scratch[i * stride + m]
    return total


@kernel
def fill_neighbours(pos: ti.template(), kind: ti.template(), origin: ti.math.vec2, inv_h: float,
                    nx: ti.i32, ny: ti.i32, cell_start: ti.template(), cell_ids: ti.template(),
                    r_list: float, start: ti.template(), nbr: ti.template(), pos_ref: ti.template()):
    """Write the neighbours of i into nbr[start[i]:start[i+1]] and remember x_i."""
    for i in pos:
        pos_ref[i] = pos[i]
        if kind[i] == FLUID or kind[i] == WALL:
            walk_cells(i, pos, origin, inv_h, nx, ny, cell_start, cell_ids, r_list, nbr, start[i], True,
                       nbr.shape[0] - 1, start[i + 1] - start[i])


@kernel
def lead_positions(pos: ti.template(), vel: ti.template(), t_lead: float, cap: float, out: ti.template()):
    """out_i = x_i + t_lead u_i, the shift shortened to ``cap`` (m) where it is longer: where each
    particle is expected t_lead (s) on (the build's reference, module docstring)."""
    for i in pos:
        s = t_lead * vel[i]
        n = s.norm()
        if n > cap:
            s *= cap / n
        out[i] = pos[i] + s


@kernel
def max_displacement(pos: ti.template(), pos_ref: ti.template(), kind: ti.template()) -> float:
    """Largest distance (m) of any active particle from its reference (its place at the last
    build, led by its velocity: module docstring).  A parallel loop: a serial one with the max in
    a register took 0.048 against 0.076 ms at the paper's size on one CPU thread, but would run on
    one thread of a GPU too, three times a step."""
    d2 = 0.0
    for i in pos:
        if kind[i] != DEACTIVATED:
            x = pos[i] - pos_ref[i]
            ti.atomic_max(d2, x.dot(x))  # max is order-independent: deterministic
    return ti.sqrt(d2)


class NeighbourList:
    """Cell grid plus CSR Verlet list over a fixed grid box.

    ``origin`` and ``extent`` (m) bound the grid; particles outside are
    clamped into the border cells (still correct, only slower; the health
    checks deactivate particles that leave the domain).
    """

    def __init__(self, n: int, r_list: float, skin: float, origin, extent, capacity_per_particle: int = 80,
                 r_short: float | None = None, r_close: float | None = None):
        real = backend.real()
        self.n = n
        self.r_list = float(r_list)  # m
        self.skin = float(skin)  # m
        self.h = self.r_list  # cell size (m): a 3x3 block covers r_list
        self.origin = np.asarray(origin, dtype=np.float64)
        ext = np.asarray(extent, dtype=np.float64)
        self.nx = max(1, int(np.ceil(ext[0] / self.h)))
        self.ny = max(1, int(np.ceil(ext[1] / self.h)))
        self.cell_start = ti.field(ti.i32, self.nx * self.ny + 1)
        self.cell_ids = ti.field(ti.i32, n)
        self.count = ti.field(ti.i32, n)
        self.start = ti.field(ti.i32, n + 1)
        self.capacity = max(1, n * capacity_per_particle)
        self.nbr = ti.field(ti.i32, self.capacity)
        self.stride = capacity_per_particle  # slots per particle of the one-walk build's rows
        self.scratch = ti.field(ti.i32, n * self.stride + 1)
        self.pos_ref = ti.Vector.field(2, real, n)
        self.pos_lead = ti.Vector.field(2, real, n)
        # the short list: the same rows cut to r_short (m), for the stages of short reach
        self.r_short = float(r_short) if r_short is not None and r_short < self.r_list else None
        if self.r_short is not None:
            self.count_s = ti.field(ti.i32, n)
            self.start_s = ti.field(ti.i32, n + 1)
            self.capacity_s = max(1, n * capacity_per_particle // 2)
            self.nbr_s = ti.field(ti.i32, self.capacity_s)
        # the close list: the short rows cut again to r_close (m), for the collision (a radius of half a
        # spacing: on a lattice its pairs within r_close + skin are few or none)
        self.r_close = (float(r_close) if r_close is not None and self.r_short is not None and r_close < self.r_short
                        else None)
        if self.r_close is not None:
            self.count_c = ti.field(ti.i32, n)
            self.start_c = ti.field(ti.i32, n + 1)
            self.capacity_c = max(1, n * 4)
            self.nbr_c = ti.field(ti.i32, self.capacity_c)
        self.builds = 0
        self.total = 0
        self.stale = False  # set when a particle was deactivated: the next update rebuilds

    def _grid_args(self):
        return (ti.math.vec2(*self.origin), 1.0 / self.h, self.nx, self.ny, self.cell_start, self.cell_ids)

    def build(self, pos, kind, vel=None, dt: float = 0.0) -> None:
        """Rebuild the list at the current positions, led by vel over dt (s) where given (module
        docstring): one walk of the cells into fixed-stride
        rows (``fill_strided``), then packed into CSR; where a particle has more neighbours than
        the stride, the two-walk build (count, then fill) for this once and a wider stride from then
        on.  Both give the same lists in the same order."""
        if vel is not None:  # dt = 0 (the first build): the lead kernel compiles, the list is built at x
            lead_positions(pos, vel, LEAD_STEPS * dt, LEAD_CAP * self.skin, self.pos_lead)
            pos = self.pos_lead
        bin_particles(pos, kind, *self._grid_args())
        fill_strided(pos, kind, *self._grid_args(), self.r_list, self.stride, self.scratch, self.count,
                     self.pos_ref)
        # the scan, and the rows packed where they fit (else the wider list or the slow path below)
        total, most = (int(v) for v in scan_compact(self.scratch, self.stride, self.count, self.start, self.nbr))
        self.total = total
        packed = most <= self.stride and self.total < self.capacity
        if self.total >= self.capacity:  # one spare slot: fill_neighbours' trash
            self.capacity = int(self.total * 1.25) + 1
            self.nbr = ti.field(ti.i32, self.capacity)  # new field: kernels recompile once
        if not packed and most <= self.stride:  # the rows fit the stride, not the old list: into the grown one
            compact_strided(self.scratch, self.stride, self.count, self.start, self.nbr)
        elif not packed:  # a row wider than the stride: the two-walk build, and a wider stride from now on
            fill_neighbours(pos, kind, *self._grid_args(), self.r_list, self.start, self.nbr, self.pos_ref)
            self._widen(most)
        self._build_short()
        self.builds += 1
        self.stale = False

    def _widen(self, most: int) -> None:
        """Scratch rows wide enough for ``most`` neighbours, and a margin."""
        self.stride = int(most * 1.25) + 1
        self.scratch = ti.field(ti.i32, self.n * self.stride + 1)  # one spare slot: the trash

    def _build_short(self) -> None:
        """The short list from the long one and the close list from the short one (``filter_scan_compact``,
        through the free scratch rows)."""
        if self.r_short is None:
            return
        self.capacity_s, self.nbr_s = self._cut(self.start, self.nbr, self.r_short, self.count_s, self.start_s,
                                                self.capacity_s, self.nbr_s)
        if self.r_close is not None:
            self.capacity_c, self.nbr_c = self._cut(self.start_s, self.nbr_s, self.r_close, self.count_c,
                                                    self.start_c, self.capacity_c, self.nbr_c)

    def _cut(self, start, nbr, r_cut: float, count, start_cut, capacity: int, nbr_cut):
        """Rows (start_cut, nbr_cut) = the rows (start, nbr) cut to r_cut at the build's positions, in
        their order; returns the cut list's (capacity, nbr), grown where it did not fit.  (One walk
        of the full list writing both cuts measured slower: 3.8 against 2.2 + 0.8 ms a build on the
        paper preset.)"""
        total = int(filter_scan_compact(self.pos_ref, start, nbr, r_cut, self.stride, self.scratch, count, start_cut,
                                        nbr_cut))
        if total >= capacity:  # not packed: a wider list, and the rows packed into it from the scratch
            capacity = int(total * 1.25) + 1
            nbr_cut = ti.field(ti.i32, capacity)
            compact_strided(self.scratch, self.stride, count, start_cut, nbr_cut)
        return capacity, nbr_cut

    def within(self, r: float):
        """(start, nbr) of a list that holds every neighbour within r (m) while the list is valid:
        the close one or the short one where r + skin fits its radius, else the full one.  The short
        rows are the full rows cut, and the close rows the short ones cut, in the same order, so a
        stage's sums come out the same bit for bit.  The radii are products of l0 and their
        multiples, so a stage's r + skin can exceed the radius it equals by round-off (2.1 l0 + 0.3 l0
        against 2.4 l0 at l0 = 2 mm: 0.0048000000000000004 > 0.0048, and the full list, three times the
        bytes, was walked): the test allows RADIUS_ROUNDOFF of the radius."""
        if self.r_close is not None and r + self.skin <= self.r_close * (1.0 + RADIUS_ROUNDOFF):
            return self.start_c, self.nbr_c
        if self.r_short is not None and r + self.skin <= self.r_short * (1.0 + RADIUS_ROUNDOFF):
            return self.start_s, self.nbr_s
        return self.start, self.nbr

    def update(self, pos, kind, vel=None, dt: float = 0.0) -> bool:
        """Rebuild if some particle is more than skin/2 from its reference (its position at the
        last build, plus the lead where vel and dt were given: module docstring), or the list is
        stale (a particle was deactivated and must leave every list)."""
        if self.builds == 0 or self.stale or 2.0 * max_displacement(pos, self.pos_ref, kind) >= self.skin:
            self.build(pos, kind, vel, dt)
            return True
        return False

    def dump(self) -> dict:
        """The list as arrays (checkpoints): a resumed run continues with the same list, bit for bit."""
        return {"nl_start": self.start.to_numpy(), "nl_nbr": self.nbr.to_numpy()[: self.total],
                "nl_pos_ref": self.pos_ref.to_numpy(), "nl_builds": self.builds, "nl_stale": self.stale}

    def restore(self, data: dict) -> None:
        """Inverse of ``dump``."""
        self.total = int(data["nl_start"][-1])
        if self.total >= self.capacity:  # one spare slot (fill_neighbours)
            self.capacity = int(self.total * 1.25) + 1
            self.nbr = ti.field(ti.i32, self.capacity)
        self.start.from_numpy(data["nl_start"].astype(np.int32))
        nbr = np.zeros(self.capacity, dtype=np.int32)
        nbr[: self.total] = data["nl_nbr"]
        self.nbr.from_numpy(nbr)
        self.pos_ref.from_numpy(data["nl_pos_ref"].astype(self.pos_ref.to_numpy().dtype))
        self.builds = int(data["nl_builds"])
        self.stale = bool(data["nl_stale"])
        most = int(np.diff(data["nl_start"]).max()) if self.n > 0 else 0
        if most > self.stride:  # the short filter runs through the scratch rows: each list must fit one
            self._widen(most)
        self._build_short()

    def host_lists(self) -> list[np.ndarray]:
        """The lists as numpy arrays (for tests)."""
        start = self.start.to_numpy()
        nbr = self.nbr.to_numpy()
        return [nbr[start[i]:start[i + 1]] for i in range(self.n)]
