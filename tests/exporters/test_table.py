"""The kinematics table's writers: one row group a frame however many fish, names by fish, frames written on the
writer's thread from the writer's own copy, and a failed write that leaves no file."""

import types

import numpy as np
import pyarrow.parquet as pq
import pytest

from fishmotion.cli import main
from fishmotion.exporters.table import CsvWriter, ParquetWriter
from fishmotion.motions import default_library
from fishmotion.recording import Frame


def _frames(n, count, seed=3):
    lib = default_library()
    rng = np.random.default_rng(seed)
    motion = rng.integers(0, len(lib.names), n)
    stage = rng.integers(0, 10**6, n) % lib.n_stages[motion]
    return lib, [Frame(i, 0.1 * i, rng.random((n, 3)), np.zeros((n, 3, 3)), rng.random((n, 17, 3)),
                       np.zeros((n, 16)), np.zeros((n, 17)), rng.random(n), rng.random(n), rng.random(n),
                       motion.copy(), stage.copy(), rng.random(n)) for i in range(count)]


def _write(writer, lib, frames):
    writer.open(types.SimpleNamespace(library=lib, n_fish=len(frames[0].speed)))
    for frame in frames:
        writer.write(frame)
    writer.close()


def test_a_frame_of_many_fish_is_one_row_group_with_each_fish_named(tmp_path):
    """A frame of 70k fish (1.19M rows, past Arrow's 1M-row default group) is one row group, and every row carries
    its own fish's motion and stage names (taken by index from the library's names)."""
    n = 70_000
    lib, frames = _frames(n, 2)
    motion, stage = frames[0].motion, frames[0].stage
    out = tmp_path / "many.parquet"
    _write(ParquetWriter(out), lib, frames)
    assert pq.ParquetFile(out).num_row_groups == 2
    table = pq.read_table(out)
    rows = np.random.default_rng(4).integers(0, 17 * n, 2000)  # of the first frame
    fish = table.column("fish").to_numpy()[rows]
    assert (fish == rows // 17).all()
    assert table.column("motion").take(rows).to_pylist() == [lib.names[m] for m in motion[fish]]
    assert table.column("stage").take(rows).to_pylist() == [lib.motions[m].stages[s].name
                                                            for m, s in zip(motion[fish], stage[fish], strict=True)]
    np.testing.assert_array_equal(table.column("x_m").to_numpy()[:17 * n], frames[0].points[..., 0].ravel())



@pytest.mark.parametrize("kind", [ParquetWriter, CsvWriter])
def test_a_frame_changed_after_it_was_written_is_written_as_it_was(tmp_path, kind):
    """The simulation reuses its arrays once a sink's write returns; the table is written later, on the writer's
    thread, from arrays of its own."""
    import pyarrow.csv as pacsv

    lib, frames = _frames(50, 3)
    expected = [f.points.copy() for f in frames]
    out = tmp_path / f"t.{'parquet' if kind is ParquetWriter else 'csv'}"
    writer = kind(out)
    writer.open(types.SimpleNamespace(library=lib, n_fish=50))
    for frame in frames:
        writer.write(frame)
        frame.points[:] = -1.0  # what the next step's pose does to the array
        frame.speed[:] = -1.0
    writer.close()
    table = pq.read_table(out) if kind is ParquetWriter else pacsv.read_csv(out)
    x = table.column("x_m").to_numpy().reshape(3, 50, 17)
    np.testing.assert_array_equal(x, np.stack(expected)[..., 0])
    assert (table.column("speed_mps").to_numpy() >= 0).all()


@pytest.mark.filterwarnings("error::pytest.PytestUnraisableExceptionWarning")
@pytest.mark.parametrize("where", ["write_table", "close"])
def test_a_full_disk_fails_the_run_with_one_line_and_leaves_no_file(tmp_path, monkeypatch, capsys, where):
    """The disk fills as a frame is written (on the writer's thread) or as the file is finished (Parquet's footer,
    and again at abort's close): the run ends with the error, one line, nothing is left, and Arrow's writer does
    not try again (and print) when it is collected."""
    import gc

    import pyarrow.parquet

    def full(self, *args, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pyarrow.parquet.ParquetWriter, where, full)
    out = tmp_path / "c.parquet"
    status = main(["motion", "cruise", "--out", str(out), "--seconds", "1", "--fps", "10"])
    gc.collect()
    err = capsys.readouterr().err.strip().splitlines()
    assert status != 0
    assert len(err) == 1 and "No space left on device" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_of_the_last_frame_fails_the_run(tmp_path, monkeypatch, capsys):
    """The last frame's write ends after the run's last step: its error comes out at close, and no file is left."""
    import pyarrow.parquet

    real, calls = pyarrow.parquet.ParquetWriter.write_table, []

    def last_fails(self, *args, **kw):
        calls.append(1)
        if len(calls) == 11:  # 1 s at 10 fps: frames 0 … 10
            raise OSError(28, "No space left on device")
        return real(self, *args, **kw)

    monkeypatch.setattr(pyarrow.parquet.ParquetWriter, "write_table", last_fails)
    status = main(["motion", "cruise", "--out", str(tmp_path / "c.parquet"), "--seconds", "1", "--fps", "10"])
    assert len(calls) == 11
    assert status != 0 and "No space left on device" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_during_a_write_and_again_during_the_clean_up_leaves_no_file(tmp_path, monkeypatch):
    """Ctrl-C while a frame is being written: abort waits for that write, then removes the file. A second Ctrl-C
    while it waits: the file is removed all the same (the write goes on into the removed file)."""
    import time

    import pyarrow.parquet

    real = pyarrow.parquet.ParquetWriter.write_table

    def slow(self, *args, **kw):
        time.sleep(0.3)
        return real(self, *args, **kw)

    monkeypatch.setattr(pyarrow.parquet.ParquetWriter, "write_table", slow)
    lib, frames = _frames(50, 1)
    info = types.SimpleNamespace(library=lib, n_fish=50)
    first = ParquetWriter(tmp_path / "t.parquet")
    first.open(info)
    first.write(frames[0])
    assert not first.pending.done()  # under way
    first.abort()
    assert first.pending.done() and list(tmp_path.iterdir()) == []

    second = ParquetWriter(tmp_path / "u.parquet")
    second.open(info)
    second.write(frames[0])
    wait = second.thread.shutdown

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    second.thread.shutdown = interrupted
    with pytest.raises(KeyboardInterrupt):
        second.abort()
    assert list(tmp_path.iterdir()) == []
    wait()  # the write under way ends, into the removed file
    assert list(tmp_path.iterdir()) == []


def test_a_sink_whose_clean_up_is_interrupted_does_not_keep_the_others_from_theirs(tmp_path):
    """The run fails; the first sink's abort is interrupted (a second Ctrl-C): the table after it still removes
    its file, and the run's own error comes out."""
    from fishmotion.api import motion_setup

    class Failing:
        def open(self, info):
            pass

        def write(self, frame):
            if frame.index == 3:
                raise RuntimeError("the run fails")

        def close(self):
            pass

        def abort(self):
            raise KeyboardInterrupt

    sim = motion_setup("cruise")
    with pytest.raises(RuntimeError, match="the run fails"):
        sim.run(1.0, 10.0, [Failing(), ParquetWriter(tmp_path / "t.parquet")])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_tank_table_that_cannot_fit_on_its_disk_is_refused_before_the_run(tmp_path, monkeypatch, capsys, suffix):
    """The table's least size (a lower bound, checked against a real run's file) against the disk's free space:
    more than is free, one line, exit 2, no file, before any step."""
    import shutil

    from fishmotion.exporters import exporter_for

    out = tmp_path / f"t{suffix}"
    assert main(["tank", "paper-fig13", "--fish", "20", "--seconds", "1", "--fps", "10", "--out", str(out)]) == 0
    least = exporter_for(tmp_path / f"u{suffix}").least_bytes(20, 11)
    assert 0.5 * out.stat().st_size < least <= out.stat().st_size  # a lower bound, and not a loose one
    capsys.readouterr()
    out.unlink()
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage._replace(free=least - 1))
    assert main(["tank", "paper-fig13", "--fish", "20", "--seconds", "1", "--fps", "10", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "MB free" in err[0] and "take at least" in err[0]
    assert list(tmp_path.iterdir()) == []
