"""Recordings: what a run produced, frame by frame. Outputs read these, never the simulator's internals.

A `Frame` holds every fish at one instant; `RecordingInfo` the fixed facts of the run. Frames stream to sinks as
they are made (see `fishmotion.exporters`); `Recording` is the sink that keeps them in memory, for the Python API,
tests and figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .errors import FishmotionError
from .motions import MotionLibrary
from .species import SpeciesTable


@dataclass(frozen=True, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class RecordingInfo:
    """Fixed facts of a run: who swims, in what, how often frames were taken."""

    table: SpeciesTable
    library: MotionLibrary
    species: np.ndarray  # (N,) int index into table.species
    fps: float
    dt: float  # simulation step, s
    n_frames: int  # frames the run will make
    scene: object = None  # the tank, for runs in one (None for a single motion)
    title: str = ""

    @property
    def n_fish(self) -> int:
        return len(self.species)

    def __repr__(self) -> str:  # the species table and motion library would print as pages of arrays
        title = f" {self.title!r}" if self.title else ""
        return (f"<RecordingInfo{title}: {self.n_fish} fish, {self.n_frames} frames at {self.fps:g} fps, "
                f"dt {self.dt:g} s>")


@dataclass(frozen=True, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class Frame:
    """All fish at one instant. Shapes per fish (N); SI units; world frame (Y up).

    index, time (s); position (N, 3) m, the body frame's origin (on the path: the head tip of the straight body,
    about which the head tip swings with Eq. 1); rotation (N, 3, 3), the body frame's forward, up and right
    columns; points (N, 17, 3) m, head tip, 15 centerline joints, tail tip; yaw (N, 16) rad, segment directions in
    the body frame (left positive); gesture (N, 17) rad, the gesture's joint angles (15 centerline, left and right
    fin); speed (N,) m/s; heading_deg, pitch_deg (N,) degrees (unwrapped, left turn positive; nose up positive);
    motion, stage (N,) ids (`Recording.motion_name`, `Recording.stage_name`); intensity (N,) the wave's I(t).
    """

    index: int
    time: float  # s
    position: np.ndarray  # (N, 3) body frame's origin, on the path (the head tip swings about it)
    rotation: np.ndarray  # (N, 3, 3) body frame: forward, up, right columns
    points: np.ndarray  # (N, 17, 3) head tip, 15 centerline joints, tail tip
    yaw: np.ndarray  # (N, 16) segment directions in the body frame, rad, left positive
    gesture: np.ndarray  # (N, 17) gesture joint angles, rad (15 centerline, left and right fin spread)
    speed: np.ndarray  # (N,) m/s
    heading_deg: np.ndarray  # (N,) unwrapped, left turn positive
    pitch_deg: np.ndarray  # (N,) nose up positive
    motion: np.ndarray  # (N,) int motion id
    stage: np.ndarray  # (N,) int stage id within the motion
    intensity: np.ndarray  # (N,) I(t)


# the kinematics table's names of Frame fields that it names otherwise (its motion and stage are names, not ids)
TABLE_COLUMN_FIELDS = {"time_s": "time", "speed_mps": "speed", "wave_intensity": "intensity"}


@dataclass(repr=False, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class Recording:
    """A sink that keeps every frame; arrays over frames come from `stack`; ``len`` is the number of frames."""

    info: RecordingInfo | None = None
    frames: list[Frame] = field(default_factory=list)

    def open(self, info: RecordingInfo) -> None:
        self.info = info
        self.frames = []  # a run again into the same recording: its frames, not both runs'

    def __len__(self) -> int:
        return len(self.frames)

    def __repr__(self) -> str:  # the frames' arrays would print as pages
        if self.info is None:
            return "<Recording: empty>"
        return f"<Recording: {len(self.frames)} frames of {self.info.n_fish} fish at {self.info.fps:g} fps>"

    def write(self, frame: Frame) -> None:
        self.frames.append(frame)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass

    def stack(self, name: str) -> np.ndarray:
        """One frame attribute (a field of `Frame`: "speed", "points" …, or the table's name for it: "speed_mps")
        over all frames: (n_frames, ...)."""
        name = TABLE_COLUMN_FIELDS.get(name, name)
        names = [f.name for f in fields(Frame)]
        if name not in names:
            raise FishmotionError(f"a frame has no {name!r}; it has {', '.join(names)}")
        if not self.frames:
            raise FishmotionError("the recording has no frames (run a simulation into it first)")
        return np.stack([getattr(f, name) for f in self.frames])

    @property
    def times(self) -> np.ndarray:
        return np.array([f.time for f in self.frames])

    def motion_name(self, motion_id: int) -> str:
        return self.info.library.names[motion_id]

    def stage_name(self, motion_id: int, stage_id: int) -> str:
        return self.info.library.stage_names(motion_id)[stage_id]
