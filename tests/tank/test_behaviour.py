"""Fish in a tank sense what lies ahead and take a free motion: around a cube, away from a wall, round in a
corner, over a mound; and nothing is ever violated."""

from __future__ import annotations

import numpy as np
import pytest
from tank_helpers import mixed_fig13, parked, put, put_at_rest, shipped_with

from fishmotion.tank import load_scenario, tank_simulation


def _no_violations(sim):
    assert sim.guard.total == 0, (sim.guard.violations, sim.guard.first)
    assert sim.guard.smallest_clearance > 0


def test_fish_heading_for_a_cube_bypasses_it(tank_run):
    sim, track = tank_run("""
[[obstacles]]
shape = "box"
center = [1.2, 0.6, 0.75]
size = [0.25, 0.25, 0.25]
[[fish]]
positions = [[0.4, 0.6, 0.75]]
headings_deg = [0.0]
""", seconds=6.0)
    x = track["position"][:, 0, 0]
    assert x.max() > 1.2 + 0.125 + 0.1  # got past the far face of the cube
    assert sum(sim.brain.chosen[m] for m in ("s-turn", "ascend", "descend", "l-turn", "c-turn")) >= 1
    _no_violations(sim)


def test_fish_heading_for_a_wall_turns_away(tank_run):
    sim, track = tank_run("""
[[fish]]
positions = [[2.2, 0.6, 0.75]]
headings_deg = [0.0]
""", seconds=5.0)
    f = track["forward"][:, 0]
    assert f[:, 0].min() < 0.0  # at some time it swims back from the wall (+X is toward it)
    assert track["position"][:, 0, 0].max() < 3.0
    _no_violations(sim)


def test_fish_in_a_corner_turns_round(tank_run):
    h = -45.0  # toward +x and +z: into the corner x = 3, z = 1.5
    sim, track = tank_run(f"""
[[fish]]
positions = [[2.55, 0.6, 1.05]]
headings_deg = [{h}]
""", seconds=5.0)
    f0 = track["forward"][0, 0]
    assert (track["forward"][:, 0] @ f0).min() < -0.5  # it ends up heading back out of the corner
    _no_violations(sim)


def test_fish_facing_a_mound_climbs_over_it(tank_run):
    sim, track = tank_run("""
[seabed]
kind = "mounds"
base = 0.05
mounds = [{ center = [1.5, 0.75], radius = 1.2, height = 0.35 }]
[[fish]]
positions = [[0.3, 0.2, 0.75]]
headings_deg = [0.0]
""", seconds=8.0, behaviour="altitude_m = [0.08, 0.1]")
    p = track["position"][:, 0]
    near_top = np.abs(p[:, 0] - 1.5) < 0.2
    assert near_top.any()  # it swam across the mound's top…
    assert p[near_top, 1].min() > 0.05 + 0.35  # …above it, not around it
    assert sim.brain.chosen["ascend"] >= 1
    _no_violations(sim)


@pytest.mark.parametrize("y, altitude, motion", [(0.2, 0.6, "ascend"), (0.9, 0.1, "descend")])
@pytest.mark.parametrize("x", [2.1, 0.3])
def test_a_fish_off_its_height_with_no_room_for_the_whole_climb_climbs_a_step(tank_run, x, y, altitude, motion):
    """A trout 0.4 m below (0.8 m above) its preferred height, 0.9 m from the wall ahead: its climb of 0.4 m
    (dive of 4 L) runs 11 L forward and more, into the wall; it climbs (dives) a step of CLIMB_STEP_LENGTHS
    instead, at once. With the room (2.7 m from the wall) it climbs the whole way (dives 4 L)."""
    from fishmotion.tank.decide import CLIMB_LENGTHS, CLIMB_STEP_LENGTHS

    sim, track = tank_run(f"""
[[fish]]
positions = [[{x}, {y}, 0.75]]
headings_deg = [0.0]
""", seconds=0.2, behaviour=f"altitude_m = [{altitude}, {altitude}]")
    st = sim.state
    L = sim.table.length_m[st.species[0]]
    assert sim.brain.chosen[motion] == 1 and sim.library.names[st.motion[0]] == motion
    rise = st.path[0, 3, 1] - st.path[0, 0, 1]
    whole = min(abs(altitude - y), CLIMB_LENGTHS * L)
    assert abs(rise) == pytest.approx(CLIMB_STEP_LENGTHS * L if x > 1.0 else whole, rel=1e-9)
    assert np.sign(rise) == (1 if motion == "ascend" else -1)
    _no_violations(sim)


@pytest.mark.parametrize("interval, batches", [(0.05, 1), (0.4, 4)])
def test_every_fish_decides_once_per_interval_in_batches(monkeypatch, interval, batches):
    """Decisions come in batches BATCH_S apart (one where the interval is shorter), and each fish still decides
    exactly once per decision interval."""
    from fishmotion.tank import load_scenario, tank_simulation
    from fishmotion.tank.decide import BATCH_S, Brain

    seen = []
    original = Brain._decide

    def spy(self, sim, nb, idx, length, p):
        seen.append((sim.steps, idx.copy()))
        return original(self, sim, nb, idx, length, p)

    monkeypatch.setattr(Brain, "_decide", spy)
    sim = tank_simulation(load_scenario("paper-fig13", seconds=1.0))
    sim.brain.params = sim.brain.params.model_copy(update={"decision_interval_s": interval})
    dt = 1 / 210
    every = round(interval / dt)
    for _ in range(7 * every):
        sim.step(dt)
    assert sim.brain.every == every
    assert batches == max(1, round(interval / BATCH_S))
    steps = [s for s, _ in seen]
    assert len({s % every for s in steps}) == batches
    counts = np.zeros(sim.state.n, int)
    for s, idx in seen:
        if s < 6 * every:  # six whole intervals
            np.add.at(counts, idx, 1)
    assert np.all(counts == 6)


def test_a_tank_refuses_a_step_of_another_dt_than_its_first():
    """The decision slots, the guard's step reach and the rail's trial steps are set up for the first step's dt: a
    later step of another dt is refused in one line, the state as it was."""
    from fishmotion.errors import FishmotionError
    from fishmotion.simulation import step_size
    from fishmotion.tank import load_scenario, tank_simulation

    sim = tank_simulation(load_scenario("paper-fig13", fish=5, seconds=1.0))
    dt, _ = step_size(60.0)
    sim.step(dt)
    before = sim.state.position.copy()
    with pytest.raises(FishmotionError, match=r"dt of its first step \(0.00416667 s\), got 0.005 s"):
        sim.step(1 / 200)
    assert np.array_equal(sim.state.position, before) and sim.steps == 1
    sim.step(dt)  # the same dt goes on
    assert sim.steps == 2


def test_fish_at_rest_nose_on_to_a_wall_backs_off_and_turns_away(tank_run):
    """Nose 1 mm from a wall and at rest, held mid-cruise (its wave level still 1), no turn has room (each path's
    first part runs into the wall): the fish backs off with its fins (the brake's back stage), then turns away and
    swims off, never held. Without the back-off every try is held a little nearer the wall, and the fish stays
    pinned there; with the wave's thrust left on while backing, it creeps forward and is held at every try."""

    def at_rest(sim):
        put_at_rest(sim, [[2.999, 0.6, 0.75]], [0.0])

    sim, track = tank_run(parked(1), seconds=8.0, setup=at_rest)
    speed, head = track["speed"][:, 0], track["position"][:, 0]
    assert sim.brain.chosen["back-off"] >= 1
    assert speed.min() < 0.0  # it swam backward…
    # …then turned and swam away from the wall (+x)
    assert track["forward"][-1, 0, 0] < 0.0 and head[-1, 0] < 2.8
    assert speed[-1] > 0.5 * sim.table.cruise_speed_mps[0]
    assert sim.brain.rail.held == 0
    _no_violations(sim)


