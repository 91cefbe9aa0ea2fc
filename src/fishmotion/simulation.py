"""A step is a short recipe of stages: (sense → decide, for a tank) → play → propel; pose only for frames.

`Simulation` owns the state and steps it with a dt that divides the frame interval, so frames fall on steps.
"""

from __future__ import annotations

import math
import numbers
import time
import warnings
from collections import defaultdict
from collections.abc import Callable, Iterable

import numpy as np

from .errors import FishmotionError, FishmotionNote, option
from .motions import MotionLibrary
from .play import current_gesture, play
from .propel import propel
from .recording import Frame, RecordingInfo
from .skeleton import pose_points, segment_yaw
from .species import SpeciesTable
from .state import FishState, pitch

MAX_DT = 1.0 / 200.0  # s; the trout's tail beat (0.25 s) takes 50 steps, a C-turn's bend several


MAX_SECONDS = 24 * 3600.0
MAX_FPS = 1000.0
MIN_FPS = 0.1


def is_number(value) -> bool:
    """A real number, NumPy's too (np.float32, np.int64), but not a bool (True is not a length of time)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_whole(value) -> bool:
    """A whole number, NumPy's too (np.int64 from rng.integers), but not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def run_problem(seconds: float, fps: float) -> tuple[str, str] | None:
    """(which, what is wrong) where seconds or fps is not a positive finite number in range, else None: shared by
    the command line's options (`check_run`) and a scenario file's [run] entries."""
    if not (is_number(seconds) and math.isfinite(seconds) and seconds > 0):
        return "seconds", "must be a positive finite number"
    if not (is_number(fps) and MIN_FPS <= fps <= MAX_FPS):  # (nan compares False)
        return "fps", f"must be between {MIN_FPS:g} and {MAX_FPS:g}"
    if seconds > MAX_SECONDS:
        return "seconds", f"must be at most {MAX_SECONDS:g} (a day)"
    return None


def check_run(seconds: float, fps: float, seed: int = 0) -> None:
    """FishmotionError unless seconds and fps are positive finite numbers in range and seed is ≥ 0."""
    problem = run_problem(seconds, fps)
    if problem is not None:
        name, what = problem
        raise FishmotionError(f"{option(name)} {what}, got {seconds if name == 'seconds' else fps!r}")
    if not (is_whole(seed) and seed >= 0):
        raise FishmotionError(f"{option('seed')} must be a whole number ≥ 0, got {seed!r}")


def step_size(fps: float, max_dt: float = MAX_DT) -> tuple[float, int]:
    """(dt, steps per frame): the largest dt ≤ max_dt that divides 1/fps."""
    steps = max(1, math.ceil(1.0 / (fps * max_dt) - 1e-9))
    return 1.0 / (fps * steps), steps


def frame_count(seconds: float, fps: float) -> int:
    """Frames a run of ``seconds`` at ``fps`` records: t = 0, 1/fps, … to the first frame at or after ``seconds``
    (a whole number of frame intervals, at least one: a run is never shorter than asked)."""
    # 1e-6 of an interval: 10 s × 30 fps may compute as 300.00000000000006
    return max(1, math.ceil(seconds * fps - 1e-6)) + 1


def length_note(seconds: float, fps: float) -> str | None:
    """A line for the user where a run of ``seconds`` at ``fps`` simulates longer than asked (not a whole number of
    frame intervals, by `frame_count`'s tolerance), else None."""
    intervals = frame_count(seconds, fps) - 1
    if intervals - seconds * fps <= 1e-6:
        return None
    return (f"{seconds:.10g} s is not a whole number of frames at {fps:g} fps; simulating {intervals / fps:.10g} s "
            f"({intervals} frame interval{'s' if intervals != 1 else ''})")


