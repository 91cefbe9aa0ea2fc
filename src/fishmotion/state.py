"""The changing state of all fish: one structure of arrays, one row per fish (N = 1 is just a small N)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .errors import FishmotionError
from .species import N_JOINTS

ARC_SAMPLES = 65  # samples of a path's arc length (s at uniform Bezier t), for advancing by arc length


@dataclass(eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class FishState:
    """Shapes are per fish; units SI; frames as in `fishmotion.skeleton`.

    position (N, 3) m, the body frame's origin (the straight body's head tip: the posed head tip swings A(0) about
    it, Eq. 1); rotation (N, 3, 3) body frame (forward, up, right columns);
    speed (N,) m/s along X_b; phase (N,) rad, ω t of Eq. 1; intensity (N,) the square wave I(t) of Eq. 2 as
    applied; heading (N,) rad about +Y_w, left positive, unwrapped; motion, stage (N,) int ids into the
    motion library; stage_time (N,) s since the stage began; stage_phase (N,) rad, phase at stage entry;
    stage_path (N,) path fraction at stage entry; gesture_from (N, 17) rad, joint angles at stage entry;
    gesture_gain (N,) signed scale of the motion's key frames (side and angle); path (N, 4, 3) m, Bezier control
    points; path_arc (N, 65) m, arc length at uniform t; path_s (N,) m travelled along the path; path_lo (N,)
    int, the index of path_arc's sample below path_s at the last step (where the next step looks first);
    on_path (N,) bool; relaxing (N,) bool, a fish that left a held pose and lets its frozen wave die down before
    it beats again (`fishmotion.play.enter`); species (N,) int.
    """

    species: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    speed: np.ndarray
    phase: np.ndarray = None
    intensity: np.ndarray = None
    heading: np.ndarray = None
    motion: np.ndarray = None
    stage: np.ndarray = None
    stage_time: np.ndarray = None
    stage_phase: np.ndarray = None
    stage_path: np.ndarray = None
    gesture_from: np.ndarray = None
    gesture_gain: np.ndarray = None
    path: np.ndarray = None
    path_arc: np.ndarray = None
    path_s: np.ndarray = None
    path_lo: np.ndarray = None
    on_path: np.ndarray = None
    relaxing: np.ndarray = None
    time: float = field(default=0.0)

    def __post_init__(self):
        self.position = np.asarray(self.position, float)
        if self.position.ndim != 2 or self.position.shape[1] != 3:
            raise FishmotionError(f"FishState.position must have shape (N, 3), got {self.position.shape}")
        n = len(self.position)
        defaults = dict(
            phase=np.zeros(n),
            intensity=np.ones(n),
            motion=np.zeros(n, np.int64),
            stage=np.zeros(n, np.int64),
            stage_time=np.zeros(n),
            stage_phase=np.zeros(n),
            stage_path=np.zeros(n),
            gesture_from=np.zeros((n, N_JOINTS)),
            gesture_gain=np.ones(n),
            path=np.zeros((n, 4, 3)),
            path_arc=np.zeros((n, ARC_SAMPLES)),
            path_s=np.zeros(n),
            path_lo=np.zeros(n, np.int64),
            on_path=np.zeros(n, bool),
            relaxing=np.zeros(n, bool),
        )
        for key, value in defaults.items():
            if getattr(self, key) is None:
                setattr(self, key, value)
        self.species = np.asarray(self.species, np.int64)
        self.position = np.asarray(self.position, float)
        self.rotation = np.asarray(self.rotation, float)
        self.speed = np.asarray(self.speed, float)
        self.relaxing = np.asarray(self.relaxing, bool)  # read as a flag by the propel kernel
        self._check_shapes(n)
        if self.heading is None:
            self.heading = heading_pitch(self.rotation)[0]

    def _check_shapes(self, n: int) -> None:
        """FishmotionError where a field has not one row per fish (the kernels would read past its end); lists and
        tuples become arrays first, so their lengths are checked too."""
        trailing = {"position": (3,), "rotation": (3, 3), "gesture_from": (N_JOINTS,), "path": (4, 3),
                    "path_arc": (ARC_SAMPLES,)}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "time" or value is None:
                continue
            if not isinstance(value, np.ndarray):
                value = np.asarray(value)
                setattr(self, f.name, value)
            if value.shape != (n, *trailing.get(f.name, ())):
                raise FishmotionError(f"FishState.{f.name} must have shape {(n, *trailing.get(f.name, ()))} "
                                      f"({n} fish, as position has), got {value.shape}")

    @property
    def n(self) -> int:
        return len(self.position)

    @property
    def forward(self) -> np.ndarray:
        """(N, 3) coast direction X_b, world frame."""
        return self.rotation[:, :, 0]

    def copy(self) -> FishState:
        return FishState(**{f.name: np.copy(v) if isinstance(v := getattr(self, f.name), np.ndarray) else v
                            for f in fields(self)})

    def take(self, ids) -> FishState:
        """A copy of the fish ids (K,) alone (their time and programs as they are)."""
        pick = {f.name: getattr(self, f.name) for f in fields(self)}
        return FishState(**{k: v[ids] if isinstance(v, np.ndarray) else v for k, v in pick.items()})

    def put(self, ids, part: FishState) -> None:
        """Write the fish of part (a `take` of ids (K,)) back into their rows: the state they had then."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value[ids] = getattr(part, f.name)


def heading_rotation(heading, pitch=None):
    """Body frames (N, 3, 3) for headings (N,) rad about +Y_w from +X_w (left positive) and pitch (nose up), no roll."""
    heading = np.asarray(heading, float)
    pitch = np.zeros_like(heading) if pitch is None else np.asarray(pitch, float)
    forward = np.stack([np.cos(pitch) * np.cos(heading), np.sin(pitch), -np.cos(pitch) * np.sin(heading)], -1)
    return frame_from_forward(forward)


def frame_from_forward(forward):
    """Body frames (N, 3, 3) with X_b along ``forward`` (N, 3), no roll (right stays horizontal)."""
    f = forward / np.linalg.norm(forward, axis=-1, keepdims=True)
    right = np.cross(f, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right, axis=-1, keepdims=True)
    up = np.cross(right, f)
    return np.stack([f, up, right], axis=-1)


def heading_pitch(rotation):
    """Heading (left turn positive, wrapped to ±π) and pitch (nose up) in radians of body frames (N, 3, 3)."""
    f = rotation[:, :, 0]
    return np.arctan2(-f[:, 2], f[:, 0]), pitch(rotation)


def pitch(rotation):
    """(N,) pitch (nose up), radians, of body frames (N, 3, 3): `heading_pitch` without the heading's arctangent,
    which a frame does not need (it records the state's unwrapped heading)."""
    return np.arcsin(np.clip(rotation[:, 1, 0], -1.0, 1.0))
