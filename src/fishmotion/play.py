"""Play stage of a step: advance every fish's motion program and say what it asks of the body.

Vectorised over fish with fancy indexing into the compiled `MotionLibrary`; one stage change per fish per step.
Returns the controls the integrator needs (target wave intensity, drag, fin braking) and leaves gestures to
`current_gesture`, which the pose uses only at recorded frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .motions import END, MotionLibrary
from .species import N_CENTERLINE_JOINTS, SpeciesTable
from .state import FishState


@dataclass
class Controls:
    """What the motion programs ask of each fish this step: (N,) arrays."""

    intensity: np.ndarray  # target level of the square wave I(t)
    drag: np.ndarray  # b of Eq. 3, per body length
    fin_brake: np.ndarray  # L/s^2 of active pectoral braking (0 when off)
    on_path: np.ndarray  # bool: the head tip follows the motion's path


def path_fraction(state: FishState) -> np.ndarray:
    """(N,) fraction of its path each fish has travelled (0 where it has none)."""
    total = state.path_arc[:, -1]
    return np.where(total > 0, state.path_s / np.where(total > 0, total, 1.0), 0.0)


def current_gesture(lib: MotionLibrary, state: FishState) -> np.ndarray:
    """(N, 17) joint angles of the motions' gestures now, radians: linear from the pose at stage entry to the
    stage's key frame over the stage's blend, then held (Sec. III)."""
    m, s = state.motion, state.stage
    target = lib.gesture[m, s].copy()
    target[:, :N_CENTERLINE_JOINTS] *= state.gesture_gain[:, None]
    blend = lib.blend[m, s]
    elapsed = np.where(lib.on_path[m, s], path_fraction(state) - state.stage_path, state.stage_time)
    w = np.clip(np.divide(elapsed, blend, out=np.ones_like(blend), where=blend > 0), 0.0, 1.0)
    return state.gesture_from + (target - state.gesture_from) * w[:, None]


def stage_done(lib: MotionLibrary, table: SpeciesTable, state: FishState) -> np.ndarray:
    """(N,) bool: each fish's current stage has met its end condition."""
    kind = lib.end_kind[state.motion, state.stage]
    value = lib.end_value[state.motion, state.stage]
    cruise = table.cruise_speed_mps[state.species]
    done = np.zeros(state.n, bool)
    done |= (kind == END["seconds"]) & (state.stage_time >= value)
    done |= (kind == END["beats"]) & (state.phase - state.stage_phase >= 2 * np.pi * value)
    done |= (kind == END["speed_below"]) & (state.speed < value * cruise)
    done |= (kind == END["glide_threshold"]) & (state.speed < table.glide_threshold[state.species] * cruise)
    done |= (kind == END["at_rest"]) & (state.speed <= 0.0)
    done |= (kind == END["path"]) & (path_fraction(state) >= value)
    return done


def enter(lib: MotionLibrary, state: FishState, which: np.ndarray, motion, stage) -> None:
    """Start ``stage`` of ``motion`` for the fish selected by ``which`` (bool (N,)), blending from their pose now."""
    state.gesture_from[which] = current_gesture(lib, state)[which]
    state.motion[which] = motion
    state.stage[which] = stage
    state.stage_time[which] = 0.0
    state.stage_phase[which] = state.phase[which]
    state.stage_path[which] = path_fraction(state)[which]


def play(lib: MotionLibrary, table: SpeciesTable, state: FishState, cruise_id: int = 0) -> Controls:
    """Advance stage programs by one stage change where due; return the controls for this step."""
    done = stage_done(lib, table, state)
    if done.any():
        nxt = lib.next_stage[state.motion, state.stage]
        finished = done & (nxt < 0)
        state.on_path[finished] = False  # a finished motion cruises on in its new direction
        enter(lib, state, done, np.where(finished, cruise_id, state.motion)[done], np.where(finished, 0, nxt)[done])
    m, s = state.motion, state.stage
    target = lib.intensity[m, s]
    target = np.where(np.isnan(target), table.burst_intensity[state.species], target)
    brake = lib.brake[m, s]
    drag = np.where(brake, table.brake_drag[state.species], table.glide_drag[state.species])
    fin = np.where(lib.fin_brake[m, s], table.fin_brake[state.species], 0.0)
    return Controls(intensity=target, drag=drag, fin_brake=fin, on_path=lib.on_path[m, s] & state.on_path)