class Simulation:
    """Fish in motion. ``behaviour(sim, dt)``, if given, is called before each step to sense and decide (the tank's
    `decide.Brain`); ``after_step(sim, dt)`` after it (the tank's `guarantees.Guard`)."""

    def __init__(
        self,
        table: SpeciesTable,
        library: MotionLibrary,
        state: FishState,
        behaviour: Callable[[Simulation, float], None] | None = None,
        scene=None,
        after_step: Callable[[Simulation, float], None] | None = None,
    ):
        if state.n and not (0 <= state.species.min() and state.species.max() < len(table.species)):
            raise FishmotionError(f"FishState.species must index the species table's {len(table.species)} "
                                  f"species (0 to {len(table.species) - 1}), got {state.species.min()} to "
                                  f"{state.species.max()}")
        self.table = table
        self.library = library
        self.state = state
        self.behaviour = behaviour
        self.scene = scene
        self.after_step = after_step
        self.cruise_id = library.id("cruise")
        self.timings = defaultdict(float)  # seconds spent per stage of the recipe, for cost profiles
        self.steps = 0
        # the pose (N, 17, 3) of the state after the last step, where after_step made one (the tank's guard poses
        # every fish): `run`'s frame copies it rather than posing again
        self.posed = None

    def step(self, dt: float) -> None:
        """One step of the recipe: behaviour (sense, decide) → play → propel → after_step (checks). dt in s, at
        most MAX_DT (`step_size` gives the largest that divides a frame)."""
        if not 0.0 < dt <= MAX_DT * (1.0 + 1e-9):  # (nan too) a longer step skips past a tail beat's stages
            raise FishmotionError(f"dt must be above 0 and at most {MAX_DT:g} s (step_size(fps) gives one), got {dt!r}")
        clock = time.perf_counter
        t0 = clock()
        self.posed = None
        if self.behaviour is not None:
            self.behaviour(self, dt)
        t1 = clock()
        controls = play(self.library, self.table, self.state, self.cruise_id)
        t2 = clock()
        propel(self.table, self.state, controls, dt)
        t3 = clock()
        if self.after_step is not None:
            self.after_step(self, dt)
        t4 = clock()
        for key, spent in (("behaviour", t1 - t0), ("play", t2 - t1), ("propel", t3 - t2), ("checks", t4 - t3)):
            self.timings[key] += spent
        self.steps += 1

    def frame(self, index: int = 0, points=None) -> Frame:
        """Pose every fish now. points (N, 17, 3) m, if given: the pose of the state now, made already (the frame
        keeps a copy: its maker may reuse the array)."""
        t0 = time.perf_counter()
        st = self.state
        gesture = current_gesture(self.library, st)  # once, for the points and the segment directions
        if points is not None:
            points = points.copy()
        else:
            points = pose_points(self.table, st.species, st.position, st.rotation, st.phase, st.intensity, gesture)
        frame = Frame(  # copies of the state's arrays: they change in place at the next step
            index=index,
            time=st.time,
            position=st.position.copy(),
            rotation=st.rotation.copy(),
            points=points,
            yaw=segment_yaw(self.table, st.species, st.phase, st.intensity, gesture),
            gesture=gesture,
            speed=st.speed.copy(),
            heading_deg=np.degrees(st.heading),
            pitch_deg=np.degrees(pitch(st.rotation)),
            motion=st.motion.copy(),
            stage=st.stage.copy(),
            intensity=st.intensity.copy(),
        )
        self.timings["pose"] += time.perf_counter() - t0
        return frame

    def run(self, seconds: float, fps: float, sinks: Iterable = (), progress=None, title: str = "") -> RecordingInfo:
        """Simulate ``seconds`` and send `frame_count(seconds, fps)` frames (t = 0, 1/fps, … ≥ seconds) to every sink.

        Sinks have ``open(info)``, ``write(frame)``, ``close()`` and ``abort()``; on any error every sink is
        aborted (no partial files). ``progress(done, total)`` is called after each frame. FishmotionError where
        seconds or fps is not a positive number in range (`check_run`).
        """
        check_run(seconds, fps)
        seconds, fps = float(seconds), float(fps)  # np.float32's 1/fps would set another dt
        note = length_note(seconds, fps)
        if note:
            warnings.warn(note, FishmotionNote, stacklevel=2)
        dt, per_frame = step_size(fps)
        n_frames = frame_count(seconds, fps)
        sinks = list(sinks)
        info = RecordingInfo(self.table, self.library, self.state.species.copy(), fps, dt, n_frames, self.scene, title)
        opened = []
        try:
            for sink in sinks:
                sink.open(info)
                opened.append(sink)
            start = self.state.time
            for k in range(n_frames):
                if k:
                    for _ in range(per_frame):
                        self.step(dt)
                    # each frame at its own time: 630 sums of 1/210 s make 2.9999999999999907 s, not 3
                    self.state.time = start + k / fps
                # the after-step pose, where there is one; none at k = 0: the state may have changed since that step
                frame = self.frame(k, self.posed if k else None)
                for sink in sinks:
                    t0 = time.perf_counter()
                    sink.write(frame)
                    self.timings[f"output:{type(sink).__name__}"] += time.perf_counter() - t0
                if progress is not None:
                    progress(k + 1, n_frames)
            for sink in sinks:
                sink.close()
        except BaseException:
            for sink in opened:
                try:
                    sink.abort()
                except BaseException:  # noqa: BLE001 - a second Ctrl-C during one's clean-up: the others still clean up
                    pass
            raise
        return info
