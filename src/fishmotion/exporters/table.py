"""The kinematics table (DESIGN.md contract), one row per (frame, fish, point), to CSV or Parquet.

Columns: time_s, fish, point, x_m, y_m, z_m, motion, stage, speed_mps, heading_deg, pitch_deg, wave_intensity.
Point 0 is the tip of the head, points 1–15 the centerline joints, point 16 the tip of the tail. Frames stream:
Parquet gets one row group per frame, so memory stays flat however many fish or frames.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ..recording import Frame, RecordingInfo
from ..species import N_POINTS
from . import AtomicFile

COLUMNS = (
    "time_s", "fish", "point", "x_m", "y_m", "z_m", "motion", "stage",
    "speed_mps", "heading_deg", "pitch_deg", "wave_intensity",
)
SCHEMA = pa.schema([
    ("time_s", pa.float64()), ("fish", pa.int32()), ("point", pa.int8()),
    ("x_m", pa.float64()), ("y_m", pa.float64()), ("z_m", pa.float64()),
    ("motion", pa.string()), ("stage", pa.string()),
    ("speed_mps", pa.float64()), ("heading_deg", pa.float64()), ("pitch_deg", pa.float64()),
    ("wave_intensity", pa.float64()),
])


class _TableWriter:
    def __init__(self, path: Path):
        self.file = AtomicFile(path)
        self.writer = None

    def open(self, info: RecordingInfo) -> None:
        lib = info.library
        self.motion_names = np.array(lib.names, dtype=object)
        # stage label per (motion, stage) pair, flattened; resolved once, indexed per frame
        width = int(lib.n_stages.max())
        labels = np.full((len(lib.names), width), "", dtype=object)
        for m, motion in enumerate(lib.motions):
            labels[m, : len(motion.stages)] = [s.name for s in motion.stages]
        self.stage_names = labels
        n = info.n_fish
        self.fish = np.repeat(np.arange(n, dtype=np.int32), N_POINTS)
        self.point = np.tile(np.arange(N_POINTS, dtype=np.int8), n)

    def table(self, frame: Frame) -> pa.Table:
        def per_point(values):
            return np.repeat(values, N_POINTS)

        pts = frame.points.reshape(-1, 3)
        cols = {
            "time_s": np.full(len(pts), round(frame.time, 9)),
            "fish": self.fish,
            "point": self.point,
            "x_m": pts[:, 0], "y_m": pts[:, 1], "z_m": pts[:, 2],
            "motion": per_point(self.motion_names[frame.motion]),
            "stage": per_point(self.stage_names[frame.motion, frame.stage]),
            "speed_mps": per_point(frame.speed),
            "heading_deg": per_point(frame.heading_deg),
            "pitch_deg": per_point(frame.pitch_deg),
            "wave_intensity": per_point(frame.intensity),
        }
        return pa.table(cols, schema=SCHEMA)

    def abort(self) -> None:
        if self.writer is not None:
            self.writer.close()
        self.file.discard()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
        self.file.commit()


class CsvWriter(_TableWriter):
    """CSV with a header row; meant for small runs (Parquet is the format for big tanks)."""

    def write(self, frame: Frame) -> None:
        table = self.table(frame)
        if self.writer is None:
            self.writer = pacsv.CSVWriter(str(self.file.tmp), SCHEMA)
        self.writer.write_table(table)


class ParquetWriter(_TableWriter):
    """Parquet, one row group per frame, zstd-compressed, dictionary-encoded names."""

    def write(self, frame: Frame) -> None:
        table = self.table(frame)
        if self.writer is None:
            self.writer = pq.ParquetWriter(str(self.file.tmp), SCHEMA, compression="zstd")
        self.writer.write_table(table)
