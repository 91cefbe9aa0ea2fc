"""Guarantees, checked after every step and counted: no fish point inside an obstacle, under the sea bed or out of
the water; no two bodies overlapping deeper than a small tolerance.

The fish points are the 17 midline points of the pose (`fishmotion.skeleton.pose_points`: head tip, 15 joints,
tail tip). A body is the midline with its cross-section's larger half axis (half width or half height) around
each point; two bodies overlap where the midlines come closer than the sum of those radii.

Cost: one pose of every fish (`fishmotion.skeleton.pose_now`, cheaper than choosing whom to pose). A fish is
measured against the world only when its last measured clearance, less how far its points have moved since, could
have fallen near the exact range (the world is fixed, clearance 1-Lipschitz); then its points only where
they could touch something — every midline point lies within one body length of the head tip (the spine is
inextensible) and clearance is 1-Lipschitz, so a fish whose head has more than a body length and exact_m of
water around it lies farther than exact_m from the world; of a fish measured point by point, only the points
that the others' clearances leave a chance of being its nearest. Every body surface point lies within a reach of the
middle midline point, so a pair is measured only where the middle points are within the two reaches and exact_m
(gaps wider than that are reported as inf), group by group of points, then point by point. Those pairs come
from a list of the pairs within that distance and LISTED more, made from the 27 cells around each middle point
in a uniform grid of them (O(N)), and made again only once some middle point has moved half of LISTED: until
then no pair missing from it can have come near enough. Each pair is measured once for both fish.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from ..kernels import PARALLEL_MIN_FISH, serial_and_parallel
from ..play import start_motion
from ..simulation import Simulation
from ..skeleton import pose_now, pose_points
from ..state import FishState, heading_rotation
from .sense import ROUNDING_M, build_grid, cells_around, grid_cell_size
from .world import CONSTRAINT_NAMES, _clearance_many, clearance_near

MID = 8  # the middle of the 17 midline points
# Clearances and body gaps are measured exactly up to at least this (`Guard.exact_m`, larger where fish move
# farther in a step); a fish with nothing nearer reads inf, and most pairs end at the middle-point test.
GAP_EXACT_M = 0.05
STEP_REACH_SPEEDS = (1.0, 2.0)  # × cruising speed: the speeds motions are started from when measuring step_reach
# step_reach is measured from straight poses at those speeds; a motion started from another pose can exceed it (a
# C-turn started during a C-turn: 1.10×, an L-turn then a C-turn 1.04×, as a review measured): whatever relies on
# it as a bound uses this many step reaches
REACH_MARGIN = 1.5


# Pairs of fish are listed this fraction of the pair reach farther than they can matter, and listed again once some
# middle point has moved half that: larger lists, listed less often
LISTED = 0.2
GROUP = 2  # the midline points in groups of 2·GROUP + 1 around every 2·GROUP-th point, for the pair test
GROUP_CENTRES = np.arange(GROUP, 17, 2 * GROUP)  # 2, 6, 10, 14: points 0-4, 4-8, 8-12, 12-16


@numba.njit(cache=True, inline="always")
def _gap_of_bodies(points, f, o, sf, so, radius, reach, best_a, best_b):
    """(best_a, best_b), each lowered to the smallest surface gap between the bodies of fish f and o (species sf,
    so) where that is below it, summed as fish f and as fish o reckon it (each in its own order: the two may
    differ in the last bit). Group by group of points (`GROUP`), and point by point only where two groups lie
    within their reaches and the larger best (a pair no nearer cannot lower either)."""
    for gf in range(reach.shape[1] - 1):
        cf = GROUP + 2 * GROUP * gf
        for go in range(reach.shape[1] - 1):
            co = GROUP + 2 * GROUP * go
            dx = points[f, cf, 0] - points[o, co, 0]
            dy = points[f, cf, 1] - points[o, co, 1]
            dz = points[f, cf, 2] - points[o, co, 2]
            r = reach[sf, 1 + gf] + reach[so, 1 + go] + max(best_a, best_b)
            if dx * dx + dy * dy + dz * dz >= r * r:
                continue  # these two groups lie farther apart than the gap found so far
            for p in range(cf - GROUP, cf + GROUP + 1):
                for t in range(co - GROUP, co + GROUP + 1):
                    dx = points[f, p, 0] - points[o, t, 0]
                    dy = points[f, p, 1] - points[o, t, 1]
                    dz = points[f, p, 2] - points[o, t, 2]
                    d2 = dx * dx + dy * dy + dz * dz
                    r = max(best_a, best_b) + radius[sf, p] + radius[so, t]
                    if d2 >= r * r:
                        continue  # no nearer than the best gap: no square root
                    d = np.sqrt(d2)
                    best_a = min(best_a, d - radius[sf, p] - radius[so, t])
                    best_b = min(best_b, d - radius[so, t] - radius[sf, p])
    return best_a, best_b


@numba.njit(cache=True)
def _listed_gaps(pairs, ids, slot, points, species, radius, reach, exact, out):
    """out[k] = the smallest surface gap between fish ids[k] and the fish it is listed in a pair with (pairs
    (P, 2)), as fish ids[k] reckons it (`_gap_of_bodies`), where below exact (else inf); points (N, 17, 3).
    radius (S, 17) per species; reach (S, 1 + groups): column 0 the farthest any body surface point lies from
    the middle point, then the same from each group's centre point for the points of that group (the spine is
    inextensible: no farther than their arc length). Two fish whose middle points lie farther apart than their
    reaches and the gap found so far cannot come nearer. slot (N,) −1 on entry and on return."""
    for k in range(ids.shape[0]):
        slot[ids[k]] = k
        out[k] = exact  # no pair farther apart is measured
    for p in range(pairs.shape[0]):
        for side in range(2):
            f, o = pairs[p, side], pairs[p, 1 - side]
            k = slot[f]
            if k < 0:
                continue
            sf, so = species[f], species[o]
            d2 = (points[f, MID, 0] - points[o, MID, 0]) ** 2 + (points[f, MID, 1] - points[o, MID, 1]) ** 2 + \
                (points[f, MID, 2] - points[o, MID, 2]) ** 2
            r = reach[sf, 0] + reach[so, 0] + out[k]
            if d2 < r * r:
                out[k] = _gap_of_bodies(points, f, o, sf, so, radius, reach, out[k], out[k])[0]
    for k in range(ids.shape[0]):
        slot[ids[k]] = -1
        if out[k] >= exact:
            out[k] = np.inf


@numba.njit(cache=True)
def _list_pairs(order, species, mids, reach, g_start, g_cell, g_dims, listed, pairs):
    """Every pair (f, o) of fish, f before o in the grid's order, whose middle points lie within their reaches and
    listed m, into pairs (capacity, 2); returns how many there are (more than the capacity: call again with room).
    The grid g_* of the middle points, its cells at least that far; species (N,) and mids (N, 3) in its order."""
    n_pairs = 0
    for qf in range(order.shape[0]):
        sf = species[qf]
        i0, i1, j0, j1, k0, k1 = cells_around(mids[qf, 0], mids[qf, 1], mids[qf, 2], g_cell, g_dims)
        for i in range(i0, i1):
            for j in range(j0, j1):
                c = (i * g_dims[1] + j) * g_dims[2]
                for q in range(max(g_start[c + k0], qf + 1), g_start[c + k1]):
                    d2 = (mids[qf, 0] - mids[q, 0]) ** 2 + (mids[qf, 1] - mids[q, 1]) ** 2 + \
                        (mids[qf, 2] - mids[q, 2]) ** 2
                    r = reach[sf, 0] + reach[species[q], 0] + listed
                    if d2 < r * r:
                        if n_pairs < pairs.shape[0]:
                            pairs[n_pairs, 0], pairs[n_pairs, 1] = order[qf], order[q]
                        n_pairs += 1
    return n_pairs


def _pair_gaps(pairs, points, species, radius, reach, exact, gap_a, gap_b):
    """gap_a[k] and gap_b[k]: the smallest surface gap between the bodies of pairs[k] = (f, o) as `_body_gaps`
    sums it for fish f and for fish o (in each one's order, so bitwise its values), where below exact (else
    exact). The same tests as `_body_gaps`: middle points, then groups, then points."""
    for k in numba.prange(pairs.shape[0]):
        f, o = pairs[k, 0], pairs[k, 1]
        sf, so = species[f], species[o]
        best_a = best_b = exact
        dx = points[f, MID, 0] - points[o, MID, 0]
        dy = points[f, MID, 1] - points[o, MID, 1]
        dz = points[f, MID, 2] - points[o, MID, 2]
        r = reach[sf, 0] + reach[so, 0] + exact
        if dx * dx + dy * dy + dz * dz < r * r:
            best_a, best_b = _gap_of_bodies(points, f, o, sf, so, radius, reach, exact, exact)
        gap_a[k], gap_b[k] = best_a, best_b


_pair_gaps_serial, _pair_gaps_parallel = serial_and_parallel(_pair_gaps)


@numba.njit(cache=True)
def _gather_gaps(pairs, gap_a, gap_b, exact, out):
    """out[f] = the smallest of fish f's pair gaps, where below exact (else inf)."""
    out[:] = exact
    for k in range(pairs.shape[0]):
        f, o = pairs[k, 0], pairs[k, 1]
        out[f] = min(out[f], gap_a[k])
        out[o] = min(out[o], gap_b[k])
    for f in range(out.shape[0]):
        if out[f] >= exact:
            out[f] = np.inf