@pytest.mark.parametrize("behind", ["none", "fish", "far fish"])
def test_room_behind_a_fish_counts_the_fish_behind_it(tank_run, behind):
    """Backing off into another fish is no way out (an eel whose tail another eel's head touched backed into it,
    held at once 142 times in 30 s): a trout at rest has room behind unless a fish lies across the water within
    half a length behind its tail (here 3 cm behind it; 30 cm behind, it does not count)."""
    gap = {"none": 0.0, "fish": 0.03, "far fish": 0.3}[behind]

    def two(sim):  # fish 0 heading +x, its tail at x = 1.395; fish 1 across the water behind it (or far off)
        x = 1.395 - gap - 0.012 if behind != "none" else 0.3
        put(sim, [[1.5, 0.6, 0.75], [x, 0.6, 0.80]], [0.0, 90.0])

    sim, _ = tank_run(parked(2), seconds=0.005, setup=two)
    length = sim.table.length_m[sim.state.species]
    room = sim.brain._room_to_move(sim, sim.brain.nb, np.array([0]), length[:1])
    assert bool(room[0]) is (behind != "fish")


@pytest.mark.parametrize("blocked", [False, True])
def test_room_behind_a_fish_at_a_wall_is_swept_from_its_tail(tank_run, blocked):
    """A fish nose-on to a wall (head 1 mm from it) has room to back off, unless a rock lies within half a length
    behind its tail."""
    rock = """
[[obstacles]]
shape = "box"
center = [2.83, 0.6, 0.75]
size = [0.04, 0.3, 0.3]
""" if blocked else ""
    sim, _ = tank_run(parked(1) + rock, seconds=0.005, setup=lambda sim: put(sim, [[2.999, 0.6, 0.75]], [0.0]))
    length = sim.table.length_m[sim.state.species]
    gap = sim.state.position[0, 0] - length[0] - 2.85  # from the tail back to the rock's near face
    assert 0.0 < gap < 0.5 * length[0]
    room = sim.brain._room_to_move(sim, sim.brain.nb, np.array([0]), length[:1])
    assert bool(room[0]) is not blocked


def test_two_fish_at_rest_head_to_tail_take_turns_and_swim_off(tank_run):
    """Two trout at rest, the head of one 5 mm from the other's tail (the pair that made 345 of a 60 s paper-fig13
    run's 495 holds): started together, each was held again at once, over and over (238 holds in 6 s, neither
    moved). One at a time — the one facing into the other backs off first — both swim off within 6 s."""

    def at_rest(sim):
        put_at_rest(sim, [[1.31, 0.6, 0.772], [1.386, 0.6, 0.712]], [9.7, 41.3])

    sim, track = tank_run(parked(2), seconds=6.0, setup=at_rest)
    length = sim.table.length_m[sim.state.species]
    assert 0.0 < sim.guard.smallest_gap < 0.01  # in contact at the start
    moved = np.linalg.norm(track["position"][-1] - track["position"][0], axis=1)
    assert np.all(moved > 2.0 * length)
    assert sim.brain.chosen["back-off"] >= 1 and sim.brain.waited >= 1
    assert sim.brain.rail.held < 20
    _no_violations(sim)


def test_three_fish_at_rest_head_to_tail_by_a_wall_go_one_at_a_time(tank_run):
    """Three trout at rest in line head to tail, 5 mm apart, the last one's tail 3 cm from a wall. At the first
    decision the one in front swims straight on and the two behind wait (the middle one, faced by the last, does
    not back into its head: with that rule dropped it does); then all three swim off, without a violation."""

    heads = 0.135 + np.array([0.22, 0.11, 0.0])  # 105 mm trout, 5 mm apart

    def at_rest(sim):
        put_at_rest(sim, [[x, 0.6, 0.75] for x in heads.tolist()], [0.0, 0.0, 0.0])

    sim, _ = tank_run(parked(3), seconds=0.005, setup=at_rest)  # the first step: every fish decides
    lib, st = sim.library, sim.state
    brake = lib.id("brake")
    assert lib.names[st.motion[0]] == "cruise" and not st.on_path[0]
    assert np.all((st.motion[1:] == brake) & (st.stage[1:] == lib.stage_names(brake).index("rest")))
    for _ in range(799):
        sim.step(1 / 200)
    moved = np.linalg.norm(st.position - np.stack([heads, np.full(3, 0.6), np.full(3, 0.75)], axis=1), axis=1)
    assert np.all(moved > 2.0 * sim.table.length_m[st.species])
    _no_violations(sim)


def test_a_start_undone_leaves_the_fish_as_it_was_but_backed(tank_run):
    """Fish at rest start motions (a cruise, a turn, a back-off) and have some of them undone (`Brain._undo`, as
    `_one_at_a_time` does): the undone fish's state, the brain's every record of them and the motions counted are as
    before, to the bit, but `backed` (out of tries again, such a fish does not count as fresh); the fish whose start
    was not undone keeps it."""
    from dataclasses import fields

    from fishmotion.tank.decide import AsBefore

    def at_rest(sim):
        put_at_rest(sim, [[0.5, 0.6, 0.5], [1.0, 0.6, 0.5], [1.5, 0.6, 0.5], [2.0, 0.6, 0.5]], [0.0, 90.0, 180.0, 0.0])

    sim, _ = tank_run(parked(4), seconds=0.005, setup=at_rest)  # one step: the brain set up
    put_at_rest(sim, sim.state.position.copy(), [0.0, 90.0, 180.0, 0.0])
    brain, st = sim.brain, sim.state
    ids = np.array([3, 1, 2, 0])  # the fish at rest, in the order a decision lists them
    brain.tries[:] = [2, 1, 3, 1]
    brain.taken[:] = [4, -1, 2, 5]
    brain.straight_from[:] = st.position + 0.01
    state = {f.name: np.copy(getattr(st, f.name)) for f in fields(st)}
    per_fish = {name: np.copy(value) for name, value in vars(brain).items()
                if isinstance(value, np.ndarray) and len(value) == st.n
                and name not in ("slot", "rank", "altitude", "placed_altitude")}
    chosen = dict(brain.chosen)
    before = AsBefore.of(st, brain, ids)
    brain._start_motion(sim, np.array([0, 3]), brain.ids["cruise"])  # swims on, as `_decide` counts it
    brain.straight_from[[0, 3]] = st.position[[0, 3]]
    brain.chosen["cruise"] += 2
    brain._start(sim, np.array([1]), brain.candidates[0], {"offset_m": np.array([0.15])})
    brain._back_off(sim, np.array([2]))
    brain.backed[2] = True
    rows = np.array([1, 2, 3])  # fish 1, 2 and 0 undone; fish 3 swims on
    brain._undo(sim, brain.nb, ids, rows, before)
    undone = ids[rows]
    for name, value in state.items():  # (the time is the simulation's)
        assert np.array_equal(getattr(st, name)[undone] if np.ndim(value) else getattr(st, name),
                              value[undone] if np.ndim(value) else value), name
    for name, value in per_fish.items():
        if name != "backed":
            assert np.array_equal(getattr(brain, name)[undone], value[undone]), name
    assert brain.backed[2]
    assert sim.library.names[st.motion[3]] == "cruise" and brain.started_at[3] == sim.steps
    chosen["cruise"] = chosen.get("cruise", 0) + 1
    assert {k: v for k, v in brain.chosen.items() if v} == {k: v for k, v in chosen.items() if v}


