"""Milliseconds per frame to write the kinematics table (one row per fish per midline point), Parquet and CSV.

    python benchmarks/table.py [--fish 1000 10000 100000] [--frames 4]

Frames of real poses (a tank of the given size, simulated a little) are written by `fishmotion.exporters.table`'s
writers, and by a plain writer in the same run as the baseline: names as Python strings repeated per row, Arrow's
default Parquet settings (a dictionary tried on every column), written on the caller's thread; the two take turns.
Columns: the median time of a `write` call (making the table, and for fishmotion's writer waiting for the previous
frame's write: frames come back to back here, where in a run the next frame's simulation overlaps it), the time
from the first write to the file closed, per frame, and MB a frame.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from fishmotion.exporters.table import SCHEMA, CsvWriter, ParquetWriter  # noqa: E402
from fishmotion.recording import Recording  # noqa: E402
from fishmotion.species import N_POINTS  # noqa: E402


class PlainWriter:
    """The baseline: the table made the obvious way and written at once."""

    def __init__(self, path, kind):
        self.path, self.kind, self.writer = str(path), kind, None

    def open(self, info):
        self.names = np.array(info.library.names, dtype=object)
        width = int(info.library.n_stages.max())
        self.stages = np.full((len(self.names), width), "", dtype=object)
        for m, motion in enumerate(info.library.motions):
            self.stages[m, :len(motion.stages)] = [s.name for s in motion.stages]
        self.fish = np.repeat(np.arange(info.n_fish, dtype=np.int32), N_POINTS)
        self.point = np.tile(np.arange(N_POINTS, dtype=np.int8), info.n_fish)
        self.species = np.repeat(np.array([s.name for s in info.table.species], object)[info.species], N_POINTS)

    def write(self, frame):
        pts = frame.points.reshape(-1, 3)
        rep = lambda v: np.repeat(v, N_POINTS)  # noqa: E731
        table = pa.table({
            "time_s": np.full(len(pts), frame.time), "fish": self.fish, "point": self.point,
            "x_m": pts[:, 0], "y_m": pts[:, 1], "z_m": pts[:, 2], "motion": rep(self.names[frame.motion]),
            "stage": rep(self.stages[frame.motion, frame.stage]), "speed_mps": rep(frame.speed),
            "heading_deg": rep(frame.heading_deg), "pitch_deg": rep(frame.pitch_deg),
            "wave_intensity": rep(frame.intensity), "species": self.species}, schema=SCHEMA)
        if self.writer is None:
            self.writer = (pq.ParquetWriter(self.path, SCHEMA, compression="zstd") if self.kind == "parquet"
                           else pacsv.CSVWriter(self.path, SCHEMA))
        self.writer.write_table(table)

    def close(self):
        self.writer.close()


def frames_of(n, count):
    from fishmotion.tank import load_scenario, tank_simulation

    scenario = "large-100k" if n > 10_000 else "large-10k"
    sim = tank_simulation(load_scenario(scenario, fish=n, seconds=1))
    rec = Recording()
    sim.run(0.1 * (count - 1), 10.0, [rec])
    return rec.info, rec.frames[:count]


def timed(writer, info, frames):
    writer.open(info)
    t0 = time.perf_counter()
    per_frame = []
    for frame in frames:
        t = time.perf_counter()
        writer.write(frame)
        per_frame.append(time.perf_counter() - t)
    writer.close()
    return 1e3 * float(np.median(per_frame)), 1e3 * (time.perf_counter() - t0) / len(frames)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fish", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    ap.add_argument("--frames", type=int, default=4)
    args = ap.parse_args()
    print(f"{'fish':>7} {'format':>8} {'writer':>10} {'ms a write call':>16} {'ms a frame, to closed':>22} "
          f"{'MB a frame':>11}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.fish:
            info, frames = frames_of(n, args.frames)
            for kind, ours in (("parquet", ParquetWriter), ("csv", CsvWriter)):
                for name in ("plain", "fishmotion", "plain", "fishmotion"):  # taking turns: the host is shared
                    path = Path(tmp) / f"t.{kind}"
                    writer = PlainWriter(path, kind) if name == "plain" else ours(path)
                    run_ms, end_ms = timed(writer, info, frames)
                    size = os.path.getsize(path) / len(frames) / 1e6
                    print(f"{n:>7} {kind:>8} {name:>10} {run_ms:>16.1f} {end_ms:>22.1f} {size:>11.1f}", flush=True)
                    path.unlink()


if __name__ == "__main__":
    main()