@numba.njit(cache=True, inline="always")
def _moved(now, before, listed, f, mids, drift):
    """The farthest any midline point of fish f lies in now (N, 17, 3) from where it lay in before; mids[f] its
    middle point now, and drift[f] how far that lies from listed[f] (N, 3)."""
    far = 0.0
    for p in range(now.shape[1]):
        d = (now[f, p, 0] - before[f, p, 0]) ** 2 + (now[f, p, 1] - before[f, p, 1]) ** 2 + \
            (now[f, p, 2] - before[f, p, 2]) ** 2
        far = max(far, d)
    for a in range(3):
        mids[f, a] = now[f, MID, a]
    drift[f] = np.sqrt((mids[f, 0] - listed[f, 0]) ** 2 + (mids[f, 1] - listed[f, 1]) ** 2 +
                       (mids[f, 2] - listed[f, 2]) ** 2)
    return np.sqrt(far)


@numba.njit(cache=True, inline="always")
def _nearest_point(points, f, arc, head, head_kind, size, heights, bed, kind, center, half, n_cell, n_dims,
                   n_start, n_items):
    """(clearance, CONSTRAINT kind) of the midline point of fish f (points (N, 17, 3)) nearest the world, the first
    of equals as argmin picks it, given its head's (point 0); arc (17,) m each point's arc length from the head.
    Clearance is 1-Lipschitz and the spine inextensible, so point q is no nearer than c − |arc[q] − arc[p]| for
    any point p measured at c: a point whose bound exceeds the nearest so far (by more than rounding) is not
    measured. The tail first, as the farther end often bounds the body (~25 % fewer points at 10k fish)."""
    last = points.shape[1] - 1
    tail, tail_kind = clearance_near(points[f, last, 0], points[f, last, 1], points[f, last, 2], size, heights,
                                     bed, kind, center, half, n_cell, n_dims, n_start, n_items)
    best, w = head, head_kind
    ahead, behind = head, tail - arc[last]  # the best of c + arc[p] over the points measured before, c − arc after
    for p in range(1, last):
        if max(ahead - arc[p], behind + arc[p]) > min(best, tail) + ROUNDING_M:
            continue
        c, k = clearance_near(points[f, p, 0], points[f, p, 1], points[f, p, 2], size, heights, bed, kind, center,
                              half, n_cell, n_dims, n_start, n_items)
        if c < best:  # the first of equals
            best, w = c, k
        ahead = max(ahead, c + arc[p])
    if tail < best:  # the last point, so the nearest only where nearer than every other
        best, w = tail, tail_kind
    return best, w