@pytest.mark.parametrize("head_x, gap_mm, stage, held", [
    (0.99, 0.4, "back", False), (0.99, 0.4, "creep", True), (1.03, 0.4, "back", True), (1.03, 0.4, "creep", True),
    (1.0, 1.4, "back", False), (1.0, 1.4, "creep", False)])
def test_a_fin_move_the_rail_would_hold_at_once_is_foreseen(tank_run, head_x, gap_mm, stage, held):
    """Two trout at rest side by side, heading +x, the second's head at head_x (the first's at 1.0), their bodies
    gap_mm apart. `Brain._fin_move_held` foresees whether the rail holds the first fish at once as it backs off
    or creeps: it does as foreseen, in each case."""

    def side_by_side(sim, dz=0.025):
        put_at_rest(sim, [[1.0, 0.6, 0.75], [head_x, 0.6, 0.75 + dz]], [0.0, 0.0])

    sim, _ = tank_run(parked(2), seconds=0.005, setup=side_by_side)  # one step: the brain set up
    dz = 0.025
    for _ in range(4):  # the second fish moved across until the bodies lie gap_mm apart, as the guard measures
        side_by_side(sim, dz)
        sim.guard(sim, 1 / 200)
        dz -= sim.guard.body_gap[0] - gap_mm / 1000
    assert sim.guard.body_gap[0] == pytest.approx(gap_mm / 1000, abs=1e-6)
    _fin_move_as_foreseen(sim, stage, held)


def _fin_move_as_foreseen(sim, stage, held):
    """Fish 0 at rest: `Brain._fin_move_held` foresees a hold of its back-off (or creep) as held says, and the
    rail then holds it at its first step as foreseen."""
    brain = sim.brain
    creep = stage == "creep"
    foreseen = brain._fin_move_held(sim, np.array([0]), brain.creep_stage if creep else brain.back_stage)
    assert bool(foreseen[0]) is held
    holds = brain.rail.held
    brain._back_off(sim, np.array([0]), creep=creep)
    sim.step(1 / 200)
    assert bool(brain.rail.held_at[0] == sim.steps - 1) == held and (brain.rail.held > holds) == held


def _trout_at_rest_by_the_wall(tank_run, gap_m):
    """A trout at rest heading +x, its tail gap_m from the wall at x = 0 as the guard measures it, after a first
    step (the brain set up)."""

    def by_the_wall(sim, x=0.13):
        put_at_rest(sim, [[x, 0.6, 0.75]], [0.0])

    sim, _ = tank_run(parked(1), seconds=0.005, setup=by_the_wall)
    x = 0.13
    for _ in range(4):  # moved along x until its body lies gap_m from the wall
        by_the_wall(sim, x)
        sim.guard(sim, 1 / 200)
        x -= sim.guard.body_clearance[0] - gap_m
    assert sim.guard.body_clearance[0] == pytest.approx(gap_m, abs=1e-6)
    return sim


@pytest.mark.parametrize("gap_mm, stage, held", [(1.05, "back", True), (1.05, "creep", False), (5.0, "back", False)])
def test_a_fin_move_the_rail_would_hold_at_once_by_the_world_is_foreseen(tank_run, gap_mm, stage, held):
    """A trout at rest heading +x, its tail gap_mm from the wall at x = 0. `Brain._fin_move_held` foresees whether
    the rail holds it at once as it backs off (toward the wall) or creeps (away): it does as foreseen, in each
    case — backing off from 1.05 mm it is held (its first step comes within the rail's 1 mm), from 5 mm not."""
    sim = _trout_at_rest_by_the_wall(tank_run, gap_mm / 1000)
    _fin_move_as_foreseen(sim, stage, held)
    assert sim.brain.rail.held_for["world"] == int(held)


@pytest.mark.parametrize("tries", [2, 3])
def test_out_of_tries_by_the_world_with_no_back_off_free_a_fish_creeps_on(tank_run, tries):
    """A trout at rest heading +x, its tail 1.05 mm from the wall at x = 0 (backing off, it would be held at once),
    its last MAX_TRIES starts held at once by the world: it creeps forward on its fins, its pose held. With a try
    left it takes a candidate instead (an eel held pitched over a cube's edge, its tail 1.3 mm from the cube, was
    held at once on every start and back-off from 19.8 s to the end of a 30 s run)."""
    from fishmotion.tank.decide import MAX_TRIES

    sim = _trout_at_rest_by_the_wall(tank_run, 1.05e-3)
    brain, lib, st = sim.brain, sim.library, sim.state
    assert brain._fin_move_held(sim, np.array([0]), brain.back_stage)[0]
    brain.tries[0] = tries if tries < MAX_TRIES else MAX_TRIES
    brain.rail.held_by_world[0] = True
    brain.slot[0] = sim.steps % brain.every  # it decides at the next step
    turns = sum(brain.chosen[k] for k in ("c-turn", "l-turn", "s-turn"))
    sim.step(1 / 200)
    creeping = st.motion[0] == lib.id("brake") and st.stage[0] == brain.creep_stage
    assert creeping == (tries >= MAX_TRIES)
    if creeping:
        assert brain.chosen["creep"] == 1 and brain.tries[0] == 0
    else:  # a candidate started (an S-turn: its first step held again by the wall, one more try)
        assert sum(brain.chosen[k] for k in ("c-turn", "l-turn", "s-turn")) == turns + 1 and brain.chosen["creep"] == 0


@pytest.mark.parametrize("seed, most", [(8, 160), (4, 150)])
def test_a_fish_whose_head_lies_against_a_flank_creeps_on_rather_than_backing_into_it(tmp_path, seed, most):
    """The mixed tank (below), 20 s. Seed 8: a goldfish whose head's side lay 0.5 mm from an eel's flank backed
    off at every decision, held at once each time, 295 of the run's 321 holds. A fish backs off (or creeps) only
    where the rail would not hold that at once: 102 (194 where only `_one_at_a_time` foresaw it, creeping on
    instead). Seed 4 (eels among eels): 164 before, 125 now (164 so)."""
    sim = _mixed_tank_run(tmp_path, seed=seed)
    assert sim.brain.rail.held < most
    _no_violations(sim)


