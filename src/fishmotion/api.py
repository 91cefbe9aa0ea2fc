"""The Python API for single motions: one fish, one motion, a recording or a file.

    >>> import fishmotion
    >>> rec = fishmotion.simulate_motion("glide", seconds=3, fps=30)
    >>> rec.stack("speed").shape          # (frames, fish)
    (91, 1)
    >>> fishmotion.write_motion("brake", "brake.csv", seconds=3)   # doctest: +SKIP
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from .errors import FishmotionError, FishmotionNote, option
from .exporters import check_disk_room, exporter_for, not_an_input
from .motions import END, MOTION_NAMES, default_library, shipped_motion, with_gestures_file
from .play import start_motion
from .recording import Recording
from .simulation import Simulation, check_run, frame_count, is_number
from .species import SpeciesTable, get_species
from .state import FishState, heading_rotation
from .turns import check_params

SIDES = {"left": 1.0, "right": -1.0}
MOTION_PARAMETERS = ("side", "angle", "offset", "height")  # what simulate_motion and write_motion pass on


def side_sign(side):
    """A side as start_motion takes it, +1 (left) or −1 (right): "left" or "right" (as on the command line), or
    numbers (a scalar or (N,)) that are ±1 each (a side of 2 mirrored the key frames twice as far, past the
    species' largest turn)."""
    if isinstance(side, str):
        if side.strip().lower() in SIDES:  # "Right" as typed
            return SIDES[side.strip().lower()]
        try:  # a sign as typed on the command line ("-1"), then held to ±1 as numbers are
            number = float(side)
        except ValueError:
            raise FishmotionError(f"side must be left or right (or 1 or -1), got {side!r}") from None
        if number not in (-1.0, 1.0):
            raise FishmotionError(f"side must be left or right (or 1 or -1), got {side!r}")
        return number
    try:
        values = np.asarray(side, float)
        if np.asarray(side).dtype == bool:  # True is not a side
            raise ValueError
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if values.size == 0 or not np.all(np.isin(values, (-1.0, 1.0))):
        shown = repr(side) if values.size <= 4 else f"{values.size} values, not all ±1"
        raise FishmotionError(f"side must be left or right (or 1 or -1), got {shown}")
    return side


def motion_setup(name: str, species: str = "rainbow-trout", seed: int = 0, gestures: str | Path | None = None,
                 **params) -> Simulation:
    """A Simulation of one fish at the origin, heading +X_w, upright, cruising, about to perform ``name``.

    params (MOTION_PARAMETERS): side "left" or "right" (or ±1); angle in degrees (c-turn, l-turn); offset and
    height in metres (s-turn; ascend, descend, and a turn's climb (+) or dive (−)). FishmotionError (one line) for
    any other, or a value not a number."""
    if gestures is not None and not isinstance(gestures, (str, os.PathLike)):
        raise FishmotionError(f"gestures must be a TOML file's path, got {gestures!r}")
    unknown = sorted(set(params) - set(MOTION_PARAMETERS))
    if unknown:
        raise FishmotionError(f"unknown motion parameter {unknown[0]!r}; a motion takes "
                              f"{', '.join(MOTION_PARAMETERS)}")
    for key in ("angle", "offset", "height"):
        if params.get(key) is not None:
            value = params[key]
            if isinstance(value, np.ndarray) and value.ndim == 0:  # np.array(90.0): one number
                value = value.item()
            if not is_number(value):  # one fish: one number (a string, a list or an array is refused)
                raise FishmotionError(f"{key} must be a number, got {params[key]!r}")
            params[key] = float(value)
    if "side" in params:
        params["side"] = side_sign(params["side"])
        if np.ndim(params["side"]) != 0:
            raise FishmotionError(f"side of one fish must be one value, got {params['side']!r}")
    sp = get_species(species)
    motion = shipped_motion(name)
    if "side" in params and not motion.sided:  # as an angle is refused where it does not apply
        sided = [n for n in MOTION_NAMES if shipped_motion(n).sided]
        raise FishmotionError(f"{option('side')} applies to {', '.join(sided[:-1])} and {sided[-1]}, not {name}")
    check_params(name, sp.max_turn_deg, params.get("angle"), params.get("offset"), params.get("height"),
                 length_m=sp.length_m)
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
    """Simulate one fish performing motion ``name``; the frames in memory (a `Recording`: ``rec.stack("speed")``
    is (frames, 1) m/s).

    name: cruise, burst, glide, brake, c-turn, l-turn, s-turn, ascend or descend (MOTION_NAMES). The fish starts
    at the origin heading +X, upright, cruising at its species' steady speed. seconds (3) and fps (30) make
    frames at t = 0, 1/fps, … (`simulation.frame_count`); species (see `species_names`, default rainbow-trout);
    seed sets where in its tail beat the fish starts; gestures: a TOML file replacing the motion's key frames.
    params: side "left" or "right" (or ±1; default left), angle in degrees (c-turn 1 to the species' limit,
    default 120; l-turn 45–120, default 90), offset (s-turn) and height (ascend, descend) in metres (default a
    body length); a turn's height, climbed (+) or dived (−) as it turns (default none, at most a body length).
    FishmotionError (one line) for bad input; a FishmotionNote warning where the clip ends before
    the motion does or runs longer than asked."""
    check_run(seconds, fps, seed)
    sim = motion_setup(name, species=species, seed=seed, gestures=gestures, **params)
    rec = Recording()
    sim.run(seconds, fps, [rec], title=name)
    _note_unfinished(sim, name)
    return rec


def write_motion(name: str, out: str | Path, seconds: float = 3.0, fps: float = 30.0,
                 species: str = "rainbow-trout", seed: int = 0, gestures=None, progress=None,
                 writer_options: dict | None = None, **params):
    """`simulate_motion`, written to ``out`` as it runs (the format by its suffix: .csv, .parquet, .glb, .usda,
    .usdc, .usd, .mp4, .gif, .png; written to a temporary file renamed into place). ``writer_options`` go to its
    writer (`exporters.exporter_for`: a video's size, fps, camera…). Returns the RecordingInfo."""
    check_run(seconds, fps, seed)
    not_an_input(out, gestures)
    sink = exporter_for(out, **(writer_options or {}))
    check_disk_room(sink, out, 1, frame_count(seconds, fps))
    sim = motion_setup(name, species=species, seed=seed, gestures=gestures, **params)
    info = sim.run(seconds, fps, [sink], progress=progress, title=name)
    _note_unfinished(sim, name)
    return info


def unfinished(sim: Simulation, name: str) -> str | None:
    """What is left of motion ``name`` where the clip ended before it did (still in its lead-in, or in a stage
    that ends: not the last one held, as the brake's rest, nor a cycle, as the glide's), else None."""
    lib, st = sim.library, sim.state
    m = lib.id(name)
    if name == "cruise" or int(st.motion[0]) != m:
        return None  # never ends, or done (a turn goes back to cruising)
    stage, n = int(st.stage[0]), len(lib.stage_names(m))
    if stage < lib.first_stage[m]:
        return f"at {st.time:g} s the {name} has not begun (the fish still cruises in its lead-in)"
    if lib.end_kind[m, stage] == END["never"]:
        return None
    on = int(lib.next_stage[m, stage])  # the stages it goes through from here: back to this one is a cycle
    for _ in range(n):
        if on < 0 or on == stage or lib.end_kind[m, on] == END["never"]:
            break
        on = int(lib.next_stage[m, on])
    if on == stage:
        return None
    return f"at {st.time:g} s the {name} is still in its stage {lib.stage_names(m)[stage]!r}"


def _note_unfinished(sim: Simulation, name: str) -> None:
    left = unfinished(sim, name)
    if left:
        warnings.warn(f"{left}: a longer run shows its end", FishmotionNote, stacklevel=3)