def _measure_world(points, before, listed, species, arc, length, recheck, everyone, exact, size, heights, bed,
                   kind, center, half, n_cell, n_dims, n_start, n_items, bound, clearance, what, head, mids, drift):
    """Per fish f of points (N, 17, 3), species (N,): bound[f] (a lower bound on its clearance to the world)
    lowered by how far its points moved since before (N, 17, 3) (`_moved`, which also gives mids and drift from
    listed, in the same pass over the points); where that falls below recheck (S,) (or everyone), its head
    measured: head[f] = the head's clearance less the length (S,) (inf where not measured), a bound on every
    point's; where the head is within length and exact, its nearest point (`_nearest_point`, arc
    (S, 17)): clearance[f] and what[f] its CONSTRAINT kind, else inf and −1. bound[f] the best of these."""
    for f in numba.prange(points.shape[0]):
        s = species[f]
        b = bound[f] - _moved(points, before, listed, f, mids, drift)
        head[f], clearance[f], what[f] = np.inf, np.inf, -1
        if b < recheck[s] or everyone:
            c, k = clearance_near(points[f, 0, 0], points[f, 0, 1], points[f, 0, 2], size, heights, bed, kind,
                                  center, half, n_cell, n_dims, n_start, n_items)
            b = head[f] = c - length[s]
            if c < length[s] + exact:  # some point may be within exact
                b, w = _nearest_point(points, f, arc[s], c, k, size, heights, bed, kind, center, half, n_cell,
                                      n_dims, n_start, n_items)
                clearance[f], what[f] = b, w
        bound[f] = b