def test_of_two_fish_in_contact_the_one_facing_into_the_other_is_found():
    """Head of fish 0 at the middle of fish 1's side, fish 1's head far from fish 0's body: fish 0 faces into 1.
    Side by side, heads level (a tie): the one of lower rank. Farther apart than the contact distances: neither."""
    from fishmotion.tank.sense import build_grid, facing_into

    def partners(heads, forward, rank, contact=0.01):
        heads, forward = np.array(heads, float), np.array(forward, float)
        grid = build_grid(heads, np.array([3.0, 1.2, 1.5]), 2.0 * (0.3 + contact))
        out = np.empty(len(heads), np.int64)
        facing_into(heads, forward, np.full(len(heads), 0.3), np.full(len(heads), contact), np.array(rank, float),
                    grid.start, grid.order, grid.cell, grid.dims, 0.002, out)
        return out.tolist()

    # fish 1 along +x with its head at x = 1.3 (its body back to 1.0); fish 0 heading −z, its head 5 mm off 1's side
    assert partners([[1.15, 0.6, 0.755], [1.3, 0.6, 0.75]], [[0, 0, -1], [1, 0, 0]], [0, 1]) == [1, -1]
    assert partners([[1.15, 0.6, 0.755], [1.3, 0.6, 0.75]], [[0, 0, -1], [1, 0, 0]], [1, 0]) == [1, -1]
    assert partners([[1.3, 0.6, 0.75], [1.3, 0.6, 0.76]], [[1, 0, 0], [1, 0, 0]], [0, 1]) == [1, -1]
    assert partners([[1.3, 0.6, 0.75], [1.3, 0.6, 0.76]], [[1, 0, 0], [1, 0, 0]], [1, 0]) == [-1, 0]
    # heads 10 mm apart, one 1 mm farther back: within the 2 mm tie, the lower rank faces into the other
    assert partners([[1.3, 0.6, 0.75], [1.301, 0.6, 0.76]], [[1, 0, 0], [1, 0, 0]], [1, 0]) == [-1, 0]
    # three in line head to tail, 5 mm apart: each faces into the one ahead, the nearest body of those it touches
    line = [[1.0, 0.6, 0.75], [1.305, 0.6, 0.75], [1.61, 0.6, 0.75]]
    assert partners(line, [[1, 0, 0]] * 3, [0, 1, 2]) == [1, 2, -1]
    assert partners([[1.15, 0.6, 0.775], [1.3, 0.6, 0.75]], [[0, 0, -1], [1, 0, 0]], [0, 1]) == [-1, -1]  # 25 mm
    assert partners([[0.5, 0.6, 0.75], [2.0, 0.6, 0.75]], [[1, 0, 0], [1, 0, 0]], [0, 1]) == [-1, -1]


EEL_AND_TROUT = """
[[fish]]
species = "european-eel"
positions = [[1.5, 0.6, 0.3]]
headings_deg = [0.0]
[[fish]]
species = "rainbow-trout"
positions = [[1.5, 0.6, 1.0]]
headings_deg = [0.0]
"""


@pytest.mark.parametrize("apart_mm", [1.0, 30.0])
def test_a_head_against_a_bent_body_is_found_as_the_guard_measures_it(tank_run, apart_mm):
    """An eel held bent (5° at each of its 15 joints, as in a turn) and a trout whose head tip lies 1 mm beyond the
    eel's tail tip, facing into it. By straight bodies laid along each head's heading (`facing_into`) the trout's
    head lies far off the eel's line, and neither faces into the other (in mixed seed 3 an eel's head touched
    another's bent rear 85 mm off its straight body, and both were held 150 times); by the bodies the guard
    measured (`Brain._touching`) the trout's head end touches the eel's tail, and `_one_at_a_time` reads it so.
    30 mm off: no contact."""
    from fishmotion.skeleton import pose_now
    from fishmotion.tank.decide import CONTACT_M, HEAD_END
    from fishmotion.tank.sense import build_grid, facing_into

    def placed(sim):
        put_at_rest(sim, [[1.8, 0.6, 0.75], [1.2, 0.6, 0.75]], [0.0, 0.0])
        st = sim.state
        st.intensity[0] = 0.0  # no wave: the bend alone
        st.gesture_from[0] = np.radians([5.0] * 15 + [0.0, 0.0])
        points = pose_now(sim.table, sim.library, st)[0]
        out = (points[16] - points[15]) / np.linalg.norm(points[16] - points[15])  # on along the eel's tail
        radius = sim.guard.radius[st.species]
        head = points[16] + out * (radius[0, 16] + radius[1, 0] + apart_mm / 1000)
        heading = np.degrees(np.arctan2(out[2], -out[0]))  # facing back into the eel's tail (forward = −out)
        put(sim, [st.position[0], head], [0.0, heading])
        st.phase[1] = 0.0  # its head tip on the body frame's origin
        sim.brain.setup(sim, 1 / 200)
        sim.brain.slot[:] = 7  # neither decides at the first step

    sim, _ = tank_run(EEL_AND_TROUT, seconds=0.005, setup=placed)
    st, brain = sim.state, sim.brain
    a, b, at_a, at_b = brain._touching(sim, np.array([0, 1]))
    if apart_mm > 1000 * CONTACT_M:
        assert len(a) == 0
        return
    assert 0 < sim.guard.body_gap[1] < 0.002
    assert len(a) == 1
    at = {int(a[0]): int(at_a[0]), int(b[0]): int(at_b[0])}  # each fish's point nearest the other
    assert at[0] >= HEAD_END > at[1]  # the eel's rear, the trout's head end
    heads = np.ascontiguousarray(st.position)
    length = sim.table.length_m[st.species]
    contact = brain.width[st.species] + 0.5 * CONTACT_M
    grid = build_grid(heads, sim.brain.world.size, 2.0 * (length + contact).max())
    partner = np.empty(2, np.int64)
    facing_into(heads, np.ascontiguousarray(st.forward), length, contact, brain.rank, grid.start, grid.order,
                grid.cell, grid.dims, 0.002, partner)
    assert partner.tolist() == [-1, -1]


@pytest.mark.parametrize("tries", [0, 2, 3])
def test_a_fish_at_rest_hemmed_in_by_fish_backs_off_after_max_tries(tank_run, tries):
    """A trout at rest with resting fish 4 cm off its nose (across it), both sides, above and below, of higher
    rank (it looks past none of them): no candidate leaves them room. Below MAX_TRIES tries it takes the one that
    leaves most; held at once by the rail, at its next decision the count goes up (a try), and at MAX_TRIES it
    backs off instead (the water behind is clear), and the count starts again."""
    from fishmotion.play import enter
    from fishmotion.tank.decide import MAX_TRIES

    def hemmed(sim):
        lib, st, brain = sim.library, sim.state, sim.brain
        brake = lib.id("brake")
        enter(lib, st, np.arange(6), brake, lib.stage_names(brake).index("rest"))
        st.speed[:] = 0.0
        st.intensity[:] = 1.0
        brain.setup(sim, 1 / 200)
        brain.tries[0] = tries
        brain.slot[:] = 5  # only fish 0 decides at the first step
        brain.slot[0] = 0
        brain.rank[:] = np.arange(6.0)  # fish 0 of lowest rank

    sim, _ = tank_run("""
[[fish]]
positions = [[1.5, 0.6, 0.75], [1.54, 0.6, 0.8], [1.5, 0.6, 0.79], [1.5, 0.6, 0.71], [1.5, 0.64, 0.75],
             [1.5, 0.56, 0.75]]
headings_deg = [0.0, -90.0, 0.0, 0.0, 0.0, 0.0]
""", seconds=0.005, setup=hemmed)
    brain, lib, st = sim.brain, sim.library, sim.state
    assert brain.stuck == 1
    backing = (st.motion[0] == lib.id("brake")) & (st.stage[0] == brain.back_stage)
    if tries < MAX_TRIES:
        assert not backing and brain.tries[0] == tries
        brain.rail._hold(sim, np.array([0]), np.array([False]), np.array([True]))  # held at once by the fish
        for _ in range(brain.every):  # to its next decision
            sim.step(brain.dt)
        backing = (st.motion[0] == lib.id("brake")) & (st.stage[0] == brain.back_stage)
        if tries + 1 < MAX_TRIES:
            assert brain.tries[0] == tries + 1 and not backing
        else:
            assert backing and brain.tries[0] == 0
    else:
        assert backing and brain.tries[0] == 0 and brain.chosen["back-off"] == 1


