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
from .exporters import exporter_for
from .motions import MotionLibrary, default_library, shipped_motion, with_gestures_file
from .play import enter
from .recording import Recording
from .simulation import Simulation
from .species import SpeciesTable, get_species
from .state import FishState, heading_rotation


def check_run(seconds: float, fps: float) -> None:
    """FishmotionError unless seconds and fps are positive finite numbers."""
    for name, value in (("seconds", seconds), ("fps", fps)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise FishmotionError(f"--{name} must be a positive number, got {value!r}")
    if fps > 1000:
        raise FishmotionError(f"--fps must be at most 1000, got {fps!r}")


def start_motion(lib: MotionLibrary, table: SpeciesTable, state: FishState, which, motion_id: int,
                 side=1.0, angle=None, **path_options) -> None:
    """Begin motion ``motion_id`` for the fish selected by ``which`` (bool (N,)): stage 0, key frames scaled by
    the side (+1 left, −1 right) and, for motions with a reference angle, by angle / reference angle."""
    which = np.asarray(which, bool)
    gain = np.ones(state.n) * np.where(lib.sided[motion_id], side, 1.0)
    ref = lib.reference_angle[motion_id]
    if angle is not None and np.isfinite(ref):
        gain = gain * np.asarray(angle) / ref
    state.gesture_gain[which] = np.broadcast_to(gain, (state.n,))[which]
    enter(lib, state, which, motion_id, 0)


def motion_setup(name: str, species: str = "rainbow-trout", seed: int = 0, gestures: str | Path | None = None,
                 **params) -> Simulation:
    """A Simulation of one fish at the origin, heading +X_w, upright, cruising, about to perform ``name``."""
    sp = get_species(species)
    motion = shipped_motion(name)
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
    check_run(seconds, fps)
    sim = motion_setup(name, species=species, seed=seed, gestures=gestures, **params)
    rec = Recording()
    sim.run(seconds, fps, [rec], title=name)
    return rec


def write_motion(name: str, out: str | Path, seconds: float = 3.0, fps: float = 30.0,
                 species: str = "rainbow-trout", seed: int = 0, gestures=None, progress=None, **params):
    """Simulate ``name`` and write it to ``out`` (format from the suffix). Returns the RecordingInfo."""
    check_run(seconds, fps)
    sim = motion_setup(name, species=species, seed=seed, gestures=gestures, **params)
    sink = exporter_for(out)
    return sim.run(seconds, fps, [sink], progress=progress, title=name)