_measure_world_serial, _measure_world_parallel = serial_and_parallel(_measure_world)


_STEP_REACH = {}


def step_reach(table, library, dt) -> np.ndarray:
    """(S,) m: the farthest any midline point of a fish of each species moves in one step of dt, measured by
    playing every motion of the library (C-turns at 180°), started at STEP_REACH_SPEEDS × cruising speed, through
    3 s. The fastest is the tail tip as a C-turn sets off (eel at twice cruising speed: ~28 mm in 5 ms, trout
    ~15 mm). Cached per species, motions and dt."""
    key = (tuple(s.name for s in table.species), tuple(library.names), round(float(dt), 12))
    if key not in _STEP_REACH:
        n_s, n_m, n_v = len(table.species), len(library.names), len(STEP_REACH_SPEEDS)
        k = n_s * n_m * n_v
        species = np.repeat(np.arange(n_s), n_m * n_v)
        motion = np.tile(np.repeat(np.arange(n_m), n_v), n_s)
        speed = np.tile(STEP_REACH_SPEEDS, n_s * n_m) * table.cruise_speed_mps[species]
        state = FishState(species=species, position=np.arange(k)[:, None] * np.array([10.0, 0.0, 0.0]),
                          rotation=heading_rotation(np.zeros(k)), speed=speed, phase=np.zeros(k))
        sim = Simulation(table, library, state)
        for m, name in enumerate(library.names):
            extra = {"angle": np.full(k, 180.0)} if name == "c-turn" else {}
            start_motion(library, table, state, motion == m, m, skip_lead_in=True, **extra)
        before = pose_now(table, library, state).copy()
        farthest = np.zeros(k)
        for _ in range(int(np.ceil(3.0 / dt))):
            sim.step(dt)
            now = pose_now(table, library, state)
            farthest = np.maximum(farthest, np.linalg.norm(now - before, axis=2).max(axis=1))
            before[:] = now
        _STEP_REACH[key] = np.array([farthest[species == s].max() for s in range(n_s)])
    return _STEP_REACH[key]