@pytest.mark.parametrize("tries", [0, 2])
def test_swimming_on_from_rest_held_at_once_is_a_try(tank_run, tries):
    """A trout at rest in open water swims on; held at once (by a fish, say), that is a try like any other start
    at rest, and at MAX_TRIES it swims on no more but backs off. (Swimming on set the count back to 0, and its
    holds went uncounted: a goldfish at rest behind an eel's tail swam on into it, held every 0.05 s for 15 s.)"""
    from fishmotion.tank.decide import MAX_TRIES

    def at_rest(sim):
        put_at_rest(sim, [[1.5, 0.6, 0.75]], [0.0])
        sim.brain.setup(sim, 1 / 200)
        sim.brain.tries[0] = tries
        sim.brain.slot[0] = 0  # it decides at the first step

    sim, _ = tank_run(parked(1), seconds=0.005, setup=at_rest)
    brain, lib, st = sim.brain, sim.library, sim.state
    assert st.motion[0] != lib.id("brake") and brain.tries[0] == tries  # swimming (on, or to its depth)
    brain.rail._hold(sim, np.array([0]), np.array([False]), np.array([True]))  # held at once by a fish
    for _ in range(brain.every):  # to its next decision
        sim.step(brain.dt)
    if tries + 1 < MAX_TRIES:
        assert brain.tries[0] == tries + 1 and st.motion[0] != lib.id("brake")
    else:
        assert st.motion[0] == lib.id("brake") and st.stage[0] == brain.back_stage


@pytest.mark.parametrize("wall_m", [0.14, 0.05])
def test_a_fish_at_rest_beside_a_wall_with_room_swims_on_along_it(tank_run, wall_m):
    """An eel at rest, its head wall_m from the wall at x = 3 and heading along it, a little away (its tail 4 cm
    nearer than its head). The straight run ahead asks its tail 6 cm more for the beat (TAIL_SWING), which it
    lacks where it lies now; where its body has the room it asks of the world (14 cm) that does not block the way
    ahead, swept again from a body length on, and it swims on. (An eel so placed in three-species backed off 2 cm
    at a time for 30 s.) With its body nearer than it asks (5 cm), it takes its own ways out."""
    from fishmotion.tank.decide import SWAM_ON

    def at_rest(sim):
        put_at_rest(sim, [[3.0 - wall_m, 0.6, 0.8]], [-97.5])
        sim.brain.setup(sim, 1 / 200)
        sim.brain.altitude[0] = 0.6 - float(sim.scene.seabed.height_at(np.array([3.0 - wall_m]), np.array([0.8]))[0])
        sim.brain.slot[0] = 1  # it decides at the second step, once the guard has measured it

    sim, _ = tank_run("""
[[fish]]
species = "european-eel"
positions = [[1.5, 0.6, 0.8]]
""", seconds=0.01, setup=at_rest)
    brain, lib, st = sim.brain, sim.library, sim.state
    need_w = brain.params.clearance_lengths * sim.table.length_m[0] + brain.params.clearance_m
    assert (sim.guard.body_clearance[0] >= need_w) == (wall_m > 0.1)
    assert (lib.names[st.motion[0]] == "cruise" and brain.taken[0] == SWAM_ON) == (wall_m > 0.1)


@pytest.mark.parametrize("by_world", [True, False])
def test_swimming_on_from_rest_held_at_once_by_the_world_is_not_tried_again_there(tank_run, by_world):
    """A trout at rest in open water, at its preferred height, swims on. Held at once by the world (its real body
    came nearer than the sweep's), swimming on there is refused as though the sweep had found the way blocked: at
    its next decision it takes another way (an eel held pitched over a cube's edge swam on, held at once, again and
    again for 7 s). Held by a fish, it swims on again (a try, `MAX_TRIES`)."""
    from fishmotion.tank.decide import SWAM_ON

    def at_rest(sim):
        put_at_rest(sim, [[1.5, 0.6, 0.75]], [0.0])
        sim.brain.setup(sim, 1 / 200)
        sim.brain.altitude[0] = 0.6 - float(sim.scene.seabed.height_at(np.array([1.5]), np.array([0.75]))[0])
        sim.brain.slot[0] = 0  # it decides at the first step

    sim, _ = tank_run(parked(1), seconds=0.005, setup=at_rest)
    brain, lib, st = sim.brain, sim.library, sim.state
    assert lib.names[st.motion[0]] == "cruise" and brain.taken[0] == SWAM_ON
    brain.rail._hold(sim, np.array([0]), np.array([by_world]), np.array([not by_world]))  # held at once
    for _ in range(brain.every):  # to its next decision
        sim.step(brain.dt)
    assert brain.no_straight[0] == by_world
    assert (lib.names[st.motion[0]] == "cruise") != by_world
    assert brain.tries[0] == 1


def test_out_of_tries_with_no_room_behind_a_fish_held_by_fish_waits(tank_run):
    """A trout at rest, its tail 5 mm from a wall, its last MAX_TRIES starts held at once by fish: it cannot back
    off, so it waits at rest WAIT_S (and its rank's share of it) for them to get away, its count begun again,
    then tries again. (Trying on, an eel 0.16 m from a wall swung its tail into a goldfish backing off behind it,
    both held together every 0.05 s for 15 s.)"""
    from fishmotion.tank.decide import MAX_TRIES, WAIT_S

    def cornered(sim):
        put_at_rest(sim, [[0.11, 0.6, 0.75]], [0.0])
        sim.brain.setup(sim, 1 / 200)
        sim.brain.tries[0] = MAX_TRIES
        sim.brain.slot[0] = 1  # it decides at the second step, the rail's first having been taken

    sim, _ = tank_run(parked(1), seconds=0.005, setup=cornered)
    brain, lib, st = sim.brain, sim.library, sim.state
    sim.step(brain.dt)
    rest = (lib.id("brake"), lib.stage_names(lib.id("brake")).index("rest"))
    assert (st.motion[0], st.stage[0]) == rest and brain.waits == 1 and brain.tries[0] == 0
    waited = brain.wait_until[0] - (sim.steps - 1)  # from the step it decided at
    assert abs(waited * brain.dt - WAIT_S * (1.0 + brain.rank[0] / len(brain.rank))) < 0.5 * brain.dt
    for _ in range(brain.wait_until[0] - sim.steps - 1):
        sim.step(brain.dt)
    assert (st.motion[0], st.stage[0]) == rest and st.speed[0] == 0.0  # still waiting
    for _ in range(brain.every + 1):
        sim.step(brain.dt)
    assert (st.motion[0], st.stage[0]) != rest  # tried again


def _mixed_tank_run(folder, seed, seconds=20.0, behaviour=""):
    """The mixed tank (`mixed_fig13`, with behaviour's lines) run for seconds at 30 fps's step."""
    from fishmotion.simulation import step_size

    sim = tank_simulation(load_scenario(mixed_fig13(folder, behaviour), seed=seed))
    dt, _ = step_size(30.0)
    for _ in range(int(round(seconds / dt))):
        sim.step(dt)
    return sim


