"""Placing fish in the tank: at given positions (checked), or at random clear of the world and of each other.

Random placement draws all fish of a group at once, keeps those whose straight body has room in the water and
keeps clear of the bodies already kept (neighbours from the uniform grid), and redraws the rest — rounds of
vectorised rejection while they gain, never a loop over fish.
"""

from __future__ import annotations

from functools import cache
from typing import NamedTuple

import numba
import numpy as np

from ..errors import FishmotionError
from ..kernels import PARALLEL_MIN_FISH, serial_and_parallel
from ..motions import default_library
from ..simulation import MAX_DT
from ..skeleton import pose_now
from ..species import SpeciesTable, get_species
from ..state import FishState, heading_rotation
from .sense import build_grid, cells_around, grid_cell_size, segment_segment

BODY_POINTS = 5  # head tip to tail tip, for placement checks
# and the straight run ahead of a randomly placed fish is free this far (room to turn); where too few places have
# that much, the rest of its species are drawn with the next, down to FRONT_LENGTHS (8 eels, 0.3 m long, in
# paper-fig13's 3 m tank found room at 2 seeds of 8 with 5 L alone: 1.5 m ahead is half the tank)
AHEAD_STEPS = (5.0, 3.5, 2.0)
ROOM_LENGTHS = 0.5  # a placed body keeps this many body lengths from the world...
GAP_LENGTHS = 1.0  # ...and from other bodies...
FRONT_LENGTHS = 2.0  # ...and the water this far ahead of each from other bodies and their water ahead
# Random fish are redrawn round after round (each round only those still too near another) while the fewest left
# keeps falling: after this many rounds without a new fewest it gives up (until the ninth session: after 80
# rounds in all, which left paper-fig13's tank at ~190 trout of 200); and after MAX_ROUNDS in any case
STALL_ROUNDS = 80
MAX_ROUNDS = 2_000
# Stalled with the shortest run ahead, each fish still crowded is drawn this many times in a round and takes the
# first place clear of the fish kept before it: random redrawing jams (of an eel's places with 2 L ahead in
# paper-fig13's world, 0.17 % lay clear of the 7 eels kept; 8 eels among 60 trout and goldfish failed at 5 seeds
# of 20)
SEARCH_DRAWS = 512
SEARCH_POSES = 16_384  # poses drawn in one round at most (where thousands are stuck, fewer for each)
# rounds of that at most, and without a new fewest (where they kept gaining, 2,000 rounds took minutes to give up)
SEARCH_ROUNDS = 40
SEARCH_STALL = 5
HEADING_ROUNDS = 60  # draws of a given fish's heading, to clear its body of the world and the given fish


BEAT_PHASES = 256  # phases of a tail beat a given fish is posed at (a trout's tail tip moves ≤ 0.3 mm between)


@cache
def tail_beat(name: str) -> np.ndarray:
    """(BEAT_PHASES, P, 3) m: the midline points of a cruising fish of species ``name``, its body frame at the
    origin heading +X_w, level, over a tail beat: where a given fish's points may lie from its first step, whatever
    phase the seed starts its tail at (a trout given 1 mm from a wall beat its tail through it, 8–10 violations)."""
    sp = get_species(name)
    fish = FishState(species=np.zeros(BEAT_PHASES, np.int64), position=np.zeros((BEAT_PHASES, 3)),
                     rotation=heading_rotation(np.zeros(BEAT_PHASES)), speed=np.full(BEAT_PHASES, sp.cruise_speed_mps),
                     phase=np.linspace(0.0, 2.0 * np.pi, BEAT_PHASES, endpoint=False))
    return pose_now(SpeciesTable.of((sp,)), default_library(), fish)


def step_m(name: str) -> float:
    """m a point of a given fish may move in its first step besides its tail beat: a step at twice its cruising
    speed."""
    return 2.0 * get_species(name).cruise_speed_mps * MAX_DT


@cache
def swing_m(name: str) -> np.ndarray:
    """(P,) m: how far each midline point of a cruising fish of species ``name`` comes from its place on the
    straight body over a tail beat (`tail_beat`), and a step (`step_m`), in any direction: how far apart two heads
    whose headings are still to be drawn are kept."""
    straight = -get_species(name).points_m[:, None] * np.array([1.0, 0.0, 0.0])  # heading 0: +X_w, head at 0
    return np.linalg.norm(tail_beat(name) - straight, axis=-1).max(axis=0) + step_m(name)