@dataclass
class Guard:
    """The after-step check. Counts (fish, step) violations by kind; keeps the smallest clearances seen."""

    world: object
    table: object
    library: object
    radius: np.ndarray  # (S, 17) m, body radius at each midline point per species
    # (S, 1 + groups) m: the arc length from the middle point to the farther end plus the widest radius, then the
    # same from each point group's centre over its group (`_body_gaps`)
    reach: np.ndarray
    tolerance: float
    arc: np.ndarray = None  # (S, 17) m, each midline point's arc length from the head tip
    violations: dict = field(default_factory=lambda: {k: 0 for k in (*CONSTRAINT_NAMES, "overlap")})
    smallest_clearance: float = np.inf  # m, midline point to the world
    clearance_bound: bool = False  # smallest_clearance is a bound (no body came near enough to be measured)
    smallest_gap: float = np.inf  # m, body surface to body surface (inf: none came within exact_m)
    first: list = field(default_factory=list)  # (time, fish, kind) of the first few violations, for reports
    checked_steps: int = 0
    # per fish after the last step (what the guard rail senses of its own body): smallest clearance of its
    # midline points to the world and smallest gap between its body and another's; inf where the fish was not
    # measured (nothing nearer than exact_m)
    body_clearance: np.ndarray = None
    body_gap: np.ndarray = None
    points: np.ndarray = None  # (N, 17, 3) the midline points checked last, their middle points (N, 3) and grid
    spare: np.ndarray = None  # (N, 17, 3) the points checked before, overwritten by the next check's
    mids: np.ndarray = None
    mid_grid: object = None  # the grid of the middle points at the last listing of pairs (its arrays reused)
    # (S,) m, the farthest a midline point of each species moves in a step (`step_reach`), and the distance below
    # which clearances and gaps are measured exactly: a gap that first reads finite is two steps from closing
    step_reach: np.ndarray = None
    exact_m: float = GAP_EXACT_M
    world_bound: np.ndarray = None  # (N,) m, a lower bound on each fish's body clearance to the world now
    pair_gap: np.ndarray = None  # (P,) m, the body gap of each of pairs as checked last (exact_m: no nearer)
    pairs: np.ndarray = None  # (P, 2) the pairs of fish that may come within exact_m (`_list_pairs`), listed when
    listed_mids: np.ndarray = None  # the middle points were these (N, 3)
    pair_room: np.ndarray = None  # the array pairs is the start of
    slot: np.ndarray = None  # (N,) −1: scratch of `gaps_if`

    @classmethod
    def of(cls, world, table, library, tolerance):
        radius = np.array([np.maximum(s.half_width, s.half_height) for s in table.species]) * \
            table.length_m[:, None]
        n_s = len(table.species)
        rest = pose_points(table, np.arange(n_s), np.zeros((n_s, 3)), np.tile(np.eye(3), (n_s, 1, 1)),
                           np.zeros(n_s), np.zeros(n_s), np.zeros((n_s, 17)))
        arc = np.concatenate([np.zeros((n_s, 1)), np.linalg.norm(np.diff(rest, axis=1), axis=2).cumsum(1)], 1)
        # the spine is inextensible: every point lies within its arc length of the middle point
        mid_reach = np.maximum(arc[:, MID], arc[:, -1] - arc[:, MID]) + radius.max(axis=1)
        groups = [np.maximum(arc[:, c] - arc[:, c - GROUP], arc[:, c + GROUP] - arc[:, c]) +
                  radius[:, c - GROUP:c + GROUP + 1].max(axis=1) for c in GROUP_CENTRES]
        reach = np.ascontiguousarray(np.stack([mid_reach, *groups], axis=1))
        return cls(world, table, library, radius, reach, tolerance, arc=np.ascontiguousarray(arc))

    @property
    def total(self) -> int:
        return sum(self.violations.values())

    def __call__(self, sim, dt) -> None:
        st = sim.state
        world = self.world
        if self.step_reach is None:
            self.step_reach = step_reach(self.table, self.library, dt)
            self.exact_m = max(GAP_EXACT_M, 5.0 * float(self.step_reach.max()))
        self.checked_steps += 1
        n = st.n
        # into the array of the check before last: a fresh 40 MB array for 100k fish costs as much as the pose
        spare = self.spare if self.spare is not None and self.spare.shape == (n, 17, 3) else None
        points = sim.posed = pose_now(self.table, self.library, st, out=spare)  # a frame now need not pose again
        before = self.points
        if before is None or before.shape != points.shape:  # every fish measured, the pairs listed
            self.world_bound, self.pairs, self.listed_mids = np.full(n, -np.inf), None, np.zeros((n, 3))
            before = points  # (none has moved: the bounds are −inf)
        # The world is fixed and clearance is 1-Lipschitz, so a body clearance measured some steps ago, less how far
        # the fish's points have moved since, bounds it now: a fish is measured only once that bound falls below
        # recheck (nearer, its clearance is what the rail senses; farther, the rail reads inf as before). Until some
        # fish has come that near (below the recheck of every species present: the first test spares gathering
        # them), all are measured, so the smallest clearance stays exact.
        recheck = self.exact_m + 2.0 * REACH_MARGIN * self.step_reach
        everyone = self.smallest_clearance >= recheck.min() and self.smallest_clearance >= recheck[st.species].min()
        self.body_clearance, what, head = np.empty(n), np.empty(n, np.int64), np.empty(n)
        mids, drift = np.empty((n, 3)), np.empty(n)
        (_measure_world_parallel if n >= PARALLEL_MIN_FISH else _measure_world_serial)(
            points, before, self.listed_mids, st.species, self.arc, self.table.length_m, recheck, everyone,
            self.exact_m, *world.arrays, *world.near, self.world_bound, self.body_clearance, what, head, mids, drift)
        nearest = float(self.body_clearance.min(initial=np.inf))
        # where no body was measured no point can be nearer the world than a head's clearance less the length
        seen = nearest if nearest < np.inf else float(head.min(initial=np.inf))
        if seen < self.smallest_clearance:
            self.smallest_clearance, self.clearance_bound = seen, nearest == np.inf
        self._count_world(st, what)
        self.spare, self.points, self.mids = self.points, points, mids
        # a pair can be nearer than exact_m only if its middle points are within their reaches + exact_m; the pairs
        # within that + listed are listed, and stay so until some middle point has moved listed / 2 (no pair came
        # nearer by listed since): a grid query per fish only every few steps (~6 at 10k trout), each pair once
        listed = LISTED * self.pair_reach
        if self.pairs is None or drift.max(initial=0.0) > 0.5 * listed:
            self._list_pairs(st.species, listed)
        parallel = len(self.pairs) >= PARALLEL_MIN_FISH
        gap_a, gap_b = np.empty(len(self.pairs)), np.empty(len(self.pairs))
        (_pair_gaps_parallel if parallel else _pair_gaps_serial)(self.pairs, points, st.species, self.radius,
                                                                 self.reach, self.exact_m, gap_a, gap_b)
        gaps = np.empty(st.n)
        _gather_gaps(self.pairs, gap_a, gap_b, self.exact_m, gaps)
        self.body_gap, self.pair_gap = gaps, gap_a
        self.smallest_gap = min(self.smallest_gap, float(gaps.min(initial=np.inf)))
        overlap = np.flatnonzero(gaps < -self.tolerance)
        if len(overlap):  # each overlapping pair is seen from both fish: count pairs
            self.violations["overlap"] += len(overlap) // 2 or 1
            self._note(st.time, overlap, ["overlap"] * len(overlap))

    @property
    def pair_reach(self) -> float:
        """m: no two bodies whose middle points lie farther apart than this come within exact_m."""
        return 2.0 * float(self.reach[:, 0].max()) + self.exact_m

    def _list_pairs(self, species, listed) -> None:
        """List the pairs whose middle points lie within their reaches + exact_m + listed (`_list_pairs`), from a
        grid of the middle points checked last (cells of pair_reach + listed; the species in its order)."""
        cell = grid_cell_size(self.world.size, (1.0 + LISTED) * self.pair_reach)
        g = self.mid_grid = build_grid(self.mids, self.world.size, cell, self.mid_grid)
        in_order = species[g.order]
        pairs = self.pair_room if self.pair_room is not None else np.empty((4 * len(self.mids), 2), np.int64)
        while True:
            n = _list_pairs(g.order, in_order, g.points, self.reach, g.start, g.cell, g.dims,
                            self.exact_m + listed, pairs)
            if n <= len(pairs):
                break
            pairs = np.empty((2 * n, 2), np.int64)
        self.pair_room, self.pairs = pairs, pairs[:n]
        self.listed_mids = self.mids.copy()

    def gaps_if(self, species, ids, points) -> np.ndarray:
        """(K,) body gaps of fish ids (K,) (of species (N,) all fish's) if their midline points were points
        (K, 17, 3) and every other fish's were as checked last (inf: no body within exact_m); for a trial step
        (`rail.Rail`). Read from the list of pairs, which holds every pair within exact_m as checked last: exact
        where the gap is below exact_m less twice the farthest a point of ids moved."""
        if self.slot is None or len(self.slot) != len(species):
            self.slot = np.full(len(species), -1, np.int64)
        all_points = self.points
        kept = all_points[ids].copy()
        all_points[ids] = points  # in place for the call
        out = np.empty(len(ids))
        try:
            _listed_gaps(self.pairs, np.ascontiguousarray(ids, dtype=np.int64), self.slot, all_points, species,
                         self.radius, self.reach, self.exact_m, out)
        finally:
            all_points[ids] = kept
        return out

    def world_clearance_of(self, points) -> np.ndarray:
        """(K,) smallest clearance to the world of the midline points (K, 17, 3)."""
        flat = np.ascontiguousarray(points.reshape(-1, 3))
        c = np.empty(len(flat))
        _clearance_many(flat, self.world, c, np.empty(len(flat), np.int64))
        return c.reshape(len(points), -1).min(axis=1)

    def _count_world(self, st, what):
        """Count the fish with a midline point inside the world, by the kind (N,) of their nearest."""
        bad = np.flatnonzero(self.body_clearance < 0)
        if len(bad):
            kinds = what[bad]
            for k, name in enumerate(CONSTRAINT_NAMES):
                self.violations[name] += int((kinds == k).sum())
            self._note(st.time, bad, [CONSTRAINT_NAMES[k] for k in kinds])

    def _note(self, time, fish, kinds):
        for f, k in zip(fish, kinds, strict=False):
            if sum(1 for x in self.first if x[2] == k) < 4:  # the first few of each kind
                self.first.append((round(float(time), 4), int(f), k))