def test_eels_trout_and_goldfish_at_rest_in_contact_get_apart(tmp_path):
    """30 trout, 8 eels and 30 goldfish in paper-fig13's world, seed 7, 20 s: a goldfish's head against an
    eel's tail, a trout's against another eel's, each pair held at every start for the rest of the run (317 holds
    in 20 s, 303 of them by fish). Swimming on counted as a try, the touching pair found on the guard's bodies
    and one of them waiting, no backing into a fish, a fish with no way out waiting WAIT_S: 54 holds (50 with
    climbing turns and the climbing step). No violation either way."""
    sim = _mixed_tank_run(tmp_path, seed=7)
    assert sim.brain.rail.held < 150
    _no_violations(sim)


def test_an_eel_whose_fin_moves_are_held_at_once_waits_instead(tmp_path):
    """The mixed tank (as above) with level turns, seed 1, 20 s: an eel at rest 10 mm from a trout at rest crept,
    swam on and swam on, each start held at once, for 6 s (130 of the run's 149 holds). It waited instead once two
    fin moves had been held at once (38 holds); now it backs off or creeps only where the rail would not hold that
    at once (`Brain._free_to_fin`), and waits otherwise: 34 (26 with climbing turns)."""
    sim = _mixed_tank_run(tmp_path, seed=1, behaviour="turns_climb = false")
    assert sim.brain.rail.held < 100
    _no_violations(sim)


def test_a_fish_held_bent_against_a_wall_swims_off(tank_run):
    """A fish held mid-beat, its tail 1.2 mm from a wall and its head 56 mm (as fish 14 of paper-fig13 seed 3 was,
    held 115 times from 25.6 s to the end of 30 s; here alone in an empty tank): resuming its frozen tail beat at
    once swung the tail into the wall whatever it did next, and the rail held it for good. Letting the frozen
    wave die down first frees it."""
    from fishmotion.state import heading_rotation

    def held_bent(sim):
        st, lib = sim.state, sim.library
        brake = lib.id("brake")
        st.position[0] = [0.05632, 0.24369, 1.06229]
        st.rotation[0] = heading_rotation(np.radians([-52.69]), np.radians([-1.728]))[0]
        st.heading[0] = np.radians(-52.69)
        st.speed[0] = 0.0
        st.phase[0] = st.stage_phase[0] = 629.4851
        st.intensity[0] = 1.6074  # the burst level of the C-turn it was held in
        st.motion[0], st.stage[0] = brake, lib.stage_names(brake).index("rest")
        st.stage_time[0] = 0.048
        st.gesture_from[0] = np.radians([0.5345] * 2 + [1.069] * 2 + [1.6034] * 6 + [1.069] * 3 + [0.5345] * 2
                                        + [28.505] * 2)
        st.on_path[0] = False
        # the body where it lay: its head tip swings A(0)·sin(ω t)·I to the right of the body frame's origin
        swing = sim.table.amplitude_m[0, 0] * np.sin(st.phase[0]) * st.intensity[0]
        st.position[0] -= st.rotation[0, :, 2] * swing

    sim, track = tank_run("""
[[fish]]
positions = [[0.05632, 0.24369, 1.06229]]
""", seconds=10.0, setup=held_bent)
    head = track["position"][:, 0]
    # it swims off: 5 holds and three back-offs in, it turns about at 6.4 s and cruises away from 7.7 s (with the
    # same try again and again, ~5 s and 55 holds in; before the wave relaxed, it was held 161 times in 8 s and
    # its tail crept to 0.6 mm from the wall)
    assert np.linalg.norm(head[-1] - head[0]) > 2 * sim.table.length_m[0]
    assert sim.brain.rail.held < 20  # 5 (55 trying one candidate again and again)
    _no_violations(sim)



def _starts_and_restarts(sim, seconds):
    """Run sim for seconds in steps of 5 ms; (turns started, candidates begun again) as each decision pass left
    the state: a path begun (new control points, or the stage's clock back to 0) of the motion, side and size the
    fish was on is a restart. The size: an S-turn's chord, first to last control point, as long (its path is the
    same from any pose); a C- or L-turn turns a fraction of its candidate's angle drawn afresh at each decision
    (`decide.TURN_SPREAD`), so for those the candidate whose range of angles holds the angle between the path's
    first and last edges, the same before and after."""
    from fishmotion.tank.decide import CANDIDATES, TURN_SPREAD

    st, turns = sim.state, [sim.library.id(name) for name in ("c-turn", "l-turn", "s-turn")]
    angles = {sim.library.id(m): sorted({c.angle_deg for c in CANDIDATES if c.motion == m})
              for m in ("c-turn", "l-turn")}
    counts = [0, 0]
    decide = sim.brain._decide

    def candidate_of(path, motion):
        """(N,) for a C- or L-turn's path the index of its candidate angle (−1 for another motion or none)."""
        first, last = path[:, 1] - path[:, 0], path[:, 3] - path[:, 2]
        cos = (first * last).sum(axis=1) / (np.linalg.norm(first, axis=1) * np.linalg.norm(last, axis=1))
        turned = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        out = np.full(len(path), -1)
        for m, options in angles.items():
            for j, a in enumerate(options):
                out[(motion == m) & (turned > (1 - TURN_SPREAD) * a - 1e-6) & (turned <= a + 1e-6)] = j
        return out

    def counted(*args):
        path, on, motion, side, clock = (st.path.copy(), st.on_path.copy(), st.motion.copy(),
                                         np.sign(st.gesture_gain), st.stage_time.copy())
        decide(*args)
        begun = st.on_path & (~on | (st.stage_time == 0.0) & (clock != 0.0) | np.any(st.path != path, axis=(1, 2)))
        chord = np.isclose(np.linalg.norm(st.path[:, 3] - st.path[:, 0], axis=1),
                           np.linalg.norm(path[:, 3] - path[:, 0], axis=1), rtol=0, atol=1e-9)
        before, now = candidate_of(path, motion), candidate_of(st.path, st.motion)
        same = np.where(np.isin(st.motion, list(angles)), (now == before) & (now >= 0), chord)
        again = begun & on & (st.motion == motion) & (np.sign(st.gesture_gain) == side) & same
        counts[0] += int((begun & ~again & np.isin(st.motion, turns)).sum())
        counts[1] += int(again.sum())

    sim.brain._decide = counted
    for _ in range(int(round(seconds * 200))):
        sim.step(1 / 200)
    return tuple(counts)


def test_a_motion_begun_again_is_counted_as_replanned_not_as_chosen(tmp_path):
    """Two trout side by side 60 mm apart, each in the other's way and nothing else near, often find no candidate
    free. Each then took again the candidate it was on at every decision pass, creeping through its first stage
    (112 turns in 8 s, 7.0 a fish-second, 80 of them C-turns; 44 were such restarts). It now keeps the one it is
    on. A candidate begun again where it is free (the one the fish is on, from where it is) is counted as
    replanned: counted from the state pass by pass, starts and restarts agree with the brain's counts, in that
    pair and in 30 fish of paper-fig13, where some replan. Level turns (turns_climb = false): a climbing turn's
    rise follows the fish's height, so its shape alone does not say which candidate it was."""
    from fishmotion.tank import load_scenario, tank_simulation

    path = tmp_path / "pair.toml"
    path.write_text("[tank]\nsize = [2.0, 1.0, 1.0]\n[behaviour]\nturns_climb = false\n[[fish]]\n"
                    "positions = [[1.0, 0.5, 0.5], [1.0, 0.5, 0.56]]\nheadings_deg = [0, 0]\n")
    fig13 = shipped_with(tmp_path, "paper-fig13", "turns_climb = false")
    for scenario, fish, seconds in ((path, None, 8.0), (fig13, 30, 3.0)):
        sim = tank_simulation(load_scenario(scenario, fish=fish, seconds=seconds))
        assert not sim.brain.params.turns_climb
        started, restarted = _starts_and_restarts(sim, seconds)
        chosen = sum(sim.brain.chosen[k] for k in ("c-turn", "l-turn", "s-turn"))
        assert (chosen, sim.brain.replanned) == (started, restarted), scenario
        assert chosen / (sim.state.n * seconds) < 4.0  # turns a fish-second (7.0 in the pair before)
        _no_violations(sim)
    assert restarted > 0  # paper-fig13's fish replan now and then


