"""Decision: each fish, a few times a second, looks ahead and chooses what to do next (Sec. VI.2: fish "detect
collision, select feasible motions and steer motions automatically").

A fish off a path (cruising, bursting, gliding, or at rest after a brake) senses the straight run ahead, whose
length grows with its speed. When that run is free it goes on with natural variety: now and then a burst-and-glide
bout or an unprompted turn, and it climbs or dives to keep its preferred height over the sea bed. When something
lies on the run — an obstacle, a wall, the surface, the sea bed, another fish's predicted body — it plans every
candidate motion's Bezier path (`fishmotion.turns.plan_paths`) and sweeps it, with the body laid behind the head and
the straight run after the path's end (room to brake), against the world and the neighbours (`sense.sweep`), and
takes the feasible candidate of least cost: S-turn left or right to bypass, ascend or descend over or under,
L-turn at a wall or a big rock, C-turn when cornered, brake when nothing is free. A braked fish at rest keeps
looking for a turn that is free.

Every choice is a vectorised pass over the deciding fish per candidate kind (a loop over ~14 candidates, never
over fish); random draws come from one generator seeded by the scenario, so runs repeat exactly.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field

import numba
import numpy as np

from ..errors import FishmotionError
from ..play import enter, start_motion_of
from ..propel import arc_lookup
from ..state import frame_from_forward
from ..turns import plan_paths
from .rail import Rail, nearing_fish, nearing_world, step_tried
from .sense import Neighbours, build_grid, facing_into, grid_cell_size, straight_paths, sweep


@dataclass(frozen=True)
class Candidate:
    """One motion a blocked fish may take: name, side (+1 left), parameter builder, base cost."""

    motion: str
    side: float
    cost: float
    angle_deg: float | None = None
    offset_lengths: float | None = None  # s-turn sideways offset, body lengths
    height_lengths: float | None = None  # climb or dive, body lengths
    sharp: bool = False  # a steep climb or dive (`turns.body_polygon`)


CANDIDATES = (
    Candidate("s-turn", +1, 1.0, offset_lengths=1.5),
    Candidate("s-turn", -1, 1.0, offset_lengths=1.5),
    Candidate("s-turn", +1, 1.5, offset_lengths=3.0),
    Candidate("s-turn", -1, 1.5, offset_lengths=3.0),
    Candidate("ascend", +1, 1.3, height_lengths=2.0),
    Candidate("descend", +1, 1.3, height_lengths=2.0),
    Candidate("ascend", +1, 1.6, height_lengths=4.0),
    Candidate("descend", +1, 1.6, height_lengths=4.0),
    # steep (48°), for a pocket shorter than the gentle paths' 3 L + 2 h where only turning about is free; dearer
    # than a 135° C-turn: paper-fig13's fish were pitched over 30° 4.7 % of the time at 2.5, 3.7 % at 3.2, 0.5 %
    # without
    Candidate("ascend", +1, 3.2, height_lengths=1.5, sharp=True),
    Candidate("descend", +1, 3.2, height_lengths=1.5, sharp=True),
    Candidate("l-turn", +1, 2.0, angle_deg=90.0),
    Candidate("l-turn", -1, 2.0, angle_deg=90.0),
    Candidate("c-turn", +1, 3.0, angle_deg=135.0),
    Candidate("c-turn", -1, 3.0, angle_deg=135.0),
    Candidate("c-turn", +1, 3.5, angle_deg=180.0),
    Candidate("c-turn", -1, 3.5, angle_deg=180.0),
)
STOP_LENGTHS, STOP_S = 1.0, 0.8  # a braking fish needs this·L + this·speed of free water ahead
NEIGHBOUR_CELL_M = 0.25  # grid cell for neighbour queries; a path's query covers the cells of its box
FIRST_ROUND = 4  # candidates swept at first per blocked fish (the cheapest by their least possible cost)
LATER_ROUND = 4  # then this many at a time, while one could cost less than the best found
JITTER = 0.4  # random spread added to costs: fish of one kind in one place do not all choose alike
# A turn candidate turns a random fraction of its angle, drawn at each decision from (1 − TURN_SPREAD, 1]: fish do
# not turn by the same angle every time, and one turning about between two walls does not retrace one track
TURN_SPREAD = 0.15
BED_BONUS = 1.0  # climbing is cheaper when it is the sea bed that blocks (and diving when it is the surface)
WALL_BONUS = 0.8  # L-turns are cheaper at a wall
RESTING_ROOM = 0.2  # a fish at rest asks this fraction of fish_clearance_lengths of other fish
# A fish at rest hemmed in by the world tries its roomiest candidate where that leaves TRY_ROOM_M of water (the
# sweep's body is laid straight and asks 0.2 L more at the tail: the real one keeps more, and the guard rail holds
# it should it not); with less it backs off with its pectoral fins (the brake's "back" stage; not in the paper)
# where BACK_LENGTHS body lengths behind its tail are clear of the world by clearance_m: tries that tight would be
# held a little nearer the wall each time
TRY_ROOM_M = 0.01
BACK_LENGTHS = 0.5
# ...and clear of other fish's bodies by this much (backing off is no way out where it backs into a fish: an eel
# whose tail another eel's head touched backed into it, held at once, 142 times in 30 s)
BACK_FISH_M = 0.005
# A fish at rest whose last this many starts were each held again at once (HELD_AT_ONCE_S; near the world or fish,
# a free candidate or a last resort; a start that works sets it swimming, and the count starts again) — its real,
# bent body lies against something the sweep's straight one clears, or two fish lie across each other — backs off
# next, where it can. (Counting last resorts only, two eels at rest 0.2 m apart, each free by the sweep of the one
# that looks past the other, were held together every 0.05 s for 12 s)
MAX_TRIES = 3
# One out of tries with no room behind it to back off, held by fish (not the world) on its last try, waits at rest
# this long, longer by its rank's share of it (no two wait alike), its tries begun again: the fish it was held by
# get away meanwhile (a back-off runs 1 s). Trying on, an eel at rest 0.16 m from a wall swung its tail into a
# goldfish backing off behind it, both held together every 0.05 s for 15 s of a 30 s run
WAIT_S = 1.0
# Two fish at rest, the head of one within CONTACT_M and both half widths of the other's body, that both start a
# motion in one pass: one goes first (`Brain._one_at_a_time`). Which faces into the other: its head nearer the
# other's body, by more than CONTACT_TIE_M; else the lower rank
CONTACT_M = 0.02
CONTACT_TIE_M = 0.002
HEAD_END = 4  # a body touches another with its head end where its point nearest the other is one of its first 4
# Fish decide in batches about this far apart (each fish still once per decision interval; one batch where the
# interval is shorter than 1.5 of these): a decision pass costs ~100 NumPy calls whatever the number of fish, so
# fewer, larger passes cost less — decide per step at 25 ms: 1.2 ms (100 fish, paper-fig13), 6.9 ms (10k); at
# 0.1 s 0.75 and 6.0 ms. A larger pass makes a longer step now and then, not more work
BATCH_S = 0.1
# A fish remembers a way the world refused it (`Brain._avoid`, `Brain._decide`) until it is this many body lengths
# from where: a trout braking from cruise ran 1.4 L past where it swam on from
FORGET_LENGTHS = 2.0
HELD_AT_ONCE_S = 0.1  # a candidate held this soon after its start is refused there
SWAM_ON = -2  # Brain.taken of a fish that swam on from rest (no candidate: −1)
# Where turns climb (behaviour.turns_climb), a fish off its preferred height turns and climbs (or dives) toward it
# at once, by at most this many body lengths (our addition: the paper climbs and dives in motions of their own).
# A C-turn's rise lies in its short middle edge, so it pitches steepest: the candidates' 135–180° C-turns rising
# 0.25 L pitch a trout to 17–23°, an eel to 25–40°; the 90° L-turn 0.5 L 18°; the S-turns (offsets 1.5 and 3 L)
# 1 L 13° and 8.5° (`turns.body_polygon`)
TURN_RISE_LENGTHS = {"c-turn": 0.25, "l-turn": 0.5, "s-turn": 1.0}


# A cruising fish off its preferred height climbs (or dives) toward it by at most CLIMB_LENGTHS (its path runs
# 3 L + 2 h forward, then the look-ahead's 0.6 after it: 11 L and more for 4 L); where that is not free (the world
# or other fish in the way), by at most CLIMB_STEP_LENGTHS (5 L forward). Without the step, of the climbs and dives
# wanted in 30 s of paper-fig13 (seed 1, level turns) 98 % were refused by the world and 1.7 % started (2,543
# climbs wanted, 61 started; 4,815 dives, 63), and the fish lay 25.0 cm from their heights on average (seeds 1-3;
# with it 20.9)
CLIMB_LENGTHS = 4.0
CLIMB_STEP_LENGTHS = 1.0


# Where turns climb, a turn planned for a fish pitched more than this (sin of ~3°) levels out (`_turn_paths`)
LEVEL_OUT = 0.05


def _turn_paths(table, species, position, rotation, motion, side, sharp=False, level_out=True,
                **kw) -> np.ndarray:
    """`plan_paths` for fish (K,); where motion is a turn and level_out (behaviour.turns_climb): a pitched fish's turn
    sets off along its pitch (P0P1) and levels out, its P2 and P3 laid from its level frame at P1's height (and any
    rise on top). Planned in its pitched frame, a turn begun on a climb climbs on, and after it the fish swims on
    pitched until blocked (paper-fig13 seed 3: 2.6 % of fish-time cruising pitched over 11°, 6.3 % in S-turns)."""
    paths = plan_paths(table, species, position, rotation, motion, side, sharp=sharp, **kw)
    if motion not in TURN_RISE_LENGTHS or not level_out:
        return paths
    pitched = np.flatnonzero(np.abs(rotation[:, 1, 0]) > LEVEL_OUT)
    if len(pitched):
        flat = rotation[pitched, :, 0].copy()
        flat[:, 1] = 0.0
        level = plan_paths(table, species[pitched], position[pitched], frame_from_forward(flat), motion,
                           np.asarray(side)[pitched], sharp=sharp, **{k: np.asarray(v)[pitched] for k, v in kw.items()})
        lift = paths[pitched, 1, 1] - position[pitched, 1]
        paths[pitched, 2:] = level[:, 2:]
        paths[pitched, 2:, 1] += lift[:, None]
    return paths


def _started(st, ids, before) -> np.ndarray:
    """Indices into fish ids (K,) of those that started a motion since before (their `AsBefore`)."""
    b = before.state
    return np.flatnonzero((st.motion[ids] != b.motion) | (st.stage[ids] != b.stage) | (st.on_path[ids] != b.on_path))


@dataclass
class AsBefore:
    """Fish as they were before this decision's starts: their state (a `FishState.take`) and what the brain keeps
    of each that a start changes, so that a start undone (`Brain._undo`) leaves no trace but one: the fish waits
    as it was (left with its start's step, a fish that waited would count its next hold as a start held at once)."""

    # Not `backed`: a back-off out of tries that another fish's turn undid still counts, and out of tries again the
    # fish creeps or waits (`_avoid`) rather than backing off afresh (restoring it, the mixed tank's seeds 1-10 held
    # 604 times in 20 s, not 552, with level turns: seed 3's goldfish backed off and was undone over and over,
    # 133 -> 244, seed 8 89 -> 27; with climbing turns and the climbing step 878, not 799)
    KEPT = ("tries", "started_at", "taken", "straight_from")
    state: object
    brain: dict

    @classmethod
    def of(cls, st, brain, ids) -> AsBefore:
        return cls(st.take(ids), {name: getattr(brain, name)[ids] for name in cls.KEPT})

    def restore(self, st, brain, ids, rows) -> None:
        """Fish ids[rows] put back as they were (ids: the fish this was taken of)."""
        st.put(ids[rows], self.state.take(rows))
        for name, kept in self.brain.items():
            getattr(brain, name)[ids[rows]] = kept[rows]


@dataclass
class Brain:
    """The behaviour callable of a tank `Simulation`: sense → decide for the fish whose turn it is this step."""

    world: object
    params: object  # BehaviourModel
    seed: int
    placed_altitude: np.ndarray = None  # (N,) m preferred heights above the bed chosen by the placement (nan: none)
    fish_clearance: float = 0.0
    rng: np.random.Generator = None
    chosen: Counter = field(default_factory=Counter)  # motions started, by kind
    stuck: int = 0  # decisions where no candidate was free (the fish braked or stayed)
    waited: int = 0  # fish at rest that waited (their start undone) for a fish at rest in contact to go first
    waits: int = 0  # fish at rest out of tries, held by fish and with no room to back off, that waited WAIT_S
    replanned: int = 0  # candidates begun again from where the fish is, the one it was on (not counted in chosen)
    rail: Rail = None  # holds a fish still before it comes too near anything (`rail.Rail`)
    timings: Counter = field(default_factory=Counter)  # s spent deciding and in the rail (within "behaviour")
    slot: np.ndarray = None
    every: int = 0
    altitude: np.ndarray = None
    dt: float = 0.0
    width: np.ndarray = None  # (S,) m, widest half axis of each species' body
    grid: object = None  # `sense.Grid` of the heads at this step's decisions
    nb: object = None  # this step's `sense.Neighbours`

    def setup(self, sim, dt):
        n = sim.state.n
        self.rng = np.random.default_rng(self.seed + 7919)
        self.dt = dt
        self.every = max(1, int(round(self.params.decision_interval_s / dt)))
        batches = max(1, min(self.every, round(self.every * dt / BATCH_S)))
        offsets = np.round(np.arange(batches) * self.every / batches).astype(np.int64)
        self.slot = offsets[self.rng.integers(0, batches, n)]
        self.rank = self.rng.permutation(n).astype(float)  # who goes first of two fish at rest in each other's way
        lo, hi = self.world.preferred_heights(self.params.altitude_m, sim.table.length_m[sim.state.species])
        self.altitude = self.rng.uniform(lo, hi, n)  # (lo ≤ hi: the scenario refuses a reversed range)
        if self.placed_altitude is not None:  # fish placed at random start at the heights they prefer
            self.altitude = np.where(np.isnan(self.placed_altitude), self.altitude, self.placed_altitude)
        self.width = np.array([max(max(s.half_width), max(s.half_height)) for s in sim.table.species]) * \
            sim.table.length_m
        lib = sim.library
        self.ids = {name: lib.id(name) for name in lib.names}
        self.candidates = tuple(c for c in CANDIDATES if c.motion in self.ids)
        self.candidate_motion = np.array([self.ids[c.motion] for c in self.candidates])
        assert len(self.candidates) < 63  # `refused` holds one bit per candidate
        self.sharp = np.array([c.sharp for c in self.candidates])
        self.taken = np.full(n, -1, np.int64)  # the candidate each fish's motion was started as (−1: none; SWAM_ON)
        self.started_at = np.zeros(n, np.int64)  # step each fish's motion was started at
        self.refused = np.zeros(n, np.int64)  # bit c: each fish was held near the world on candidate c at rest
        self.refused_at = np.zeros((n, 3))  # where the first of those was (forgotten FORGET_LENGTHS from there)
        self.straight_from = np.full((n, 3), np.inf)  # where each fish last swam on from rest (inf: not since)
        self.no_straight = np.zeros(n, bool)  # swimming on from there was blocked by the world near there
        brake = lib.motions[self.ids["brake"]]
        self.rest_stage = next(i for i, stage in enumerate(brake.stages) if stage.end == "never")
        self.back_stage = next((i for i, stage in enumerate(brake.stages) if stage.reverse > 0), None)
        self.creep_stage = next((i for i, stage in enumerate(brake.stages) if stage.reverse < 0), None)
        # what the brake's fin-driven stages count as, in `chosen`
        self.fin_moves = {self.back_stage: "back-off", self.creep_stage: "creep"}
        self.tries = np.zeros(n, np.int64)  # starts at rest held at once, one after another (`MAX_TRIES`)
        self.hold_seen = np.full(n, -1, np.int64)  # the step of the last hold each fish's tries counted
        self.wait_until = np.zeros(n, np.int64)  # the step each fish waits at rest until (`WAIT_S`)
        self.backed = np.zeros(n, bool)  # backed off out of tries since it last swam on (`Brain._avoid`)
        self.rail = Rail(self.world, self.ids["brake"], self.rest_stage)

    def __call__(self, sim, dt) -> None:
        if self.rng is None:
            self.setup(sim, dt)
        elif not math.isclose(dt, self.dt, rel_tol=1e-9):  # the decision slots, the guard's step reach and the
            # rail's trials are set up for one dt (a dt made another way may differ from it in the last bits)
            raise FishmotionError(f"a tank steps with the dt of its first step ({self.dt:g} s), got {dt:g} s")
        st = sim.state
        table, p = sim.table, self.params
        length = table.length_m[st.species]
        width = self.width[st.species]
        cell = grid_cell_size(self.world.size, NEIGHBOUR_CELL_M)
        brake = st.motion == self.ids["brake"]
        # backing off or creeping (a stage whose fins move it): it decides again once it is at rest
        backing = sim.library.reverse[st.motion, st.stage] != 0.0
        resting = brake & ~backing & (st.speed <= 0.05 * table.cruise_speed_mps[st.species])
        self.grid = build_grid(st.position, self.world.size, cell, self.grid)  # last step's arrays, refilled
        nb = self.nb = Neighbours(self.grid, st.position,
                        np.ascontiguousarray(st.forward), st.speed, length, width, p.neighbour_horizon_s,
                        st.path, st.path_arc, st.path_s, st.on_path, max(1.0, p.fish_clearance_lengths),
                        np.where(resting, self.rank, -1.0))
        due = (self.slot == sim.steps % self.every) & ~backing & (self.wait_until <= sim.steps)
        idx = np.flatnonzero(due)
        t0 = time.perf_counter()
        if len(idx):
            self._decide(sim, nb, idx, length, p)
        t1 = time.perf_counter()
        self.rail(sim, nb, length, width, dt)
        self.timings["decide"] += t1 - t0
        self.timings["rail"] += time.perf_counter() - t1

    def _decide(self, sim, nb, idx, length, p):
        st = sim.state
        L = length[idx]
        speed = st.speed[idx]
        need_w = p.clearance_lengths * L + p.clearance_m
        need_f = p.fish_clearance_lengths * L
        resting = nb.yield_rank[idx] >= 0
        worked = ~resting & ((sim.steps - self.started_at[idx]) * self.dt > HELD_AT_ONCE_S)
        self.tries[idx[worked]] = 0  # swimming again: its last start was not held at once
        self.backed[idx[worked]] = False
        held = self.hold_seen[idx] if self.rail.held_at is None else self.rail.held_at[idx]  # (none before a step)
        since = held - self.started_at[idx]  # steps from its start to its last hold
        held_once = resting & (held > self.hold_seen[idx]) & (since >= 0) & (since * self.dt <= HELD_AT_ONCE_S)
        self.hold_seen[idx] = held
        self.tries[idx[held_once]] = np.minimum(self.tries[idx[held_once]] + 1, MAX_TRIES)
        # swimming on from rest and held at once by the world is blocked there, as if the sweep had found it so (an
        # eel held pitched 4 mm from a cube swam on and was held at once, and backed off and was held, for 7 s)
        if self.rail.held_by_world is not None:
            self.no_straight[idx] |= held_once & (self.taken[idx] == SWAM_ON) & self.rail.held_by_world[idx]
        at_rest = idx[resting]
        before = AsBefore.of(st, self, at_rest)  # for `_one_at_a_time` and `_touching_wait`
        # a fish at rest looks as far as it will once cruising: else it swims on, is blocked a moment later and
        # brakes again (six 30 s runs: 34 fish ended within a body length of where they were 5 s before when it
        # looked as at half cruising speed, 19 so)
        cruise = sim.table.cruise_speed_mps[st.species[idx]]
        look = p.look_ahead_lengths * L + p.look_ahead_s * np.where(resting, np.maximum(speed, cruise), speed)
        on = st.on_path[idx]
        # off a path: the straight run ahead; on a path: the rest of the path (neighbours may have moved in)
        paths = np.where(on[:, None, None], st.path[idx], straight_paths(st.position[idx], st.forward[idx], look))
        t0 = _path_t(idx, on, st.path_arc, st.path_s)
        # a fish at rest (held still among others, or braked) asks less room of other fish for its way out:
        # whatever it takes, the guard rail keeps its body clear of theirs
        need_f = np.where(resting, RESTING_ROOM * need_f, need_f)
        # ahead_f is used only as clear or not, and (as current_f, below) where it is not: exact below need_f
        ahead_w, ahead_f = sweep(self.world, paths, np.where(on, 0.6 * look, 0.0), L, speed, idx, nb, t0,
                                 rank=nb.yield_rank[idx], world_too=~on, need_f=need_f)
        # the world too near only where the body lies now (a tail against the wall behind it) does not block the
        # way ahead: the run is swept again from a body length on, once the body has left where it lies (an eel
        # given 9 mm from the wall behind it braked at once in open water); the rail watches that first length
        # (at rest too, where its body has the room it asks of the world now, as the guard measured it: an eel at
        # rest 14 cm from a wall, parallel to it, asked 6 cm more at its tail for the beat, and backed off 2 cm at
        # a time for 30 s; one whose body lies nearer takes its own ways out)
        guard = getattr(sim, "guard", None)
        roomy = ~resting if guard is None or guard.body_clearance is None else \
            ~resting | (guard.body_clearance[idx] >= need_w)
        behind = np.flatnonzero(~on & roomy & (ahead_w < need_w) & (look > L))
        if len(behind):
            ahead_w[behind] = sweep(self.world, straight_paths(st.position[idx[behind]] + st.forward[idx[behind]] *
                                                               L[behind, None], st.forward[idx[behind]],
                                                               look[behind] - L[behind]),
                                    np.zeros(len(behind)), L[behind], speed[behind], idx[behind], nb,
                                    need_f=np.zeros(len(behind)))[0]
        # a path was swept against the (fixed) world when it was chosen; on it only other fish can get in the way
        clear = ((ahead_w >= need_w) | on) & (ahead_f >= need_f)
        # a fish that swam on from rest and was blocked by the world again near there does not swim on there again
        # (FORGET_LENGTHS): it turns or backs off (a trout in paper-50 swam on, braked 0.15 m on, backed off four
        # times in 4 s, and swam on again, for 15 s; its run ahead cleared the world by just what it asks at rest)
        near_from = np.linalg.norm(st.position[idx] - self.straight_from[idx], axis=1) < FORGET_LENGTHS * L
        cruising = st.motion[idx] == self.ids["cruise"]
        self.no_straight[idx] |= ~resting & ~on & cruising & near_from & (ahead_w < need_w)
        self.no_straight[idx] &= near_from
        self.straight_from[idx[~near_from]] = np.inf
        # at rest, the way ahead free: swim on — unless its last MAX_TRIES starts were each held at once: then it
        # is blocked, and backs off where it can (`_avoid`). Swimming on is a try like any other (when it reset
        # the count, a goldfish at rest 5 cm behind an eel's tail swam on into it while the eel turned, both held
        # together every 0.05 s for 15 s of a 30 s run, 614 holds of the run's 950)
        resume = resting & ~on & (ahead_w >= need_w) & (ahead_f >= need_f) & ~self.no_straight[idx] & \
            (self.tries[idx] < MAX_TRIES)
        if resume.any():
            self._start_motion(sim, idx[resume], self.ids["cruise"])
            self.taken[idx[resume]] = SWAM_ON
            self.straight_from[idx[resume]] = st.position[idx[resume]]
            self.chosen["cruise"] += int(resume.sum())
        blocked = ~clear | (resting & ~resume)
        u = self.rng.random((len(idx), 4))  # drawn for every due fish, so the stream does not depend on outcomes
        jitter = self.rng.random((len(idx), len(self.candidates))) * JITTER
        turned = 1.0 - TURN_SPREAD * self.rng.random((len(idx), len(self.candidates)))
        free = ~blocked & ~on
        if blocked.any():
            keep = on  # on a path that is clear of the world
            self._avoid(sim, nb, idx[blocked], look[blocked], need_w[blocked], need_f[blocked], jitter[blocked],
                        turned[blocked], resting[blocked], keep[blocked], ahead_f[blocked], held_once[blocked])
        if free.any():
            self._cruise(sim, nb, idx[free], look[free], need_w[free], need_f[free], u[free])
            # a fish that swam on from rest and at once started something else (a climb, a burst) chose that alone
            self.chosen["cruise"] -= int((st.motion[idx[resume]] != self.ids["cruise"]).sum())
        if len(at_rest) > 1:
            self._one_at_a_time(sim, nb, at_rest, before)
            self._touching_wait(sim, nb, at_rest, before)

    def _touching(self, sim, f):
        """The pairs of fish f (K,) whose bodies lie within CONTACT_M of each other as the guard measured them
        last: (a, b) indices into f, and the midline points (0 at the head tip) of each nearest the other."""
        guard = getattr(sim, "guard", None)
        none = (np.zeros(0, np.int64),) * 4
        if guard is None or guard.pair_gap is None or len(guard.pairs) == 0:
            return none
        slot = np.full(sim.state.n, -1, np.int64)
        slot[f] = np.arange(len(f))
        a, b = slot[guard.pairs[:, 0]], slot[guard.pairs[:, 1]]
        rows = np.flatnonzero((a >= 0) & (b >= 0) & (guard.pair_gap < CONTACT_M))
        if len(rows) == 0:
            return none
        a, b = a[rows], b[rows]
        pa, pb = guard.points[f[a]], guard.points[f[b]]  # (R, P, 3)
        ra, rb = guard.radius[sim.state.species[f[a]]], guard.radius[sim.state.species[f[b]]]  # (R, P)
        gap = np.linalg.norm(pa[:, :, None] - pb[:, None], axis=3) - ra[:, :, None] - rb[:, None]
        at = gap.reshape(len(rows), -1).argmin(axis=1)
        return a, b, at // gap.shape[2], at % gap.shape[2]

    def _touching_wait(self, sim, nb, ids, before):
        """Of two fish at rest (ids (K,), as they were: before, their `AsBefore`) whose bodies
        lie within CONTACT_M of each other (as the guard measured them last) that have both started a motion
        now, one waits — the one held at once on its last start, where only one was (so two held in turn take
        turns), else the one of lower rank: each start first moves the body a little toward what it lies against
        (the frozen wave dying down, the pose changing, before the body moves off), and two such starts together
        were held again at once, over and over (a goldfish's head against an eel's tail, 258 holds each in 13 s).
        `_one_at_a_time` has dealt with a head facing into a body."""
        st = sim.state
        started = _started(st, ids, before)
        if len(started) < 2:
            return
        f = ids[started]
        a, b, _, _ = self._touching(sim, f)
        if len(a) == 0:
            return
        # the one held at once on its last start (tries counted since) waits, where only one was; else the one of
        # lower rank
        held = before.brain["tries"][started] > 0
        a_waits = np.where(held[a] != held[b], held[a], self.rank[f[a]] < self.rank[f[b]])
        lower = np.unique(np.where(a_waits, a, b))
        self.waited += len(lower)
        self._undo(sim, nb, ids, started[lower], before)

    def _undo(self, sim, nb, ids, rows, before):
        """The starts of fish ids[rows] undone: they wait, as they were before (the `AsBefore` of ids)."""
        st = sim.state
        kinds, counts = np.unique(np.stack([st.motion[ids[rows]], st.stage[ids[rows]]]), axis=1, return_counts=True)
        for (motion, stage), count in zip(kinds.T, counts, strict=True):  # once per motion started
            fin_move = self.fin_moves.get(stage) if motion == self.ids["brake"] else None
            self.chosen[fin_move or sim.library.names[motion]] -= int(count)
        before.restore(st, self, ids, rows)
        nb.restarted(ids[rows])

    def _one_at_a_time(self, sim, nb, ids, before):
        """Of two fish at rest (ids (K,), as they were: before, their `AsBefore`) in contact that
        have both started a motion now, one goes first. Each chose its way with the other predicted still, and
        started together both were held again at once, over and over (a pair head to tail in paper-fig13 made
        345 of a 60 s run's 495 holds so). Where the one in front swims straight on, it goes and the one facing
        into it waits. Where it turns, it would swing its tail into the other's head: the one facing into it backs
        off first, where the water behind it is clear (and no third fish faces into it), and the one in front
        waits; where the rail would hold its back-off at once (`_fin_move_held`), it creeps on instead, where the
        rail would not hold that; else the one facing waits, and the one in front swims straight on instead, out
        of contact."""
        st = sim.state
        started = _started(st, ids, before)
        if len(started) < 2:
            return
        f = ids[started]
        length = sim.table.length_m[st.species[f]]
        contact = self.width[st.species[f]] + 0.5 * CONTACT_M
        heads = np.ascontiguousarray(st.position[f])
        grid = build_grid(heads, self.world.size, grid_cell_size(self.world.size, 2.0 * (length + contact).max()))
        partner = np.empty(len(f), np.int64)
        facing_into(heads, np.ascontiguousarray(st.forward[f]), length, contact, self.rank[f], grid.start, grid.order,
                    grid.cell, grid.dims, CONTACT_TIE_M, partner)
        # straight bodies miss a bent one's contact (an eel's head touched another's bent rear, 0.27 mm apart by
        # the guard, lying 85 mm off its straight body): the guard's real bodies, where a head end touches
        a, b, at_a, at_b = self._touching(sim, f)
        for x, y, at_x, at_y in ((a, b, at_a, at_b), (b, a, at_b, at_a)):
            head_on = (at_x < HEAD_END) & (at_y >= HEAD_END) & (partner[x] < 0)
            partner[x[head_on]] = y[head_on]
        facing = np.flatnonzero(partner >= 0)  # into f: the fish that face into another, and those (front)
        if len(facing) == 0:
            return
        front = partner[facing]
        creeps = (st.motion[f[front]] == self.ids["brake"]) & (st.stage[f[front]] == self.creep_stage)
        straight = ((st.motion[f[front]] == self.ids["cruise"]) & ~st.on_path[f[front]]) | creeps
        faced = np.zeros(len(f), bool)
        faced[front] = True
        backs_here = ~straight & ~faced[facing]  # of facing: may back off
        creeps_here = np.zeros(len(facing), bool)  # or creep on, where backing off would be held at once
        if self.back_stage is None:
            backs_here[:] = False
        elif backs_here.any():
            may = np.flatnonzero(backs_here)
            room = self._room_to_move(sim, nb, f[facing[may]], length[facing[may]])
            held = room & self._fin_move_held(sim, f[facing[may]], self.back_stage)
            backs_here[may] = room & ~held
            if self.creep_stage is not None and held.any():
                creeps_here[may[held]] = ~self._fin_move_held(sim, f[facing[may[held]]], self.creep_stage)
        moves_here = backs_here | creeps_here
        backs, creeps = np.zeros(len(f), bool), np.zeros(len(f), bool)
        waits, ahead = np.zeros(len(f), bool), np.zeros(len(f), bool)
        backs[facing[backs_here]] = True
        creeps[facing[creeps_here]] = True
        waits[facing[~moves_here]] = True
        waits[front[moves_here]] = True
        ahead[front[~straight & ~moves_here]] = True
        waits &= ~(backs | creeps)
        ahead &= ~(backs | creeps | waits)
        self._undo(sim, nb, ids, started[waits | backs | creeps | ahead], before)
        self._back_off(sim, f[backs])
        self._back_off(sim, f[creeps], creep=True)
        if ahead.any():
            self._start_motion(sim, f[ahead], self.ids["cruise"])
            self.chosen["cruise"] += int(ahead.sum())
        self.waited += int(waits.sum())

    def _back_off(self, sim, ids, creep=False):
        """Fish ids (K,) back off with their pectoral fins (the brake's back stage), or creep forward (its creep
        stage); their tries start again."""
        if len(ids):
            enter(sim.library, sim.state, ids, self.ids["brake"], self.creep_stage if creep else self.back_stage)
            self.started_at[ids] = sim.steps  # a start like any other: held at once, it counts as a try
            self.taken[ids] = -1
            self.chosen[self.fin_moves[self.creep_stage if creep else self.back_stage]] += len(ids)
            self.tries[ids] = 0

    @staticmethod
    def _params(cand, L):
        """plan_paths keyword arrays (K,) of a candidate for fish of lengths L (K,)."""
        kw = {}
        if cand.angle_deg is not None:
            kw["angle_deg"] = np.full(len(L), cand.angle_deg)
        if cand.offset_lengths is not None:
            kw["offset_m"] = cand.offset_lengths * L
        if cand.height_lengths is not None:
            kw["height_m"] = cand.height_lengths * L
        return kw

    def _plan(self, sim, ids, cand, L, height=None):
        """Paths (K, 4, 3) of candidate cand for fish ids (K,) of lengths L (K,), and their parameters; height
        (K,) m, if given, in place of the candidate's."""
        st = sim.state
        kw = self._params(cand, L)
        if height is not None:
            kw["height_m"] = height
        paths = plan_paths(sim.table, st.species[ids], st.position[ids], st.rotation[ids], cand.motion,
                           np.full(len(ids), cand.side), **kw)
        return paths, kw

    def _free(self, sim, nb, ids, paths, extension, need_w, need_f):
        L = sim.table.length_m[sim.state.species[ids]]
        speed = np.maximum(sim.state.speed[ids], 0.5 * sim.table.cruise_speed_mps[sim.state.species[ids]])
        w, f = sweep(self.world, paths, extension, L, speed, ids, nb, need_f=need_f)  # only free or not matters
        return (w >= need_w) & (f >= need_f)

    def _on_already(self, st, ids, choice) -> np.ndarray:
        """(K,) bool: is fish ids[k] on the path of candidate choice[k] (an index into the candidates), as a
        decision started it: its motion, side and parameters?"""
        return st.on_path[ids] & (self.taken[ids] == choice) & (st.motion[ids] == self.candidate_motion[choice])

    def _start(self, sim, ids, cand, kw, side=None, paths=None, choice=None):
        """Start cand's motion for fish ids (K,) with parameters kw (K,) each and side (K,) (default cand's);
        paths (K, 4, 3): theirs as planned with those parameters, if planned already; choice (K,): which of the
        candidates each is, if one. One it is on already (`_on_already`) is begun again from where the fish is:
        counted as replanned, not as a motion chosen."""
        st = sim.state
        side = np.full(len(ids), cand.side) if side is None else side
        again = np.zeros(len(ids), bool) if choice is None else self._on_already(st, ids, choice)
        names = {"angle_deg": "angle", "offset_m": "offset", "height_m": "height"}
        params = {names[key]: value for key, value in kw.items()}
        self._start_motion(sim, ids, self.ids[cand.motion], side, paths=paths, **params)
        self.taken[ids] = -1 if choice is None else choice
        self.chosen[cand.motion] += int((~again).sum())
        self.replanned += int(again.sum())

    def _start_motion(self, sim, ids, motion_id, *args, **kw):
        """`start_motion_of`, and the neighbours' boxes of predicted heads made again for those fish: later sweeps
        of this step predict them along their new paths. A fish still backing (the stop after a back-off) starts
        from rest: the fins end the backward glide, and a path is never followed backward."""
        st = sim.state
        st.speed[ids[st.speed[ids] < 0.0]] = 0.0
        start_motion_of(sim.library, sim.table, st, ids, motion_id, *args, **kw)
        self.taken[ids] = -1  # (`_start` sets the candidate)
        self.started_at[ids] = sim.steps
        self.nb.restarted(ids)

    def _begin(self, sim, ids, name):
        """Start the pathless motion name for fish ids (K,) at once (past its lead-in)."""
        self._start_motion(sim, ids, self.ids[name])
        _skip_lead_in(sim.library, sim.state, ids, self.ids[name])
        self.chosen[name] += len(ids)

    def _start_choices(self, sim, ids, choice, plans, paths):
        """Start candidate choice[k] (−1: none) for fish ids[k], one start per motion kind; plans[c] holds the
        parameter arrays of candidate c for all of ids, paths[c] (K, 4, 3) their paths."""
        for motion in dict.fromkeys(c.motion for c in self.candidates):  # once per motion kind
            cs = [c for c, cand in enumerate(self.candidates) if cand.motion == motion]
            pick = np.flatnonzero(np.isin(choice, cs))
            if len(pick) == 0:
                continue
            rows = np.searchsorted(cs, choice[pick])  # which of this kind's candidates each fish took
            kw = {key: np.stack([plans[c][key] for c in cs])[rows, pick] for key in plans[cs[0]]}
            side = np.array([self.candidates[c].side for c in cs])[rows]
            self._start(sim, ids[pick], self.candidates[cs[0]], kw, side, paths[choice[pick], pick], choice[pick])

    def _avoid(self, sim, nb, ids, look, need_w, need_f, jitter, turned, resting, keep, current_f, held_once):
        """Blocked fish: the feasible candidate of least cost, else brake (or stay at rest). turned (K, C): the
        fraction of its angle each turn candidate turns (`TURN_SPREAD`); held_once (K,): held at once on its last
        start at rest (`HELD_AT_ONCE_S`)."""
        st, table = sim.state, sim.table
        L = table.length_m[st.species[ids]]
        extension = 0.6 * look
        # what blocks: the sea bed (climb), the surface (dive), a wall (turn away)
        probe = st.position[ids] + st.forward[ids] * look[:, None]
        bed = probe[:, 1] - self.world.seabed.height_at(probe[:, 0], probe[:, 2]) < need_w + L
        top = self.world.size[1] - probe[:, 1] < need_w + L
        wall = np.minimum(probe[:, [0, 2]], self.world.size[[0, 2]] - probe[:, [0, 2]]).min(axis=1) < need_w + L
        cost = np.full((len(ids), len(self.candidates)), np.inf)
        room_w = np.empty_like(cost)  # margins to the world and to fish per candidate, for a last resort
        room_f = np.empty_like(cost)
        plans = [self._params(cand, L) for cand in self.candidates]
        # where turns climb, a fish off its height makes for it as it turns; one at rest takes its way out level (its
        # start is the delicate part: `Brain._one_at_a_time`)
        off_height = np.zeros(len(ids), bool)
        if self.params.turns_climb:
            error, climb, dive = self._height_wanted(sim, ids, look)
            off_height = (climb | dive) & ~resting
        for c, plan in enumerate(plans):  # once per candidate kind
            if "angle_deg" in plan:
                plan["angle_deg"] = plan["angle_deg"] * turned[:, c]
            if self.params.turns_climb and self.candidates[c].motion in TURN_RISE_LENGTHS:
                plan["height_m"] = self._rise(self.candidates[c].motion, error, off_height, L)
        k, n_c = len(ids), len(self.candidates)
        paths = np.empty((n_c, k, 4, 3))

        def plan_rows(rows, which):  # paths[c, rows] of the candidates which, as plans[c] has them: one plan per kind
            for motion, sharp in dict.fromkeys((self.candidates[c].motion, self.candidates[c].sharp) for c in which):
                cs = [c for c in which if (self.candidates[c].motion, self.candidates[c].sharp) == (motion, sharp)]
                kw = {key: np.concatenate([plans[c][key][rows] for c in cs]) for key in plans[cs[0]]}
                side = np.repeat([self.candidates[c].side for c in cs], len(rows))
                fish = ids[rows]
                paths[np.ix_(cs, rows)] = _turn_paths(
                    table, np.tile(st.species[fish], len(cs)), np.tile(st.position[fish], (len(cs), 1)),
                    np.tile(st.rotation[fish], (len(cs), 1, 1)), motion, side, sharp=sharp,
                    level_out=self.params.turns_climb, **kw).reshape(len(cs), len(rows), 4, 3)

        plan_rows(np.arange(k), range(n_c))
        base = np.empty((k, n_c))
        for c, cand in enumerate(self.candidates):  # once per candidate kind
            base[:, c] = cand.cost - BED_BONUS * ((cand.motion == "ascend") & bed) - \
                BED_BONUS * ((cand.motion == "descend") & top) - WALL_BONUS * ((cand.motion == "l-turn") & wall)
        base += jitter
        # a fish the guard rail held near the world on a candidate it started at rest does not take that one again
        # near where it was held (FORGET_LENGTHS): its sweep found it free, its real, bent body came too near (a
        # trout C-turning from rest 4 cm from a wall was held so every 0.14 s for 14 s of a 60 s paper-fig13 run).
        # All it was held on there, not the last alone: a trout held bent by a wall swapped between the sharp climb
        # and the sharp dive, held 159 times in 8 s. Not where fish held it: they move off, and two trout at rest
        # 10 cm apart that each refused their last candidate swapped between two, held together every 0.05 s for 20 s
        held_on = held_once & (self.taken[ids] >= 0)
        if held_on.any():
            held_on[held_on] = self.rail.held_by_world[ids[held_on]]
            first = held_on & (self.refused[ids] == 0)
            self.refused_at[ids[first]] = st.position[ids[first]]
            self.refused[ids[held_on]] |= 1 << self.taken[ids[held_on]]
        away = np.linalg.norm(st.position[ids] - self.refused_at[ids], axis=1) >= FORGET_LENGTHS * L
        self.refused[ids[away]] = 0
        # nor, at rest, a sharp climb or dive: its real body, starting up (or down) so steeply, swung into fish
        # close by (two eels at rest 0.2 m apart that took them were held together every 0.05 s for 12 s of 30)
        steep = resting[:, None] & self.sharp
        barred = steep | ((self.refused[ids, None] >> np.arange(n_c)) & 1).astype(bool)  # (K, C)
        spent = barred.all(axis=1)  # held on every one there: it starts over
        self.refused[ids[spent]] = 0
        barred[spent] = steep[spent]
        base[barred] = np.inf
        # candidates are swept cheapest first: the FIRST_ROUND of least bound for every fish, then LATER_ROUND at a
        # time in order of bound for the fish where one could still cost less than the best free one found (a
        # cost is base − 0.5·min(w, L) ≥ base − 0.5 L): the same choice as sweeping all
        w, f = np.full((k, n_c), -np.inf), np.full((k, n_c), -np.inf)
        bound = base - 0.5 * L[:, None]
        speed = np.maximum(st.speed[ids], 0.5 * table.cruise_speed_mps[st.species[ids]])
        order = np.argsort(bound, axis=1)

        def sweep_pairs(r, c):  # candidate c[j] of fish r[j]: clearances, and the cost where it is free
            # the clearance to fish is exact below need_f only: enough to choose, and for the last resorts, which
            # read it only for candidates clear of the world (not free, so below need_f); the body follows the
            # head's track (a body laid along the tangent swings its tail at a wall the turn leaves)
            w[r, c], f[r, c] = sweep(self.world, paths[c, r], extension[r], L[r], speed[r], ids[r], nb,
                                     rank=nb.yield_rank[ids[r]], need_f=need_f[r], train=True)
            free = (w[r, c] >= need_w[r]) & (f[r, c] >= need_f[r])
            cost[r[free], c[free]] = base[r[free], c[free]] - 0.5 * np.minimum(w[r[free], c[free]], L[r[free]])

        first = min(FIRST_ROUND, n_c)
        sweep_pairs(np.repeat(np.arange(k), first), order[:, :first].ravel())
        # then, LATER_ROUND at a time in order of bound, those whose bound lies below the first round's best (as
        # sweeping all of them at once did) and at or below the best found since: one above that cannot cost
        # less, so the choice (ties included) is the one sweeping them all gives. A fish with none free sweeps all
        # (its best stays inf), so the margins its last resorts read are as before; the others' are not read
        limit = cost.min(axis=1)[:, None]
        for done in range(first, n_c, LATER_ROUND):
            later = order[:, done:done + LATER_ROUND]
            bound_now = np.take_along_axis(bound, later, axis=1)
            r, j = np.nonzero((bound_now < limit) & (bound_now <= cost.min(axis=1)[:, None]))
            if len(r) == 0:  # bounds grow along order: no later candidate qualifies either
                break
            sweep_pairs(r, later[r, j])
        # one that found nothing free turning toward its height takes its turns level instead, as one not off it
        # would (their paths, margins and plans replace the climbing ones, for the last resorts too)
        retry = np.flatnonzero(~np.isfinite(cost.min(axis=1)) & off_height)
        if len(retry):
            turning = [c for c, cand in enumerate(self.candidates) if cand.motion in TURN_RISE_LENGTHS]
            for c in turning:
                plans[c]["height_m"][retry] = 0.0
            plan_rows(retry, turning)
            rows, cands = np.repeat(retry, len(turning)), np.tile(turning, len(retry))
            open_ = np.isfinite(base[rows, cands])  # not barred
            sweep_pairs(rows[open_], cands[open_])
        room_w[:], room_f[:] = w - need_w[:, None], f - need_f[:, None]
        best = cost.argmin(axis=1)
        found = np.isfinite(cost[np.arange(len(ids)), best])
        stuck = ~found
        self.stuck += int(stuck.sum())
        # last resorts, the world first (it cannot move out of the way; other fish can): the world-free candidate
        # that leaves other fish most room, if it leaves more than the path the fish is on; else a fish on a path
        # keeps it (it is clear of the world, and the other fish replans too); else brake — and should the brake
        # not stop it in time, the guard rail holds it still before it touches anything
        hemmed = stuck & ~(room_w >= 0).any(axis=1)
        if hemmed.any():  # nothing leaves a long free run after it: accept one body length, then decide again
            sub = np.flatnonzero(hemmed)
            short = STOP_LENGTHS * L[sub]
            w2, f2 = sweep(self.world, paths[:, sub].reshape(-1, 4, 3), np.tile(short, n_c), np.tile(L[sub], n_c),
                           np.tile(np.maximum(st.speed[ids[sub]], 0.5 * table.cruise_speed_mps[st.species[ids[sub]]]),
                                   n_c), np.tile(ids[sub], n_c), nb, rank=np.tile(nb.yield_rank[ids[sub]], n_c))
            room_w[sub] = w2.reshape(n_c, -1).T - need_w[sub, None]
            room_f[sub] = f2.reshape(n_c, -1).T - need_f[sub, None]
        room_w[barred] = -np.inf
        world_ok = room_w >= 0
        best_ok = np.where(world_ok, room_f, -np.inf)
        switch = stuck & world_ok.any(axis=1) & (~keep | (best_ok.max(axis=1) > current_f - need_f + 0.005))
        # not to the candidate it is on: begun again at every pass, two trout side by side 60 mm apart crept
        # through their turns' first stages (112 turns in 8 s, 80 of them C-turns; 44 such restarts). A free one,
        # found above, is begun again: it is free
        roomiest = best_ok.argmax(axis=1)
        switch &= ~self._on_already(st, ids, roomiest)
        braking = st.motion[ids] == self.ids.get("brake", -1)  # already braking: let the brake go on
        brake = stuck & ~switch & ~keep & ~braking
        # a fish at rest hemmed in by the world tries the roomiest candidate (a different one now and then, by the
        # jitter), and the guard rail holds it again before that path comes too near anything; or, where that
        # leaves less than TRY_ROOM_M, backs off if the water behind it is clear
        last = stuck & ~switch & ~keep & resting
        back = np.zeros(len(ids), bool)
        tight = (last & ((room_w + need_w[:, None]).max(axis=1) < TRY_ROOM_M)) | \
            (resting & (switch | last | found) & (self.tries[ids] >= MAX_TRIES))
        # out of tries again after backing off out of them, held by fish, room ahead: it creeps forward on its
        # fins, its pose held (a trout at rest with its tail 0.5 mm from a resting eel's body was held on every
        # start 244 times from 28 s to 40 s: swimming on, its first tail beat swung into the eel; backing off, it
        # backed into it)
        creep = np.zeros(len(ids), bool)

        def instead(moves):  # the fish that back off, creep or wait start no candidate
            for starts in (last, switch, found):
                starts &= ~moves

        by_fish = ~self.rail.held_by_world[ids] if self.rail.held_by_world is not None else np.zeros(len(ids), bool)
        out_of_tries = tight & resting & (self.tries[ids] >= MAX_TRIES) & by_fish & self.backed[ids]
        if out_of_tries.any() and self.creep_stage is not None:
            creep[out_of_tries] = self._free_to_fin(sim, nb, ids[out_of_tries], L[out_of_tries], creep=True)
            tight &= ~creep
            instead(creep)
        if tight.any() and self.back_stage is not None:
            back[tight] = self._free_to_fin(sim, nb, ids[tight], L[tight])
            instead(back)
        # out of tries held by the world, no back-off free (it would back into the world, or be held at once): it
        # creeps forward, its pose held, where that is free, its tail following its body out of the contact (an eel
        # held pitched over a cube's edge, its tail 1.3 mm from the cube, was held at once on every start, swimming
        # on, turning, backing off, from 19.8 s to the end of a 30 s three-species run)
        walled = tight & ~back & resting & (self.tries[ids] >= MAX_TRIES) & ~by_fish
        if walled.any() and self.creep_stage is not None:
            creep[walled] = self._free_to_fin(sim, nb, ids[walled], L[walled], creep=True)
            instead(creep)
        wait = resting & ~back & ~creep & (self.tries[ids] >= MAX_TRIES) & by_fish
        if wait.any():
            instead(wait)
            self.tries[ids[wait]] = 0
            self.wait_until[ids[wait]] = sim.steps + np.round(WAIT_S * (1.0 + self.rank[ids[wait]] / len(self.rank)) /
                                                              self.dt).astype(np.int64)
            self.waits += int(wait.sum())
        pick_of = np.where(switch, roomiest, (room_w + 0.05 * L[:, None] * jitter).argmax(axis=1))
        self._start_choices(sim, ids, np.where(found, best, np.where(switch | last, pick_of, -1)), plans, paths)
        if brake.any() and "brake" in self.ids:
            self._begin(sim, ids[brake], "brake")  # a brake has no path: the fish leaves the one it was on
        self.backed[ids[back & (self.tries[ids] >= MAX_TRIES)]] = True
        self._back_off(sim, ids[back])
        self._back_off(sim, ids[creep], creep=True)

    def _free_to_fin(self, sim, nb, ids, L, creep=False) -> np.ndarray:
        """(K,) bool: may fish ids (K,) of lengths L back off (creep on): room behind them (ahead), and a first
        step the rail would not hold at once (`_fin_move_held`)?"""
        free = self._room_to_move(sim, nb, ids, L, ahead=creep)
        if free.any():
            free[free] = ~self._fin_move_held(sim, ids[free], self.creep_stage if creep else self.back_stage)
        return free

    def _fin_move_held(self, sim, ids, stage) -> np.ndarray:
        """(K,) bool: would the guard rail hold fish ids (K,) at once, backing off or creeping (the brake's stage
        stage), as its body came nearer another's (`rail.nearing_fish`) or the world (`rail.nearing_world`: an eel
        held pitched 3 mm from a cube backed off 70 times in 7 s, each held at once)? A head whose side lies
        against another body does not back out of it: the body behind the head, wider, moves into the contact (a
        goldfish's head 0.5 mm from an eel's flank came 0.005 mm nearer at the first step of backing; held at once
        at every decision, it made 295 of the mixed tank's 321 holds in 20 s at seed 8); creeping on, it kept its
        gap."""
        guard = getattr(sim, "guard", None)
        if guard is None or guard.points is None:
            return np.zeros(len(ids), bool)
        trial = sim.state.take(ids)
        enter(sim.library, trial, np.arange(len(ids)), self.ids["brake"], stage)
        points = step_tried(sim, trial, self.dt)
        return nearing_fish(guard, sim.state.species, ids, points) | nearing_world(guard, ids, points)

    def _room_to_move(self, sim, nb, ids, L, ahead=False):
        """(K,) bool: BACK_LENGTHS·L behind the tails of fish ids (K,) (straight bodies), or ahead of their heads,
        is clear of the world by clearance_m, and of other fish's bodies by BACK_FISH_M."""
        st = sim.state
        way = st.forward[ids] if ahead else -st.forward[ids]
        start = st.position[ids] if ahead else st.position[ids] - st.forward[ids] * L[:, None]
        paths = straight_paths(start, way, BACK_LENGTHS * L)
        zero = np.zeros(len(ids))
        width = self.width[st.species[ids]]
        # swept from the tail backward (the head forward) with that quarter of the body laid behind it: the rest
        # moves into water the body lay in, and the other end, perhaps against a wall, only away from it
        w, f = sweep(self.world, paths, zero, 0.25 * L, np.full(len(ids), 0.05), ids, nb, swing=zero,
                     need_f=width + BACK_FISH_M)
        return (w >= self.params.clearance_m) & (f - width >= BACK_FISH_M)

    def _height_wanted(self, sim, ids, look):
        """For fish ids (K,) looking look (K,) m ahead: (m below (+) or above (−) its preferred height over the
        highest sea bed on that run (no nearer the surface than 2 L), whether it wants to climb, to dive). Only a
        fish swimming level does: one pitched is on its way."""
        st, p = sim.state, self.params
        L = sim.table.length_m[st.species[ids]]
        pos = st.position[ids]
        probe = pos + st.forward[ids] * look[:, None]
        along = pos[:, None, :] + (probe - pos)[:, None, :] * np.linspace(0.0, 1.0, 4)[None, :, None]
        bed = self.world.seabed.height_at(along[..., 0], along[..., 2]).max(axis=1)
        target = np.minimum(bed + self.altitude[ids], self.world.ceiling(L))
        error = target - pos[:, 1]
        level = np.abs(st.forward[ids][:, 1]) < 0.2
        return error, level & (error > p.follow_bed_lengths * L), level & (error < -2 * p.follow_bed_lengths * L)

    def _rise(self, motion, error, wanted, L):
        """(K,) m a turn motion climbs (+) or dives: toward the preferred height where wanted, by at most
        TURN_RISE_LENGTHS; else none. None where turns do not climb (`turns_climb`)."""
        if not self.params.turns_climb:
            return None
        most = TURN_RISE_LENGTHS[motion] * L
        return np.where(wanted, np.clip(error, -most, most), 0.0)

    def _cruise(self, sim, nb, ids, look, need_w, need_f, u):
        """Free fish: follow the sea bed, and now and then burst, glide or turn unprompted."""
        st, p, lib = sim.state, self.params, sim.library
        L = sim.table.length_m[st.species[ids]]
        interval = self.every * self.dt  # s between decisions
        error, climb, dive = self._height_wanted(sim, ids, look)
        acted = np.zeros(len(ids), bool)

        def climb_or_dive():
            for most in (CLIMB_LENGTHS, CLIMB_STEP_LENGTHS):  # the whole way, else (refused) a step of it
                for name, sel in (("ascend", climb & ~acted), ("descend", dive & ~acted)):
                    if most < CLIMB_LENGTHS:  # (nearer than a step: refused already)
                        sel = sel & (np.abs(error) > most * L)
                    if sel.any() and name in self.ids:
                        climb_or_dive_by(name, sel, np.minimum(np.abs(error[sel]), most * L[sel]))

        def climb_or_dive_by(name, sel, height):
            sub = ids[sel]
            cand = Candidate(name, 1.0, 0.0, height_lengths=1.0)
            paths, kw = self._plan(sim, sub, cand, L[sel], height=height)
            ok = self._free(sim, nb, sub, paths, 0.6 * look[sel], need_w[sel], need_f[sel])
            if ok.any():
                self._start(sim, sub[ok], cand, {k: v[ok] for k, v in kw.items()}, paths=paths[ok])
                acted[np.flatnonzero(sel)[ok]] = True

        def unprompted_turn():  # a gentle C-turn to either side, only where its path is free
            turn = ~acted & (u[:, 0] < p.spontaneous_turn_per_s * interval)
            if not turn.any() or "c-turn" not in self.ids:
                return
            sub = ids[turn]
            angle = 30.0 + 60.0 * u[turn, 1]
            side = np.where(u[turn, 2] < 0.5, 1.0, -1.0)
            rise = self._rise("c-turn", error[turn], climb[turn] | dive[turn], L[turn])
            for s in (1.0, -1.0):  # once per side
                sel = side == s
                if not sel.any():
                    continue
                cand = Candidate("c-turn", s, 0.0, angle_deg=0.0)
                kw = {"angle_deg": angle[sel]} if rise is None else {"angle_deg": angle[sel], "height_m": rise[sel]}
                paths = _turn_paths(sim.table, st.species[sub[sel]], st.position[sub[sel]], st.rotation[sub[sel]],
                                    "c-turn", np.full(sel.sum(), s), level_out=p.turns_climb, **kw)
                ok = self._free(sim, nb, sub[sel], paths, 0.6 * look[turn][sel], need_w[turn][sel],
                                need_f[turn][sel])
                if ok.any():
                    self._start(sim, sub[sel][ok], cand, {k: v[ok] for k, v in kw.items()}, paths=paths[ok])
                    acted[np.flatnonzero(turn)[np.flatnonzero(sel)[ok]]] = True

        # where turns climb (`turns_climb`), a fish off its height that turns unprompted climbs or dives as it turns
        for act in (unprompted_turn, climb_or_dive) if p.turns_climb else (climb_or_dive, unprompted_turn):
            act()
        # burst-and-glide: a burst of tail beats, then gliding with a beat now and then, back to cruising later
        cruising = st.motion[ids] == self.ids["cruise"]
        burst_done = (st.motion[ids] == self.ids.get("burst", -1)) & (st.stage[ids] == lib.n_stages[
            self.ids.get("burst", 0)] - 1)
        gliding = st.motion[ids] == self.ids.get("glide", -1)
        start_burst = ~acted & cruising & (u[:, 3] < p.burst_per_s * interval)
        start_glide = ~acted & burst_done
        end_glide = ~acted & gliding & (u[:, 3] < p.glide_end_per_s * interval)
        for name, sel in (("burst", start_burst), ("glide", start_glide), ("cruise", end_glide)):
            if sel.any() and name in self.ids:
                self._begin(sim, ids[sel], name)


@numba.njit(cache=True)
def _path_t(ids, on, arc, s):
    """(K,) Bezier parameter of fish ids (K,) at arc length s (N,) along their paths, arc tables (N, 65), linear
    between samples; 0 where not on (K,) a path. (Reads each fish's table in place: gathering the 10k tables of
    a decision pass cost ~5 ms.)"""
    out = np.zeros(ids.shape[0])
    for k in range(ids.shape[0]):
        if on[k]:
            out[k] = arc_lookup(arc[ids[k]], s[ids[k]])[0]
    return out


def _skip_lead_in(lib, state, which, motion_id) -> None:
    """Motions made for single clips open with half a second of cruising (so a clip shows the change); a fish in
    the tank that has decided acts at once. which: bool (N,) or ids (K,) of the fish."""
    from ..motions import END

    first = lib.motions[motion_id].stages[0]
    if lib.n_stages[motion_id] > 1 and first.name == "cruise" and not first.path and first.end == "seconds" \
            and END["seconds"] == lib.end_kind[motion_id, 0]:
        enter(lib, state, which, motion_id, 1)
