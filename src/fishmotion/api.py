"""The Python API for single motions: one fish, one motion, a recording or a file.

    >>> import fishmotion
    >>> rec = fishmotion.simulate_motion("glide", seconds=3, fps=30)
    >>> rec.stack("speed").shape          # (frames, fish)
    (91, 1)
    >>> fishmotion.write_motion("brake", "brake.csv", seconds=3)   # doctest: +SKIP
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import FishmotionError
from .exporters import check_disk_room, exporter_for, not_an_input
from .motions import MotionLibrary, default_library, shipped_motion, with_gestures_file
from .play import enter
from .recording import Recording
from .simulation import Simulation, frame_count
from .species import SpeciesTable, get_species
from .state import FishState, heading_rotation
from .turns import DEFAULT_ANGLE_DEG, arc_table, check_params, plan_paths

MAX_SECONDS = 24 * 3600.0
MAX_FPS = 1000.0
MIN_FPS = 0.1


def run_problem(seconds: float, fps: float) -> tuple[str, str] | None:
    """(which, what is wrong) where seconds or fps is not a positive finite number in range, else None: shared by
    the command line's options (`check_run`) and a scenario file's [run] entries."""
    for name, value in (("seconds", seconds), ("fps", fps)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            return name, "must be a positive number"
    if not MIN_FPS <= fps <= MAX_FPS:
        return "fps", f"must be between {MIN_FPS:g} and {MAX_FPS:g}"
    if seconds > MAX_SECONDS:
        return "seconds", f"must be at most {MAX_SECONDS:g} (a day)"
    return None


def check_run(seconds: float, fps: float, seed: int = 0) -> None:
    """FishmotionError unless seconds and fps are positive finite numbers in range and seed is ≥ 0."""
    problem = run_problem(seconds, fps)
    if problem is not None:
        name, what = problem
        raise FishmotionError(f"--{name} {what}, got {seconds if name == 'seconds' else fps!r}")
    if not (isinstance(seed, int) and seed >= 0):
        raise FishmotionError(f"--seed must be a whole number ≥ 0, got {seed!r}")


def start_motion(lib: MotionLibrary, table: SpeciesTable, state: FishState, which, motion_id: int,
                 side=1.0, angle=None, offset=None, height=None, sharp=False, skip_lead_in=False,
                 paths=None) -> None:
    """Begin motion ``motion_id`` for the fish selected by ``which`` (bool (N,)).

    Key frames are mirrored by ``side`` (+1 left, −1 right) and, for motions with a reference angle, scaled by
    angle / reference angle. Path motions get their Bezier path planned from each fish's pose now (see
    `fishmotion.turns.plan_paths`). side, angle (degrees), offset and height (metres) are scalars or (N,) arrays.
    ``skip_lead_in`` starts after the stages marked ``lead_in`` (the half second of cruising that clips open with).
    ``paths`` (K, 4, 3), if given, are the selected fish's paths as `plan_paths` made them with these parameters
    (a caller that planned them already, to test them, need not have them planned again).
    """
    ids = np.flatnonzero(np.asarray(which, bool))

    def pick(v):
        return v if v is None or np.ndim(v) == 0 else np.broadcast_to(np.asarray(v, float), (state.n,))[ids]

    start_motion_of(lib, table, state, ids, motion_id, pick(side), pick(angle), pick(offset), pick(height), sharp,
                    skip_lead_in, paths)


def start_motion_of(lib: MotionLibrary, table: SpeciesTable, state: FishState, ids, motion_id: int,
                    side=1.0, angle=None, offset=None, height=None, sharp=False, skip_lead_in=False,
                    paths=None) -> None:
    """`start_motion` for the fish ids (K,) (distinct), with side, angle, offset and height scalars or (K,) arrays,
    one value per fish of ids, and paths (K, 4, 3) in the order of ids: no work on the other fish (a tank
    starts motions for a few of many fish at a time)."""
    ids = np.asarray(ids, np.int64)
    k = len(ids)
    name = lib.names[motion_id]
    side = np.broadcast_to(np.asarray(side, float), (k,))
    gain = np.where(lib.sided[motion_id], side, 1.0)
    ref = lib.reference_angle[motion_id]
    if np.isfinite(ref):
        turn = np.radians(np.broadcast_to(DEFAULT_ANGLE_DEG.get(name, 90.0) if angle is None else angle, (k,)))
        gain = gain * turn / ref
    first = int(lib.first_stage[motion_id]) if skip_lead_in else 0
    enter(lib, state, ids, motion_id, first)  # captures the pose now, under the old motion's gain
    state.gesture_gain[ids] = gain
    state.on_path[ids] = False
    if lib.motions[motion_id].path:
        def each(v):
            return None if v is None else np.broadcast_to(np.asarray(v, float), (k,))

        if paths is None:
            paths = plan_paths(table, state.species[ids], state.position[ids], state.rotation[ids], name, side,
                               each(angle), each(offset), each(height), sharp)
        state.path[ids] = paths
        state.path_arc[ids] = arc_table(paths)
        state.path_s[ids] = 0.0
        state.path_lo[ids] = 0
        state.on_path[ids] = True
        state.stage_path[ids] = 0.0


SIDES = {"left": 1.0, "right": -1.0}


def side_sign(side):
    """A side as start_motion takes it, +1 (left) or −1 (right): "left" or "right" (as on the command line), or
    numbers (a scalar or (N,)) that are ±1 each (a side of 2 mirrored the key frames twice as far, past the
    species' largest turn)."""
    if isinstance(side, str):
        if side not in SIDES:
            raise FishmotionError(f"side must be left or right (or 1 or -1), got {side!r}")
        return SIDES[side]
    try:
        values = np.asarray(side, float)
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if values.size == 0 or not np.all(np.isin(values, (-1.0, 1.0))):
        shown = repr(side) if values.size <= 4 else f"{values.size} values, not all ±1"
        raise FishmotionError(f"side must be left or right (or 1 or -1), got {shown}")
    return side


def motion_setup(name: str, species: str = "rainbow-trout", seed: int = 0, gestures: str | Path | None = None,
                 **params) -> Simulation:
    """A Simulation of one fish at the origin, heading +X_w, upright, cruising, about to perform ``name``; side
    may be "left" or "right" as well as ±1."""
    if "side" in params:
        params["side"] = side_sign(params["side"])
    sp = get_species(species)
    motion = shipped_motion(name)
    check_params(name, sp.max_turn_deg, params.get("angle"), params.get("offset"), params.get("height"))
    overrides = {name: with_gestures_file(motion, gestures)} if gestures else None
    lib = default_library(overrides)
    table = SpeciesTable.of((sp,))
    rng = np.random.default_rng(seed)
    state = FishState(
        species=np.zeros(1, np.int64),
        position=np.zeros((1, 3)),
        rotation=heading_rotation(np.zeros(1)),
        speed=np.array([sp.cruise_speed_mps]),
        phase=rng.uniform(0.0, 2 * np.pi, 1),  # the seed sets where in its tail beat the fish starts
    )
    start_motion(lib, table, state, np.ones(1, bool), lib.id(name), **params)
    return Simulation(table, lib, state)


def simulate_motion(name: str, seconds: float = 3.0, fps: float = 30.0, species: str = "rainbow-trout",
                    seed: int = 0, gestures: str | Path | None = None, **params) -> Recording:
    """Simulate one fish performing ``name``; the frames in memory (see `Recording`)."""
    check_run(seconds, fps, seed)
    sim = motion_setup(name, species=species, seed=seed, gestures=gestures, **params)
    rec = Recording()
    sim.run(seconds, fps, [rec], title=name)
    return rec


def write_motion(name: str, out: str | Path, seconds: float = 3.0, fps: float = 30.0,
                 species: str = "rainbow-trout", seed: int = 0, gestures=None, progress=None, **params):
    """Simulate ``name`` and write it to ``out`` (format from the suffix). Returns the RecordingInfo."""
    check_run(seconds, fps, seed)
    not_an_input(out, gestures)
    sink = exporter_for(out)
    check_disk_room(sink, out, 1, frame_count(seconds, fps))
    sim = motion_setup(name, species=species, seed=seed, gestures=gestures, **params)
    return sim.run(seconds, fps, [sink], progress=progress, title=name)