def test_a_fish_with_its_tail_against_the_wall_behind_it_swims_off(tmp_path):
    """An eel given with its tail tip 9 mm from the wall behind it and 1.7 m of open water ahead: the world too near
    only where its body lies now does not block the way ahead (it braked at once, and covered 0.38 m in 5 s)."""
    from fishmotion.tank import load_scenario, tank_simulation

    path = tmp_path / "eel.toml"
    path.write_text('[tank]\nsize = [2.0, 0.8, 1.2]\n[[fish]]\nspecies = "european-eel"\n'
                    "positions = [[1.7, 0.3, 0.6]]\nheadings_deg = [180]\n")
    sim = tank_simulation(load_scenario(path, seconds=3))
    start = sim.state.position[0].copy()
    sim.run(3, 30)
    assert sim.brain.chosen["brake"] == 0 and sim.brain.stuck == 0, dict(sim.brain.chosen)
    # the old run's 0.38 m in 5 s was a quarter of this: most of the way at cruising speed
    assert np.linalg.norm(sim.state.position[0] - start) > 0.8 * 3 * sim.table.cruise_speed_mps[0]
    _no_violations(sim)


@pytest.mark.parametrize("held", ["no", "near the world", "near a fish"])
def test_a_fish_held_on_the_candidate_it_took_at_rest_takes_another(tank_run, monkeypatch, held):
    """A trout at rest 0.25 m from a wall, facing it, decides: its way ahead is blocked and it takes a free turn.
    Put back at rest where it was and asked again, it takes that turn again (no jitter, no spread of angles: one
    cost each); held there at once by the guard rail (whose sweep of the bent body refused what the decision's
    found free), it takes another free candidate; held there because of a fish, it takes the same (fish move
    off). Before, a trout at rest 4 cm from a wall in a 60 s paper-fig13 run took the same C-turn and was held
    at once, every 0.14 s for 14 s."""
    import fishmotion.tank.decide as decide

    monkeypatch.setattr(decide, "JITTER", 0.0)
    monkeypatch.setattr(decide, "TURN_SPREAD", 0.0)
    before = {}

    def at_rest(sim):
        put_at_rest(sim, [[0.25, 0.6, 0.75]], [180.0])
        before.update(state=sim.state.take(np.array([0])))

    sim, _ = tank_run(parked(1), seconds=0.005, setup=at_rest)
    brain, st = sim.brain, sim.state
    first = int(brain.taken[0])
    assert first >= 0 and st.on_path[0]  # a candidate, begun
    put_back = before["state"]
    st.put(np.array([0]), put_back)
    if held != "no":
        world = held == "near the world"
        brain.rail._hold(sim, np.array([0]), np.array([world]), np.array([not world]))
    brain.slot[0] = sim.steps % brain.every  # its turn to decide at the next step
    sim.step(brain.dt)
    again = int(brain.taken[0])
    assert again >= 0 and st.on_path[0]
    assert (again != first) == (held == "near the world")
    assert brain.candidates[again].motion in ("c-turn", "l-turn", "s-turn", "ascend", "descend")


def test_a_fish_that_swam_on_from_rest_into_the_world_does_not_swim_on_there_again(tank_run):
    """A trout at rest facing a wall, just far enough from it that its run ahead is free, swims on; a few
    decisions later, a little nearer, the run is blocked, and it turns away. Put back at rest where it swam on
    from, it turns rather than swim on again; with that memory cleared, it swims on. Before, a trout in paper-50
    swam on from rest, braked 0.15 m on, backed off four times and swam on again, over and over for 15 s."""

    def at_rest(sim, x):
        put_at_rest(sim, [[x, 0.6, 0.75]], [180.0])
        sim.brain.slot[0] = sim.steps % sim.brain.every  # its turn to decide at the next step

    def decide_at_rest(x):
        sim, _ = tank_run(parked(1), seconds=0.005)  # one step: the brain is set up
        at_rest(sim, x)
        sim.step(sim.brain.dt)
        return sim, sim.library.names[sim.state.motion[0]]

    # the nearest start, 5 mm apart, from which it swims on (0.39 m with the default look-ahead)
    x = next(x for x in np.arange(0.30, 0.50, 0.005) if decide_at_rest(x)[1] == "cruise")
    sim, _ = decide_at_rest(x)
    brain, st = sim.brain, sim.state
    for _ in range(int(2.0 / brain.dt)):  # it gathers speed from rest until a decision finds the run blocked
        sim.step(brain.dt)
        if sim.library.names[st.motion[0]] != "cruise":
            break
    assert brain.no_straight[0]  # blocked by the world within a body length of where it swam on from
    assert 0.0 < x - st.position[0, 0] < sim.table.length_m[0]
    for forget in (False, True):
        if forget:
            brain.no_straight[0] = False
        at_rest(sim, x)
        sim.step(brain.dt)
        assert (sim.library.names[st.motion[0]] == "cruise") == forget
    _no_violations(sim)


POCKET = """
[[obstacles]]
shape = "box"
center = [0.45, 0.25, 1.05]
size = [0.3, 0.3, 0.3]
[[obstacles]]
shape = "box"
center = [1.05, 0.35, 1.2]
size = [0.25, 0.25, 0.25]
[[fish]]
positions = [[0.64, 0.37, 1.315]]
headings_deg = [25.0]
"""


@pytest.mark.parametrize("steep, spread", [(False, False), (True, False), (False, True), (True, True)])
def test_a_fish_in_a_pocket_gets_out(tank_run, monkeypatch, steep, spread):
    """paper-fig13's pocket: a strip 0.3 m wide between two boxes (tops at y = 0.4 and 0.475) and the wall
    z = 1.5. A trout swimming in it at y = 0.37 finds a 180° C-turn its only free candidate at either end; turning
    by just that, with no sharp climb, it swims to and fro there (seed 2 of a 60 s run: for 45 s). A sharp climb
    takes it out over the box ahead, 48° at the steepest; turns by a varying angle (`TURN_SPREAD`) take it out
    along the strip."""
    import fishmotion.tank.decide as decide

    if not steep:
        monkeypatch.setattr(decide, "CANDIDATES", tuple(c for c in decide.CANDIDATES if not c.sharp))
    if not spread:
        monkeypatch.setattr(decide, "TURN_SPREAD", 0.0)
    sim, track = tank_run(POCKET, seconds=6.0, behaviour="altitude_m = [0.37, 0.37]")
    x, y, z = track["position"][:, 0].T
    inside = (x > 0.4) & (x < 0.7) & (y < 0.38) & (z > 1.2)
    if steep or spread:  # out of the strip for a second on end, and in it less than half the time (it may swim
        # back through it later: with turns begun from rest no longer creeping, the spread case did, at 5.3-6.3 s)
        edges = np.flatnonzero(np.diff(np.concatenate(([1], inside.astype(int), [1]))))
        assert (edges[1::2] - edges[::2]).max(initial=0) * (1 / 200) >= 1.0 and inside.mean() < 0.5
    else:
        assert inside.all() and sim.brain.chosen["c-turn"] >= 6  # to and fro
    if steep and not spread:
        assert y.max() > 0.475 + 0.03 and x.max() > 1.2  # over the box ahead and past it
    _no_violations(sim)


