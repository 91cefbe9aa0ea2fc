"""The guard rail: a fish whose next HOLD_S of motion would bring its body too near the world or another fish is
held still where it is (speed 0, the brake's rest stage) — the last resort that always exists. Choosing motions
that need no rail is `decide.Brain`'s work; the rail only makes sure nothing goes wrong in between.

A check sweeps the window ahead (the part of its path the fish will swim in HOLD_S at up to HOLD_SPEEDUP × its
speed, then straight on; or the straight run ahead) and the water the fish lies in now, with `sense.sweep`, against
the world and the neighbours' predicted bodies. The pose a held fish keeps was inside the window checked before,
so it is clear.

A window reaches HOLD_S ahead, so a fish need not be checked every step: it is checked RECHECK_S after its last
check (so at least HOLD_S − RECHECK_S of checked motion always lies ahead of it) or once it has swum half the
window checked (a fish speeding up from rest), and at once when its motion, stage or path changes (checked
against its neighbours' predicted motion, which has not changed) or when a fish within reach of it has been held
(its check assumed that neighbour would swim on).

A window is swept only for a fish near something: its head within its own reach of the world, its body within
the guard's exact_m (≥ 5 cm) of another body as measured after the last step, or a fish just held within reach;
and a fish whose body has just come within exact_m of another is checked at once, not at its next due check.
Windows are the early warning that holds a fish a little before it must be; the sensing and the trial step below
hold it before its real body comes too near, swept or not. (At paper-fig13's density nearly every fish has
another's head within a window's reach, so sweeping every fish so placed swept 1,000 windows a step of 10k fish;
90 are swept now. Twelve 30 s runs of paper-fig13 and paper-50: 874 holds before, 1,015 now, 0 violations in
both.)

The sweep lays a straight body behind the head with an allowance for the tail's swing; a bent body (a brake,
a turn) can come nearer than that. So the rail also senses, every step, each fish's real body as the guarantee
check (`guarantees.Guard`) measured it after each of the last two steps — its smallest clearance to the world
and its smallest gap to another body — and holds a fish whose clearance or gap, shrinking as fast as it did over
the last step, would fall below SENSE_WORLD_M or SENSE_FISH_M within SENSE_STEPS steps. A fish that moves and
lies near enough to something to reach those margins in one step has its next step tried first, on a copy of
it alone, and is held if that step would bring its real body nearer than those margins: nothing else sees how a
starting turn bends a body lying against a wall. A held fish holds still (the brake's rest stage keeps the wave,
speed and pose it is entered with), so nothing it lies beside can be reached by its body while it waits.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numba
import numpy as np

from ..play import enter, play
from ..propel import arc_lookup, propel
from ..skeleton import pose_now
from .guarantees import REACH_MARGIN
from .sense import heads_within, reach_grid, sweep
from .world import _clearance_many

HOLD_S = 0.1
RECHECK_S = 0.05  # s between checks of a fish whose motion and neighbours stay as they were
HOLD_SPEEDUP = 1.5  # the window is swept at up to this × the fish's speed (a burst starting)
HOLD_M = 0.005  # m added to the window: a fish at rest checks the water it lies in
HOLD_WORLD_M = 0.003  # m of clearance kept from the world
HOLD_FISH_M = 0.003  # and from other fish's bodies
# The window may ask this many body lengths more at the tail than at the head, for the beat and a turn's bend.
# The real body's bends are watched exactly by the sensing and the trial step below, so the window need not:
# fish still after 30 s (six seeds of paper-fig13 and paper-50, no violation in any): 28 % at 0.4 L, 12 % at
# 0.1 L, 9 % at none.
HOLD_SWING = 0.0
MARGIN_LENGTHS = 0.2  # fish clearances are exact this many body lengths out: more than widths + margins
SENSE_STEPS = 3  # steps ahead the body's measured approach is extrapolated
# what the measured approach must not cross: nearer than the sweep's margins (a fish held near the world or
# another fish may still turn its way out), but short of a violation and of the overlap tolerance
SENSE_WORLD_M = 0.001
SENSE_FISH_M = 0.0005
# A fish that moves from near something could bend its body into it before anything is measured (a C-turn's
# tail swings out ~15 mm in a step for a trout, ~28 mm for an eel: `guarantees.step_reach`): every fish that
# could reach the sensing margins in one step — within TRIAL_REACH × its step reach of the world, or of the two
# fastest fish's step reaches of another body — has its next step tried first (on a copy of the fish alone:
# play, propel, pose) and is held if that step would bring its body below SENSE_*_M and nearer than now.
TRIAL_REACH = REACH_MARGIN  # margin on the measured step reach: motions started from other poses and speeds


def step_tried(sim, trial, dt) -> np.ndarray:
    """Midline points (K, 17, 3) of the fish of trial (a `FishState.take`, moved by it) after their next step."""
    propel(sim.table, trial, play(sim.library, sim.table, trial, sim.cruise_id), dt)
    return pose_now(sim.table, sim.library, trial)


def nearing_world(guard, ids, points) -> np.ndarray:
    """(K,) bool: would fish ids (K,) with midline points points (K, 17, 3) lie nearer the world than SENSE_WORLD_M
    and nearer than now — held by the rail's trial step?"""
    c = guard.world_clearance_of(points)
    return (c < SENSE_WORLD_M) & (c < guard.body_clearance[ids])