@cache
def beat_sweep(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each midline point of a cruising fish of species ``name`` goes over a tail beat (`tail_beat`; head at
    the origin heading +X_w, level): (P, 3) and (P, 3) the ends of a sideways segment (along Z_w, across the
    heading), and (P,) m that its path keeps within of that segment, with a step (`step_m`) more. The beat is
    sideways: two given fish, each point's radius widened by this much about its segment, keep apart from their
    first step whatever phases their tails start at, and fish one above another need not keep as far apart as
    side by side (trout: a tail tip's segment 24.8 mm long, its path within 0.92 mm of it)."""
    beat = tail_beat(name)
    x, y = beat[..., 0].mean(axis=0), beat[..., 1].mean(axis=0)
    low, high = beat[..., 2].min(axis=0), beat[..., 2].max(axis=0)
    off = np.hypot(beat[..., 0] - x, beat[..., 1] - y)  # (z lies within the segment's ends)
    return (np.stack([x, y, low], axis=1), np.stack([x, y, high], axis=1), off.max(axis=0) + step_m(name))


def beat_clearance(world, position, heading, name) -> np.ndarray:
    """(K, P) m: the least clearance to the world of each midline point of given fish (heads at position (K, 3),
    level, at heading (K,) rad) over its tail beat (`tail_beat`), less a step (`step_m`): below 0, the fish's
    first steps could take that point out of the water or into an obstacle."""
    beat = tail_beat(name)
    points = position[:, None, None, :] + np.einsum("kij,bpj->kbpi", heading_rotation(heading), beat)
    clear = world.clearance(points.reshape(-1, 3)).reshape(len(position), len(beat), -1)
    return clear.min(axis=1) - step_m(name)


def _forward(heading):
    """(K, 3) unit forward vectors of level fish at headings (K,) rad (left positive, +X_w at 0)."""
    return np.stack([np.cos(heading), np.zeros_like(heading), -np.sin(heading)], -1)


def _midline(position, heading, name):
    """(K, P, 3) the midline points of straight fish of species ``name`` with heads at position (K, 3), level,
    at headings (K,) rad."""
    return position[:, None, :] - _forward(heading)[:, None, :] * get_species(name).points_m[None, :, None]


def _body(position, heading, length):
    f = _forward(heading)
    back = np.linspace(0.0, 1.0, BODY_POINTS)[None, :, None] * length[:, None, None]
    return position[:, None, :] - f[:, None, :] * back, f


@numba.njit(cache=True, parallel=True)
def _crowded(ids, heads, tails, mids, earlier, g_start, g_order, g_cell, g_dims, gap, out):
    """out[f] = True for f in ids when fish f's segment (heads to tails) comes within gap[f] of another fish's
    segment that is kept before it (earlier[other] < earlier[f]), by their exact distance. The grid g_* is of
    the segments' middle points mids, its cells no smaller than any two middle points of segments that near can
    lie apart."""
    for a in numba.prange(ids.shape[0]):
        f = ids[a]
        out[f] = False
        i0, i1, j0, j1, k0, k1 = cells_around(mids[f, 0], mids[f, 1], mids[f, 2], g_cell, g_dims)
        for i in range(i0, i1):
            for j in range(j0, j1):
                row = (i * g_dims[1] + j) * g_dims[2]
                for q in range(g_start[row + k0], g_start[row + k1]):
                    o = g_order[q]
                    if o == f or earlier[o] >= earlier[f]:
                        continue
                    d = segment_segment(heads[f, 0], heads[f, 1], heads[f, 2], tails[f, 0], tails[f, 1], tails[f, 2],
                                        heads[o, 0], heads[o, 1], heads[o, 2], tails[o, 0], tails[o, 1], tails[o, 2])
                    if d < gap[f]:
                        out[f] = True
                        break  # crowded: the rest need not be looked at (in a dense tank, thousands)
                if out[f]:
                    break
            if out[f]:
                break


@numba.njit(cache=True)
def _least_gap(points, swing, ends_a, ends_b, radius, f, o):
    """m: a lower bound on the gap between the bodies of fish f and o as their tails beat: each midline point lies
    both within swing (K, P) of its place on the straight body (points (K, P, 3)) and within radius (K, P) of its
    sideways segment (ends_a to ends_b (K, P, 3)), so two points are no nearer than the farther of the two bounds
    (the segments tell fish one above another apart, the balls side by side a little better). Below 0, an
    overlap."""
    least = np.inf
    for a in range(points.shape[1]):
        for b in range(points.shape[1]):
            d = segment_segment(ends_a[f, a, 0], ends_a[f, a, 1], ends_a[f, a, 2],
                                ends_b[f, a, 0], ends_b[f, a, 1], ends_b[f, a, 2],
                                ends_a[o, b, 0], ends_a[o, b, 1], ends_a[o, b, 2],
                                ends_b[o, b, 0], ends_b[o, b, 1], ends_b[o, b, 2]) - radius[f, a] - radius[o, b]
            ball = np.sqrt((points[f, a, 0] - points[o, b, 0]) ** 2 + (points[f, a, 1] - points[o, b, 1]) ** 2 +
                           (points[f, a, 2] - points[o, b, 2]) ** 2) - swing[f, a] - swing[o, b]
            least = min(least, max(d, ball))
    return least


def _overlapping(points, swing, ends_a, ends_b, radius, wide, known, drawn, mids, reach, g_start, g_order, g_cell,
                 g_dims, depth, out):
    """out[f] = the first fish o after f that overlaps fish f, else −1. Where both headings are known: their beating
    bodies deeper than depth (`_least_gap`). Where either heading is drawn (drawn (K,)): also heads (point 0 of
    points, as given) closer than the two widest radii wide (K,) less depth (two of a species drawn one heading
    would overlap). Only pairs whose middle points mids lie within their reaches (K,) are looked at; the grid g_*
    is of mids, its cells no smaller than any two reaches."""
    for f in numba.prange(ends_a.shape[0]):
        out[f] = -1
        i0, i1, j0, j1, k0, k1 = cells_around(mids[f, 0], mids[f, 1], mids[f, 2], g_cell, g_dims)
        for i in range(i0, i1):
            for j in range(j0, j1):
                row = (i * g_dims[1] + j) * g_dims[2]
                for q in range(g_start[row + k0], g_start[row + k1]):
                    o = g_order[q]
                    if o <= f or (out[f] >= 0 and o >= out[f]):
                        continue
                    d2 = (mids[f, 0] - mids[o, 0]) ** 2 + (mids[f, 1] - mids[o, 1]) ** 2 + \
                        (mids[f, 2] - mids[o, 2]) ** 2
                    if d2 >= (reach[f] + reach[o]) ** 2:
                        continue
                    hit = False
                    if drawn[f] or drawn[o]:
                        r = wide[f] + wide[o] - depth
                        d2 = (points[f, 0, 0] - points[o, 0, 0]) ** 2 + (points[f, 0, 1] - points[o, 0, 1]) ** 2 + \
                            (points[f, 0, 2] - points[o, 0, 2]) ** 2
                        hit = r > 0 and d2 < r * r
                    if known[f] and known[o] and not hit:
                        hit = _least_gap(points, swing, ends_a, ends_b, radius, f, o) < -depth
                    if hit:
                        out[f] = o


_overlapping_serial, _overlapping_parallel = serial_and_parallel(_overlapping)


def place_fish(world, groups, names, seed, origin, progress=None, *, tolerance, altitude=None):
    """(species (N,) int into ``names``, position (N, 3) m, heading (N,) rad, banded) for the scenario's fish
    groups; ``progress(placed, total)`` after each round of random placement, if given. Given fish may not
    overlap deeper than ``tolerance`` m (guarantees.overlap_tolerance_m).

    altitude (low, high) m: random fish are placed at a height drawn from that range above the sea bed (no
    higher than 2 body lengths below the surface, where `decide.Brain` aims them), so that they start at the
    heights they prefer (banded True); where that leaves no room for them all, through the whole water column
    (banded False)."""
    if altitude is not None:
        try:
            return (*_place(world, groups, names, seed, origin, progress, tolerance, altitude), True)
        except FishmotionError:  # the band is too crowded (or too near obstacles) for them all
            pass
    return (*_place(world, groups, names, seed, origin, progress, tolerance, None), False)


def _place(world, groups, names, seed, origin, progress, tolerance, band):
    rng = np.random.default_rng(seed)
    # before any pose is drawn: a hundred million fish would take gigabytes and seconds to be refused
    randomly = [g for g in groups if g.positions is None]
    _check_room(world, randomly, origin)
    species, position, heading, fixed, given = [], [], [], [], []
    for g_index, g in enumerate(groups):  # once per group
        sp = names.index(g.species)
        length = get_species(g.species).length_m
        if g.positions is not None:
            p, h = _given(world, None, g, g_index, origin)
            fixed.append(np.ones(len(p), bool))
            given.append((g_index, g, p, h))
        else:
            p, h = _draw(world, rng, g.count, length, g.species, f"scenario {origin}: fish[{g_index}]", band=band)
            fixed.append(np.zeros(len(p), bool))
        species.append(np.full(len(p), sp, np.int64))
        position.append(p)
        heading.append(h)
    # given fish are never moved (random ones keep clear of them): two that overlap would from the first step on.
    # Refused whatever the seed (given bodies, drawn heads), then the headings not given drawn clear of it all
    _check_apart(world, given, tolerance, origin)
    drawn = _draw_headings(world, rng, given, tolerance, origin)
    for (g_index, _, _, _), h in zip(given, drawn, strict=True):  # once per group
        heading[g_index] = h
    species = np.concatenate(species) if species else np.zeros(0, np.int64)
    position = np.concatenate(position).reshape(-1, 3)
    heading = np.concatenate(heading)
    lengths = np.array([get_species(n).length_m for n in names])[species]
    return (*_separate(world, rng, species, position, heading, lengths, np.concatenate(fixed), origin, names,
                       progress=progress, band=band),)


def check_given(world, groups, origin, *, tolerance):
    """Check the fish that groups place at given positions, for a run that places its fish otherwise
    (load_scenario's ``fish``): the file is wrong all the same. Their bodies are checked only where headings are
    given: a drawn heading would depend on the draws before it, which that run does not make (of two fish, either
    without, only how near their heads are)."""
    given = []
    for g_index, g in enumerate(groups):  # once per group
        if g.positions is not None:
            given.append((g_index, g, *_given(world, None, g, g_index, origin)))
    _check_apart(world, given, tolerance, origin)


def _draw_headings(world, rng, given, tolerance, origin, rounds=HEADING_ROUNDS):
    """The headings (K,) of each given group, those not given drawn from rng: where a drawn one brings the fish's
    tail beat too near the world (`beat_clearance`) or its body too near another given fish (`_overlapping`), it is
    drawn again, round after round; FishmotionError naming the first fish no round cleared."""
    drawn = [np.zeros(len(p), bool) if h is not None else np.ones(len(p), bool) for _, _, p, h in given]
    headings = [h if h is not None else rng.uniform(-np.pi, np.pi, len(p)) for _, _, p, h in given]
    free = np.concatenate(drawn) if drawn else np.zeros(0, bool)
    if not free.any():
        return headings
    position = np.concatenate([p for _, _, p, _ in given])
    species = np.repeat([g.species for _, g, _, _ in given], [len(p) for _, _, p, _ in given])  # by group
    near_world = np.zeros(len(position), bool)  # a drawn heading's tail beat too near the world (given: checked)

    def beat_near(ids):  # the tail beats of fish ids, at their headings now (those not redrawn keep theirs)
        flat = np.concatenate(headings)
        for name in np.unique(species[ids]):  # once per species
            sel = ids[species[ids] == name]
            near_world[sel] = (beat_clearance(world, position[sel], flat[sel], name) < 0).any(axis=1)

    beat_near(np.flatnonzero(free))
    for _ in range(rounds):
        bodies = _bodies([(i, g, p, h) for (i, g, p, _), h in zip(given, headings, strict=True)])
        where = bodies.where
        out = _overlaps(world, bodies, tolerance)
        bad = out >= 0  # both fish of an overlapping pair
        bad[out[out >= 0]] = True
        redo = np.flatnonzero((bad | near_world) & free)
        if len(redo) == 0:
            return headings
        flat = np.concatenate(headings)
        flat[redo] = rng.uniform(-np.pi, np.pi, len(redo))
        headings = np.split(flat, np.cumsum([len(p) for _, _, p, _ in given])[:-1])
        beat_near(redo)
    raise FishmotionError(f"scenario {origin}: {where[redo[0]]}: no heading of {rounds} drawn keeps its body clear "
                          "of the water's edges, the obstacles and the other given fish; give headings_deg or move it")


class _Bodies(NamedTuple):
    """Given fish as their tails beat (a heading of 0 where None), K of them."""

    points: np.ndarray  # (K, 17, 3) the straight midline points
    swing: np.ndarray  # (K, 17) how far each may swing from its place, radius and all (`swing_m`)
    ends_a: np.ndarray  # (K, 17, 3) one end of each point's sideways segment (`beat_sweep`)
    ends_b: np.ndarray  # (K, 17, 3) the other end
    radius: np.ndarray  # (K, 17) how far from its segment each point's surface may lie
    wide: np.ndarray  # (K,) the widest swing, for heads whose headings are drawn
    mids: np.ndarray  # (K, 3) the middle point's segment's centre
    reach: np.ndarray  # (K,) how far every surface point can lie from it
    known: np.ndarray  # (K,) bool, heading known
    drawn: np.ndarray  # (K,) bool, heading drawn
    where: list  # their names in the file


def _bodies(given) -> _Bodies:
    """The `_Bodies` of given: (g_index, group, position (K, 3), heading (K,) or None) by group."""
    points, swing, ends_a, ends_b, radius, known, drawn, where = [], [], [], [], [], [], [], []
    for g_index, g, p, h in given:  # once per group
        s = get_species(g.species)
        body = np.maximum(s.half_width, s.half_height) * s.length_m
        low, high, off = beat_sweep(g.species)
        heading = np.zeros(len(p)) if h is None else h
        turn = heading_rotation(heading)
        points.append(_midline(p, heading, g.species))
        swing.append(np.broadcast_to(body + swing_m(g.species), (len(p), len(body))))
        ends_a.append(p[:, None, :] + np.einsum("kij,pj->kpi", turn, low))
        ends_b.append(p[:, None, :] + np.einsum("kij,pj->kpi", turn, high))
        radius.append(np.broadcast_to(body + off, (len(p), len(body))))
        known.append(np.full(len(p), h is not None))
        drawn.append(np.full(len(p), g.headings_deg is None))
        where += [f"fish[{g_index}].positions[{i}]" for i in range(len(p))]
    points, ends_a, ends_b = np.concatenate(points), np.concatenate(ends_a), np.concatenate(ends_b)
    swing, radius = np.ascontiguousarray(np.concatenate(swing)), np.ascontiguousarray(np.concatenate(radius))
    wide = swing.max(axis=1)
    centre = 0.5 * (ends_a + ends_b)
    mids = np.ascontiguousarray(centre[:, centre.shape[1] // 2])
    spread = np.linalg.norm(centre - mids[:, None], axis=-1).max(axis=1)
    half = 0.5 * np.linalg.norm(ends_b - ends_a, axis=-1)
    reach = spread + np.maximum((half + radius).max(axis=1), wide)
    return _Bodies(points, swing, ends_a, ends_b, radius, wide, mids, reach, np.concatenate(known),
                   np.concatenate(drawn), where)


def _overlaps(world, bodies, tolerance) -> np.ndarray:
    """(K,) for each given fish (its `_bodies`) the first fish after it that it overlaps (`_overlapping`), else −1."""
    b = bodies
    grid = build_grid(b.mids, world.size, grid_cell_size(world.size, 2.0 * b.reach.max()))
    out = np.empty(len(b.points), np.int64)
    kernel = _overlapping_parallel if len(b.points) >= PARALLEL_MIN_FISH else _overlapping_serial
    kernel(b.points, b.swing, b.ends_a, b.ends_b, b.radius, b.wide, b.known, b.drawn, b.mids, b.reach, grid.start,
           grid.order, grid.cell, grid.dims, tolerance, out)
    return out


def _check_apart(world, given, tolerance, origin):
    """FishmotionError naming the first two given fish that would start overlapping (`_overlapping`): their
    beating bodies deeper than tolerance m, where both headings are given, or their heads nearer than the two
    widest radii less it, where either is not (drawn later, clear of the rest: `_draw_headings`). given:
    (g_index, group, position (K, 3), heading (K,) or None: not given) by group. Through a grid of the middle
    points: given fish may be thousands."""
    if sum(len(p) for _, _, p, _ in given) < 2:
        return
    b = _bodies(given)
    where = b.where
    out = _overlaps(world, b, tolerance)
    bad = np.flatnonzero(out >= 0)
    if len(bad) == 0:
        return
    f, o = bad[0], out[bad[0]]
    head = f"scenario {origin}: {where[f]}: "
    apart = np.linalg.norm(b.points[f, 0] - b.points[o, 0])  # the heads as given
    near = b.wide[f] + b.wide[o] - tolerance
    if (b.drawn[f] or b.drawn[o]) and apart < near:  # first: the same file fails the same way whatever the seed
        raise FishmotionError(f"{head}its head is {apart * 1000:.3g} mm from that of {where[o]}: with headings "
                              f"drawn (no headings_deg) heads must be {near * 1000:.3g} mm apart (the widest radii of "
                              "both bodies, each widened by its tail beat's swing, less "
                              "guarantees.overlap_tolerance_m); move them apart")
    deep = -_least_gap(b.points, b.swing, b.ends_a, b.ends_b, b.radius, f, o)
    raise FishmotionError(f"{head}its body and that of {where[o]} would overlap by up to {deep * 1000:.3g} mm as "
                          f"their tails beat (at the headings given, each midline point anywhere its beat and a "
                          f"step take it), more than guarantees.overlap_tolerance_m ({tolerance * 1000:g} mm); "
                          "move them apart")


def _given(world, rng, g, g_index, origin):
    """(position (K, 3), heading (K,)) of group g's given fish, checked; headings not given drawn from rng (None:
    not drawn, and only the heads checked)."""
    p = np.array(g.positions, float)
    if g.headings_deg is not None:
        h = np.radians(np.array(g.headings_deg, float))
    else:
        h = None if rng is None else rng.uniform(-np.pi, np.pi, len(p))
    _check_given(world, p, h, g.species, f"scenario {origin}: fish[{g_index}].positions")
    return p, h


def _check_given(world, p, h, name, where):
    """FishmotionError for the first of the given heads p (K, 3) of species ``name`` out of the water or in an
    obstacle, or (where headings h (K,) rad are given, not None) whose body, straight or as its tail beats
    (`beat_clearance`), reaches out of the water or into an obstacle."""
    outside = (p[:, 0] < 0) | (p[:, 0] > world.size[0]) | (p[:, 2] < 0) | (p[:, 2] > world.size[2]) | \
        (p[:, 1] > world.size[1]) | (p[:, 1] < 0)
    bed = world.seabed.height_at(np.clip(p[:, 0], 0, world.size[0]), np.clip(p[:, 2], 0, world.size[2]))
    inside = world.inside_obstacle(p)
    for i in range(len(p)):  # fish given one by one in the file: report the first bad one
        if outside[i]:
            raise FishmotionError(f"{where}[{i}]: outside the water")
        if p[i, 1] < bed[i]:
            raise FishmotionError(f"{where}[{i}]: under the sea bed (its head {p[i, 1]:.3g} m up, the bed "
                                  f"{bed[i]:.3g} m there)")
        if inside[i] >= 0:
            raise FishmotionError(f"{where}[{i}]: inside obstacles[{inside[i]}]")
    if h is None:  # (no headings: the heads only)
        return
    points = _midline(p, h, name)
    straight = world.clearance(points.reshape(-1, 3)).reshape(points.shape[:2]).min(axis=1)
    beat = beat_clearance(world, p, h, name)
    for i in np.flatnonzero((straight < 0) | (beat.min(axis=1) < 0))[:1]:  # the first bad one
        if straight[i] < 0:
            raise FishmotionError(f"{where}[{i}]: the body reaches out of the water or into an obstacle")
        j = int(np.argmin(beat[i]))
        raise FishmotionError(f"{where}[{i}]: at the heading given its tail beat would carry midline point {j} "
                              f"{-beat[i, j] * 1000:.3g} mm too near the water's edges or an obstacle (keeping "
                              f"{step_m(name) * 1000:.2g} mm for a step); move it or turn it")


def _draw(world, rng, count, length, name, where, rounds=60, relaxed=0, partial=False, band=None):
    """``count`` random poses of fish of species ``name`` whose straight bodies, and the water straight ahead, have
    ROOM_LENGTHS·L of water around them: AHEAD_STEPS[relaxed]·L ahead, then (for those ``rounds`` rounds of draws
    did not find) each shorter run of AHEAD_STEPS in turn. partial: where fewer are found (but some), those found
    repeat to make up the count. band (low, high) m: heads at a height drawn from it above the sea bed, no higher
    than 2 L below the surface (else anywhere from the bed to the surface)."""
    got_p, got_h = np.zeros((0, 3)), np.zeros(0)
    top = world.size[1]
    for ahead_lengths in AHEAD_STEPS[relaxed:]:
        for _ in range(rounds):
            need = count - len(got_p)
            if need <= 0:
                break
            m = max(2 * need, 64)
            p = rng.uniform([0, 0, 0], world.size, (m, 3))
            bed = world.seabed.height_at(p[:, 0], p[:, 2])
            # (as many draws either way: the stream of the draws after it is the same)
            p[:, 1] = rng.uniform(bed, top) if band is None else \
                np.minimum(bed + rng.uniform(*world.preferred_heights(band, length), m), world.ceiling(length))
            h = rng.uniform(-np.pi, np.pi, m)
            body, f = _body(p, h, np.full(m, length))
            ahead = p[:, None, :] + f[:, None, :] * np.linspace(0.0, ahead_lengths * length, 6)[None, :, None]
            ok = (world.clearance(body).min(axis=1) >= ROOM_LENGTHS * length + 0.01) & \
                (world.clearance(ahead).min(axis=1) >= ROOM_LENGTHS * length + 0.01)
            got_p = np.concatenate([got_p, p[ok]])[:count]
            got_h = np.concatenate([got_h, h[ok]])[:count]
    if partial and 0 < len(got_p) < count:
        return np.resize(got_p, (count, 3)), np.resize(got_h, count)
    if len(got_p) < count:  # the run ahead is what a long fish in a small tank lacks: say what it takes
        least = AHEAD_STEPS[-1]
        raise FishmotionError(f"{where}: no room for {count} {name}: each needs at least {least * length:.3g} m "
                              f"of clear water straight ahead ({least:g} body lengths) and, with its body, "
                              f"{ROOM_LENGTHS * length + 0.01:.3g} m from the walls, the surface, the sea bed and "
                              f"the obstacles (room found for {len(got_p)}); give a bigger tank, fewer fish or "
                              "fewer obstacles")
    return got_p, got_h


def _check_room(world, randomly, origin):
    """Fail at once where the randomly placed fish (the groups ``randomly``) cannot all be kept
    apart at all: each one's segment (its body and the water FRONT_LENGTHS ahead) keeps GAP_LENGTHS·L from every
    other's, so capsules of half the least such gap around the segments are disjoint, and each lies in the tank
    (the segment's ends, and so all of it, keep ROOM_LENGTHS·L from the walls, no less than that half gap). Their
    volumes summed may not exceed the tank's. (Random placement gives up well below this bound; the bound only
    spares minutes of trying where no placement exists, and is taken from the counts: no pose drawn yet.)"""
    counts = np.array([g.count for g in randomly], float)
    lengths = np.array([get_species(g.species).length_m for g in randomly])
    counts, lengths = counts[counts > 0], lengths[counts > 0]
    if len(counts) == 0:
        return
    r = 0.5 * GAP_LENGTHS * lengths.min()
    capsules = np.pi * r * r * (1 + FRONT_LENGTHS) * lengths + 4.0 / 3.0 * np.pi * r ** 3  # one fish's, by group
    n, taken = counts.sum(), (counts * capsules).sum()
    if taken > np.prod(world.size):
        fit = int(np.prod(world.size) / (taken / n))  # at the groups' mean capsule
        asked = sum(g.count for g in randomly)  # as given (a float of 1e26 fish printed other digits)
        raise FishmotionError(f"scenario {origin}: fish: too many fish for the tank ({asked}; no more than "
                              f"{fit} fit kept a body length apart)")


def _segments(position, heading, length):
    """Ends (front, tail) (K, 3) of the segments of fish with heads at position (K, 3), headings (K,), lengths
    (K,): the body and the water FRONT_LENGTHS ahead of it (no head-on start)."""
    f = _forward(heading)
    return position + f * (FRONT_LENGTHS * length[:, None]), position - f * length[:, None]


def _first_clear(ids, position, heading, k, lengths, earlier, fronts, tails, mids, grid):
    """Of k poses (position (K·k, 3), heading (K·k,), fish by fish) drawn for each of fish ids (K,), the first whose
    segment keeps GAP_LENGTHS·L from those of the fish kept before it (`_crowded`; grid: of mids), else the first:
    (K, 3), (K,)."""
    n, m = len(mids), len(heading)
    length = np.repeat(lengths[ids], k)
    front, tail = _segments(position, heading, length)
    out = np.zeros(n + m, bool)
    # the candidates rank as their fish does: checked against the fish before it, not against its own place now
    _crowded(np.arange(n, n + m), np.concatenate([fronts, front]), np.concatenate([tails, tail]),
             np.concatenate([mids, 0.5 * (front + tail)]), np.concatenate([earlier, np.repeat(earlier[ids], k)]),
             grid.start, grid.order, grid.cell, grid.dims, np.concatenate([GAP_LENGTHS * lengths,
                                                                            GAP_LENGTHS * length]), out)
    first = np.argmin(out[n:].reshape(len(ids), k), axis=1)  # the first clear one (0 where none is)
    rows = np.arange(len(ids)) * k + first
    return position[rows], heading[rows]


def _separate(world, rng, species, position, heading, lengths, fixed, origin, names, stall=STALL_ROUNDS,
              progress=None, band=None):
    """Redraw randomly placed fish whose bodies come within GAP_LENGTHS·L of another's, round after round while
    the fewest left to place keeps falling; after ``stall`` rounds without a new fewest the species still crowded
    are redrawn with the next shorter run of clear water ahead (AHEAD_STEPS); after the shortest, each fish still
    crowded takes the first clear place of SEARCH_DRAWS drawn for it, and after SEARCH_ROUNDS rounds of that (or
    SEARCH_STALL without a new fewest) it gives up; ``progress(placed, random fish)`` after each round."""
    n = len(position)
    if n == 0:
        return species, position, heading
    # a segment's points lie within half its length of its middle: two segments within gap of each other have
    # their middles within both half lengths and the gap
    cell = grid_cell_size(world.size, (1 + FRONT_LENGTHS + GAP_LENGTHS) * lengths.max())
    # longer species first: an eel redrawn among trout and goldfish kept before it rarely finds its lane (3
    # eels among 20 of them: 4 seeds of 12 gave up); ranked before them, it has them redrawn instead
    tier = np.unique(-lengths, return_inverse=True)[1] * (n * (MAX_ROUNDS + 1))  # above any rank below
    earlier = np.where(fixed, -1, tier + np.arange(n))  # given fish always win
    rank = n  # the next redrawn fish's place: every fish's is its own, so of two that meet one always yields
    # a fish kept in a round stays clear where whoever is redrawn after it ranks after it: of one length, so only
    # the random fish are looked at first (given ones rank first and are never crowded), then only those
    # redrawn; of several, a redrawn long fish may crowd a short one kept, so every random fish each round
    random_fish = np.flatnonzero(~fixed)
    one_length = len(np.unique(lengths[random_fish])) <= 1
    redo = random_fish
    crowded = np.zeros(n, bool)
    fronts, tails, mids = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))

    def segments(ids):  # the segments of fish ids as they are placed now
        fronts[ids], tails[ids] = _segments(position[ids], heading[ids], lengths[ids])
        mids[ids] = 0.5 * (fronts[ids] + tails[ids])

    segments(np.arange(n))
    drawn = len(redo)
    fewest, since, rounds = n + 1, 0, 0
    relaxed = np.zeros(len(names), np.int64)  # by species: the AHEAD_STEPS its redrawn fish start from
    searched = -1  # rounds in which each redrawn fish was drawn SEARCH_DRAWS times, the first clear place taken
    while rounds < MAX_ROUNDS and searched < SEARCH_ROUNDS:
        if since >= (SEARCH_STALL if searched >= 0 else stall):  # stalled: the species still crowded are redrawn
            # with a shorter run ahead, if any is left
            stuck = np.unique(species[redo])
            stuck = stuck[relaxed[stuck] < len(AHEAD_STEPS) - 1]
            if len(stuck) == 0 and searched >= 0:
                break
            relaxed[stuck] += 1
            searched = 0 if len(stuck) == 0 else searched
            since = 0
        searching = searched >= 0
        searched += searching
        rounds += 1
        grid = build_grid(mids, world.size, cell)
        redo = redo if one_length else random_fish
        _crowded(redo, fronts, tails, mids, earlier, grid.start, grid.order, grid.cell, grid.dims,
                 GAP_LENGTHS * lengths, crowded)
        redo = redo[crowded[redo]]
        if progress is not None:
            progress(drawn - len(redo), drawn)
        if len(redo) == 0:
            return species, position, heading
        fewest, since = (len(redo), 0) if len(redo) < fewest else (fewest, since + 1)
        for sp in np.unique(species[redo]):  # once per species
            idx = redo[species[redo] == sp]
            k = max(1, min(SEARCH_DRAWS, SEARCH_POSES // len(redo))) if searching else 1
            p, h = _draw(world, rng, k * len(idx), lengths[idx[0]], names[sp], f"scenario {origin}: fish",
                         relaxed=relaxed[sp], partial=searching, band=band)
            if searching:
                p, h = _first_clear(idx, p, h, k, lengths, earlier, fronts, tails, mids, grid)
            position[idx], heading[idx] = p, h
        segments(redo)
        earlier[redo] = tier[redo] + rank + np.arange(len(redo))  # redrawn fish yield to those kept
        rank += len(redo)
    left = ", ".join(f"{c} {names[sp]}" for sp, c in zip(*np.unique(species[redo], return_counts=True), strict=True))
    # not "N of M placed": the most ever apart at once is no count that loads (paper-fig13: 293 of 300 apart, and
    # 240–290 then fail with most seeds)
    raise FishmotionError(f"scenario {origin}: fish: no room found to keep {drawn} fish placed at random a body "
                          f"length apart: {left} still crowded after {rounds} rounds of redrawing; give fewer fish "
                          "or a bigger tank")