def test_a_turn_candidate_turns_a_varying_fraction_of_its_angle(tank_run):
    """A trout at rest 0.25 m from a wall, facing it, decides again and again (put back each time): every turn it
    takes turns by (1 − TURN_SPREAD, 1] of its candidate's angle (the path's last leg, P2 → P3, lies along the new
    heading), and not by one angle every time."""
    import fishmotion.tank.decide as decide

    def at_rest(sim):
        put_at_rest(sim, [[0.25, 0.6, 0.75]], [180.0])

    sim, _ = tank_run(parked(1), seconds=0.005, setup=at_rest)
    brain, st = sim.brain, sim.state
    fractions = []
    for _ in range(16):
        cand = brain.candidates[brain.taken[0]] if brain.taken[0] >= 0 else None
        if cand is not None and cand.angle_deg is not None:
            leg = st.path[0, 3] - st.path[0, 2]
            turned = np.degrees(np.arccos(np.clip(-leg[0] / np.linalg.norm(leg), -1.0, 1.0)))  # from heading −X
            fractions.append(turned / cand.angle_deg)
        at_rest(sim)
        brain.slot[0] = sim.steps % brain.every
        sim.step(brain.dt)
    fractions = np.array(fractions)
    assert len(fractions) >= 8
    assert np.all(fractions > 1.0 - decide.TURN_SPREAD - 1e-9) and np.all(fractions <= 1.0 + 1e-9)
    assert fractions.max() - fractions.min() > 0.3 * decide.TURN_SPREAD


@pytest.mark.parametrize("at_rest", [False, True])
def test_a_sharp_climb_is_taken_swimming_not_from_rest(tank_run, monkeypatch, at_rest):
    """In the pocket, with turns by their whole angle, a trout swimming takes the sharp climb; one at rest there
    takes another way (from rest, two eels 0.2 m apart that took sharp paths were held together for 12 s)."""
    import fishmotion.tank.decide as decide

    monkeypatch.setattr(decide, "TURN_SPREAD", 0.0)

    def setup(sim):
        if at_rest:
            put_at_rest(sim, [[0.64, 0.37, 1.315]], [25.0])

    sim, _ = tank_run(POCKET, seconds=0.005, behaviour="altitude_m = [0.37, 0.37]", setup=setup)
    brain = sim.brain
    for _ in range(int(0.2 / brain.dt)):
        if brain.taken[0] >= 0:
            break
        sim.step(brain.dt)
    assert brain.taken[0] >= 0
    assert brain.candidates[brain.taken[0]].sharp == (not at_rest)


@pytest.mark.parametrize("climbs", [True, False])
def test_a_fish_below_its_height_turning_away_from_a_wall_climbs_as_it_turns(tmp_path, climbs):
    """Where turns climb (behaviour.turns_climb, the default), a fish blocked by the wall ahead while below its
    preferred height takes a turn that climbs toward that height on the way (by TURN_RISE_LENGTHS at most), not a
    level turn and a climb after it (the default, so not written). With turns_climb = false the turn is level."""
    from conftest import BASE
    from fishmotion.tank.decide import TURN_RISE_LENGTHS

    path = tmp_path / "wall.toml"
    path.write_text(BASE + f"""altitude_m = [0.6, 0.65]
{'' if climbs else 'turns_climb = false'}
[[fish]]
positions = [[2.75, 0.2, 0.75]]
headings_deg = [0.0]
""")
    sim = tank_simulation(load_scenario(path, seconds=3.0))
    lib, st = sim.library, sim.state
    turns = {lib.id(m) for m in TURN_RISE_LENGTHS}
    L = float(sim.table.length_m[0])
    y0, started = st.position[0, 1], None
    for _ in range(400):
        sim.step(1.0 / 200.0)
        if st.on_path[0] and st.motion[0] in turns:
            started = st.path[0].copy(), lib.names[st.motion[0]]
            break
    assert started is not None, sim.brain.chosen
    p, name = started
    assert sim.brain.chosen["ascend"] == 0  # it did not climb first
    # the bed lies at 0 here, so it is ~0.4 m below its height: the turn rises as far as that turn may
    rise = TURN_RISE_LENGTHS[name] * L if climbs else 0.0
    assert p[3, 1] - p[0, 1] == pytest.approx(rise, rel=1e-9, abs=1e-12)
    assert p[0, 1] == pytest.approx(y0, abs=0.01)
    for _ in range(400):
        sim.step(1.0 / 200.0)
    if climbs:
        assert st.position[0, 1] > y0 + 0.9 * rise
    assert st.position[0, 0] < 2.9
    _no_violations(sim)


@pytest.mark.parametrize("motion, kw", [("c-turn", {"angle_deg": [135.0]}), ("l-turn", {"angle_deg": [90.0]}),
                                        ("s-turn", {"offset_m": [0.15]})])
@pytest.mark.parametrize("rise", [0.0, 0.02])
def test_a_turn_planned_for_a_pitched_fish_levels_out_at_the_height_of_p1(motion, kw, rise):
    """Where turns climb, a fish pitched 25° up that turns sets off along its pitch (P0P1 as planned in its own frame)
    and levels out: P2 and P3 as from its level frame, lifted to P1's height and the rise on top. Otherwise the plan
    is `plan_paths`' own."""
    from fishmotion.species import SpeciesTable, get_species
    from fishmotion.state import heading_rotation
    from fishmotion.tank.decide import _turn_paths
    from fishmotion.turns import plan_paths

    table = SpeciesTable.of((get_species("rainbow-trout"),))
    at = np.array([[1.0, 0.5, 0.7]])
    pitched, level = heading_rotation(np.radians([30.0]), np.radians([25.0])), heading_rotation(np.radians([30.0]))
    kw = {**kw, "height_m": [rise]}
    own = plan_paths(table, [0], at, pitched, motion, [1.0], **kw)[0]
    flat = plan_paths(table, [0], at, level, motion, [1.0], **kw)[0]
    p = _turn_paths(table, np.array([0]), at, pitched, motion, np.array([1.0]), **kw)[0]
    assert np.array_equal(p[:2], own[:2])  # leaves along its pitch
    lift = own[1, 1] - at[0, 1]
    assert lift > 0.0
    assert p[2:, [0, 2]] == pytest.approx(flat[2:, [0, 2]], abs=1e-12)  # the level plan's plan view…
    assert p[2:, 1] == pytest.approx(flat[2:, 1] + lift, abs=1e-12)  # …at P1's height, the rise on top
    assert p[3, 1] == pytest.approx(p[2, 1], abs=1e-12)  # ends level
    same = _turn_paths(table, np.array([0]), at, pitched, motion, np.array([1.0]), level_out=False, **kw)[0]
    assert np.array_equal(same, own)
    flat_fish = _turn_paths(table, np.array([0]), at, level, motion, np.array([1.0]), **kw)[0]
    assert np.array_equal(flat_fish, flat)  # a level fish's turn is as planned