def nearing_fish(guard, species, ids, points) -> np.ndarray:
    """(K,) bool: would fish ids (K,) with midline points points (K, 17, 3), every other fish as checked last, lie
    nearer another body than SENSE_FISH_M and nearer than now — held by the rail's trial step?"""
    g = guard.gaps_if(species, ids, points)
    return (g < SENSE_FISH_M) & (g < guard.body_gap[ids])


@numba.njit(cache=True)
def _windows(ids, go, position, forward, backing, length, on_path, path, arc, path_s, paths, span, extension):
    """Control points (K, 4, 3), Bezier span (K, 2) and straight extension (K,) of the next go (K,) m of fish ids.
    A fish backing off (backing (K,) bool) sweeps its body the other way: a run from its tail tip backward, the body
    laid behind that along the run's tangent (toward its head), as long as it is."""
    for a in range(ids.shape[0]):
        f = ids[a]
        if on_path[f]:
            total = arc[f, arc.shape[1] - 1]
            s1 = path_s[f] + go[a]
            paths[a] = path[f]
            span[a, 0] = arc_lookup(arc[f], path_s[f])[0]
            span[a, 1] = max(arc_lookup(arc[f], min(s1, total))[0], span[a, 0])
            extension[a] = max(s1 - total, 0.0)
        else:
            way = -1.0 if backing[a] else 1.0
            back = length[f] if backing[a] else 0.0
            for c in range(4):
                for d in range(3):
                    paths[a, c, d] = position[f, d] - forward[f, d] * back + way * forward[f, d] * go[a] * c / 3.0
            span[a, 0], span[a, 1] = 0.0, 1.0
            extension[a] = 0.0


@numba.njit(cache=True)
def _triage(step, brake, rest, next_check, position, anchor, window, speed, length, width, motion, stage, on_path,
            seen_motion, seen_stage, seen_on_path, seen_held, others, clearance, gap, clearance_before, gap_before,
            exact, held, due, go, reach, stopped, near_world, near_fish):
    """Per fish, in one pass: held (at rest in the brake's rest stage); due (its check is due: RECHECK_S passed,
    half its window swum, its motion, stage or path changed since the last call, or its body has just come within
    exact m of another); go (m of window); reach (m: no head farther than reach[f] + reach[o] from head f can meet
    that fish's window, `_mark_near`); stopped (held since the last call); others: m the fastest neighbour swims
    over a window. And the sensing (the module docstring) of the guard's measured clearance and gap (N,), against
    those of the check before (clearance_before, gap_before; zero-length before there is one): near_world and
    near_fish where the approach, kept up SENSE_STEPS steps, would cross the margins (a fish held is not sensed)."""
    sensing = gap_before.shape[0] > 0
    for f in range(position.shape[0]):
        held[f] = motion[f] == brake and stage[f] == rest and speed[f] == 0.0
        d2 = 0.0
        for a in range(3):
            d = position[f, a] - anchor[f, a]
            d2 += d * d
        half = 0.5 * window[f]
        due[f] = (next_check[f] <= step or d2 > half * half or motion[f] != seen_motion[f]
                  or stage[f] != seen_stage[f] or on_path[f] != seen_on_path[f])
        go[f] = HOLD_SPEEDUP * abs(speed[f]) * HOLD_S + HOLD_M  # backward for a fish backing off
        reach[f] = (1.0 + HOLD_SWING) * length[f] + go[f] + width[f] + max(HOLD_WORLD_M, HOLD_FISH_M) + 0.01 + others
        stopped[f] = held[f] and not seen_held[f]
        near_world[f] = near_fish[f] = False
        if sensing:
            # its body came within exact of another since the last step: it may have been judged far from
            # everything (`Rail._near`) at its last check, and not be due for a while
            due[f] = due[f] or (gap[f] < np.inf and not gap_before[f] < np.inf)
            # a fish not measured before (inf) was at least exact away
            c0, g0 = min(clearance_before[f], exact), min(gap_before[f], exact)
            c1, g1 = clearance[f], gap[f]
            near_world[f] = not held[f] and c1 < c0 and c1 - SENSE_STEPS * (c0 - c1) < SENSE_WORLD_M
            near_fish[f] = not held[f] and g1 < g0 and g1 - SENSE_STEPS * (g0 - g1) < SENSE_FISH_M


@numba.njit(cache=True)
def _mark_near(fish, heads, reach, g_start, g_order, g_cell, g_dims, due):
    """due[o] = True for every other fish o whose head is within reach[c] + reach[o] of the head of a fish c in fish."""
    for c in fish:
        heads_within(c, heads, reach, g_start, g_order, g_cell, g_dims, due)


@dataclass
class Rail:
    """Checks the fish that are due and holds those whose window is not clear; counts holds by cause."""

    world: object
    brake: int  # motion id of the brake, whose rest stage holds a fish
    rest: int
    every: int = 1  # steps between checks of an unchanged fish
    held: int = 0  # holds begun
    held_for: Counter = field(default_factory=Counter)  # what the held fish would have come too near
    checked: int = 0  # fish windows swept
    tried: int = 0  # fish steps tried ahead (`_trial`)
    next_check: np.ndarray = None  # (N,) step at which each fish is next due
    held_at: np.ndarray = None  # (N,) step of each fish's last hold (−1: never held)
    held_by_world: np.ndarray = None  # (N,) bool: was that hold near the world
    anchor: np.ndarray = None  # (N, 3) head at the last check
    window: np.ndarray = None  # (N,) m of motion ahead checked then
    seen: tuple = ()  # (motion, stage, on_path, held) at the last call: what changed since
    sensed: tuple = ()  # (body clearance, body gap) (N,) of the guard's check before last
    grid: object = None  # `sense.Grid` of the heads by reach, this step's

    def __call__(self, sim, nb, length, width, dt) -> None:
        st = sim.state
        if self.next_check is None:
            self.every = max(1, int(RECHECK_S / dt))
            self.next_check = np.zeros(st.n, np.int64)
            self.anchor, self.window = st.position.copy(), np.zeros(st.n)
            self.held_at, self.held_by_world = np.full(st.n, -1, np.int64), np.zeros(st.n, bool)
        n = st.n
        held, due, stopped = np.empty(n, bool), np.empty(n, bool), np.empty(n, bool)
        near_world, near_fish = np.empty(n, bool), np.empty(n, bool)
        go, reach = np.empty(n), np.empty(n)
        # nothing seen yet: nothing changed (held now is held before)
        seen = self.seen or (st.motion, st.stage, st.on_path, self._held(st))
        # body points lie within a length of the body frame's origin (plus the tail's swing, and the head's own,
        # A(0): within the reach's 1 cm), the window reaches go, a neighbour moves at most its speed over the
        # window's time (at most HOLD_SPEEDUP·HOLD_S, see sweep's timing)
        others = np.abs(st.speed).max(initial=0.0) * HOLD_SPEEDUP * HOLD_S
        guard = getattr(sim, "guard", None)
        measured = guard is not None and guard.body_clearance is not None
        now = (guard.body_clearance, guard.body_gap) if measured else (np.zeros(0), np.zeros(0))
        before = self.sensed if measured and self.sensed else (np.zeros(0), np.zeros(0))
        _triage(sim.steps, self.brake, self.rest, self.next_check, st.position, self.anchor, self.window, st.speed,
                length, width, st.motion, st.stage, st.on_path, *seen, others, *now, *before,
                guard.exact_m if measured else 0.0, held, due, go, reach, stopped, near_world, near_fish)
        motion_now = (st.motion.copy(), st.stage.copy(), st.on_path.copy(), held.copy())
        stopped = np.flatnonzero(stopped)
        poked = np.zeros(n, bool)  # within reach of a fish held since the last call
        if len(stopped):
            grid = self.grid = reach_grid(self.world, st.position, reach, self.grid)
            _mark_near(stopped, st.position, reach, grid.start, grid.order, grid.cell, grid.dims, poked)
            due |= poked
        # the fish whose measured clearance or body gap would fall below the margins in SENSE_STEPS: held
        sensed = np.flatnonzero(near_world | near_fish)
        self._hold(sim, sensed, near_world[sensed], near_fish[sensed])
        held[sensed] = True
        if measured:
            self.sensed = now  # the guard makes these arrays anew at each check: they stay as read
        ids = np.flatnonzero(due & ~held)
        self.next_check[ids] = sim.steps + self.every
        self.anchor[ids], self.window[ids] = st.position[ids], go[ids]
        if len(ids):
            ids = ids[poked[ids] | self._near(sim, guard, ids, reach[ids] - others)]
        if len(ids):
            self._check(sim, nb, ids, go, length, width)
        self._trial(sim, dt)
        self.seen = motion_now  # before this call's holds: a hold is a change its neighbours see next step

    def _near(self, sim, guard, ids, own) -> np.ndarray:
        """(K,) bool: is fish ids[k] near enough to something for its window to be swept — its head within own[k]
        m of the world (its reach less the neighbours' part: the straight body it sweeps lies within a length of
        the head, which moves the window's length), or its body within the guard's exact_m of another body as
        measured after the last step? (All, before the guard's first check.)"""
        if guard is None or guard.body_gap is None:
            return np.ones(len(ids), bool)
        head = np.empty(len(ids))
        _clearance_many(np.ascontiguousarray(sim.state.position[ids]), self.world, head, np.empty(len(ids), np.int64))
        return (head < own) | (guard.body_gap[ids] < np.inf)

    def _held(self, st) -> np.ndarray:
        """(N,) bool: the fish held still (at rest in the brake's rest stage)."""
        return (st.motion == self.brake) & (st.stage == self.rest) & (st.speed == 0.0)

    def _sweep_windows(self, sim, nb, ids, go, length, swing):
        """Smallest clearance (to the world, to fish) (K,) of the next go (K,) m of fish ids (K,)."""
        st, lib = sim.state, sim.library
        k = len(ids)
        paths, span, extension = np.empty((k, 4, 3)), np.empty((k, 2)), np.empty(k)
        # backing: moving backward, or in a stage whose fins drive it backward (from rest, at its first check)
        backing = (st.speed[ids] < 0.0) | (lib.reverse[st.motion[ids], st.stage[ids]] > 0.0)
        _windows(ids, go, st.position, np.ascontiguousarray(st.forward), backing, length, st.on_path, st.path,
                 st.path_arc, st.path_s, paths, span, extension)
        return sweep(self.world, paths, extension, length[ids], np.maximum(np.abs(st.speed[ids]), 1e-3), ids, nb,
                     t_start=span[:, 0], t_end=span[:, 1], swing=swing, margin_lengths=MARGIN_LENGTHS)

    def _trial(self, sim, dt):
        """Try the next step of every moving fish that could reach the sensing margins in it (as measured after
        the last step) and hold those it would bring below the margins and nearer than now. Fish near each other
        are tried together, each against the others' tried bodies; when one of them is held, the rest are tried
        again against its body as it stays."""
        guard = getattr(sim, "guard", None)
        if guard is None or guard.points is None:
            return
        st = sim.state
        reach = TRIAL_REACH * guard.step_reach
        two_fastest = np.sort(reach)[-2:].sum() if len(reach) > 1 else 2.0 * reach.max()
        held = self._held(st)
        ids = np.flatnonzero(((guard.body_clearance < reach[st.species] + SENSE_WORLD_M) |
                              (guard.body_gap < two_fastest + SENSE_FISH_M)) & ~held)
        if len(ids) == 0:
            return
        self.tried += len(ids)
        points = step_tried(sim, st.take(ids), dt)
        near_world = nearing_world(guard, ids, points)
        moving = np.ones(len(ids), bool)
        while moving.any():
            m = np.flatnonzero(moving)
            near_fish = nearing_fish(guard, st.species, ids[m], points[m])
            hold = near_world[m] | near_fish
            if not hold.any():
                break
            self._hold(sim, ids[m[hold]], near_world[m[hold]], near_fish[hold])
            moving[m[hold]] = False
            near_world[m[hold]] = False

    def _hold(self, sim, ids, near_world, near_fish):
        """Hold fish ids (K,) still where they are; count why (near_world, near_fish: (K,) bool)."""
        if len(ids) == 0:
            return
        st = sim.state
        self.held_for["world"] += int(near_world.sum())
        self.held_for["fish"] += int((near_fish & ~near_world).sum())
        enter(sim.library, st, ids, self.brake, self.rest)
        st.speed[ids] = 0.0
        st.on_path[ids] = False
        self.held_at[ids] = sim.steps
        self.held_by_world[ids] = near_world
        self.held += len(ids)

    def _check(self, sim, nb, ids, go, length, width):
        swing = HOLD_SWING * length[ids]
        w, f = self._sweep_windows(sim, nb, ids, go[ids], length, swing)
        f -= width[ids]
        self.checked += len(ids)
        near_world, near_fish = w < HOLD_WORLD_M, f < HOLD_FISH_M
        close = np.flatnonzero(near_world | near_fish)
        if len(close):
            # the water the fish lies in now: a fish already nearer than the margins (held among others, or
            # starting out of a corner) may move so long as it comes no nearer
            sub = ids[close]
            w_now, f_now = self._sweep_windows(sim, nb, sub, np.full(len(sub), HOLD_M), length, swing[close])
            near_world[close] &= w[close] < w_now
            near_fish[close] &= f[close] < f_now - width[sub]
        hold = near_world | near_fish
        self._hold(sim, ids[hold], near_world[hold], near_fish[hold])
