"""Video and sheet outputs read back by real readers: PyAV decodes the MP4, Pillow opens the GIF and PNG.

The background writer's child is also killed in the ways CI and users kill things (SIGTERM to the process group,
``kill -9`` of the parent, SIGKILL of the child): no temporary file and no process may outlive the run."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("moderngl")
av = pytest.importorskip("av")
from PIL import Image  # noqa: E402

from fishmotion import FishmotionError, Recording  # noqa: E402
from fishmotion.api import motion_setup  # noqa: E402
from fishmotion.exporters import exporter_for  # noqa: E402

sys.path.insert(0, str(Path(__file__).parents[1] / "render"))
from render_scenes import school_recording, small_tank  # noqa: E402

SRC = str(Path(__file__).parents[2] / "src")


class Boom:
    """A sink that interrupts the run (as Ctrl-C would) at frame 3."""

    def open(self, info): pass
    def write(self, frame):
        if frame.index == 3:
            raise KeyboardInterrupt
    def close(self): pass
    def abort(self): pass


def run_motion(out, seconds=1.0, sim_fps=10.0, name="c-turn", **options):
    sim = motion_setup(name)
    sink = exporter_for(out, **options)
    info = sim.run(seconds, sim_fps, [sink])
    return info, sink


def test_mp4_decodes_to_every_frame_at_the_asked_size(tmp_path):
    out = tmp_path / "turn.mp4"
    info, _ = run_motion(out, size=(320, 180))
    with av.open(str(out)) as c:
        stream = c.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
        assert stream.codec_context.name == "h264"
        assert stream.average_rate == 10
    assert len(frames) == info.n_frames == 11
    assert frames[0].shape == (180, 320, 3)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 0.5  # the fish moved (and the camera)
    assert list(tmp_path.iterdir()) == [out]  # no temporary left behind


def test_mp4_at_a_lower_fps_drops_frames_evenly(tmp_path):
    out = tmp_path / "half.mp4"
    info, sink = run_motion(out, seconds=2.0, sim_fps=20.0, size=(160, 90), fps=10)
    with av.open(str(out)) as c:
        n = sum(1 for _ in c.decode(video=0))
        assert c.streams.video[0].average_rate == 10
    assert info.n_frames == 41 and n == 21


def test_gif_reads_back_with_its_frames(tmp_path):
    out = tmp_path / "glide.gif"
    info, _ = run_motion(out, name="glide", size=(160, 90))
    im = Image.open(out)
    assert im.format == "GIF" and im.size == (160, 90)
    assert im.n_frames == info.n_frames
    assert im.info["duration"] == pytest.approx(100, abs=10)
    first = np.asarray(im.convert("RGB")).astype(int)
    im.seek(im.n_frames - 1)
    assert np.abs(np.asarray(im.convert("RGB")).astype(int) - first).mean() > 0.2


def test_png_sheet_of_a_motion(tmp_path):
    out = tmp_path / "turn.png"
    run_motion(out, seconds=1.5, size=(480, 270))
    im = Image.open(out)
    assert im.format == "PNG" and im.size == (480, 270)
    px = np.asarray(im.convert("RGB")).astype(int)
    assert px.std() > 5  # a picture, not a flat fill


@pytest.mark.parametrize("size", [(480, 180), (1000, 500), (101, 51), (16, 16)])
def test_png_sheet_of_a_tank_run(tmp_path, size):
    """At the size asked (the panels even in size, centred: 1000x500 came out 996x500, 16x16 as 12x16)."""
    out = tmp_path / "tank.png"
    sink = exporter_for(out, size=size)
    rec = school_recording(small_tank())
    sink.open(rec.info)
    for frame in rec.frames:
        sink.write(frame)
    sink.close()
    im = Image.open(out)
    assert im.size == size
    if size != (480, 180):
        return
    px = np.asarray(im.convert("RGB")).astype(int)
    panels = [px[r * 90:(r + 1) * 90, c * 160:(c + 1) * 160] for r in range(2) for c in range(3)]
    assert np.abs(panels[0] - panels[5]).mean() > 1  # the top view differs from the front views


def test_interrupted_render_leaves_no_file(tmp_path):
    out = tmp_path / "broken.mp4"
    sim = motion_setup("cruise")
    with pytest.raises(KeyboardInterrupt):
        sim.run(1.0, 10.0, [exporter_for(out, size=(160, 90)), Boom()])
    assert list(tmp_path.iterdir()) == []


def test_odd_size_for_mp4_is_one_clear_error(tmp_path):
    with pytest.raises(FishmotionError, match="even width and height"):
        exporter_for(tmp_path / "odd.mp4", size=(321, 180))
    with pytest.raises(FishmotionError, match="out of range"):
        exporter_for(tmp_path / "tiny.gif", size=(4, 4))
    assert list(tmp_path.iterdir()) == []


def test_background_mp4_matches_and_an_interrupt_leaves_nothing(tmp_path):
    out = tmp_path / "bg.mp4"
    info, sink = run_motion(out, size=(160, 90), background=True)
    with av.open(str(out)) as c:
        frames = list(c.decode(video=0))
    assert len(frames) == info.n_frames and (frames[0].width, frames[0].height) == (160, 90)
    assert sink.timings["render"] > 0 and sink.timings["encode"] > 0  # reported back by the child
    assert sink.timings["cpu"] > 0  # and the child's CPU seconds
    assert sink.frames_written == info.n_frames == 11
    out.unlink()

    sim = motion_setup("cruise")
    with pytest.raises(KeyboardInterrupt):
        sim.run(1.0, 10.0, [exporter_for(out, size=(160, 90), background=True), Boom()])
    assert list(tmp_path.iterdir()) == []


def gif_delays(path):
    """Each frame's delay in ms, as Pillow reads them back."""
    im = Image.open(path)
    delays = []
    for i in range(im.n_frames):
        im.seek(i)
        delays.append(im.info["duration"])
    return delays


def test_gif_delays_add_up_to_the_clip_at_30_fps(tmp_path):
    out = tmp_path / "thirty.gif"
    info, _ = run_motion(out, name="glide", sim_fps=30.0, size=(48, 27))
    delays = gif_delays(out)
    assert len(delays) == info.n_frames == 31
    assert set(delays) == {30, 40}  # 33.3 ms in whole centiseconds
    assert sum(delays) == pytest.approx(1000 * info.n_frames / 30, abs=10)  # plain rounding gave 31 × 30 = 930


def test_gif_above_50_fps_keeps_every_other_frame(tmp_path):
    out = tmp_path / "sixty.gif"
    info, _ = run_motion(out, name="glide", sim_fps=60.0, size=(48, 27))
    delays = gif_delays(out)
    assert info.n_frames == 61 and len(delays) == 31  # 60 fps shown at 30
    assert min(delays) >= 20  # browsers play shorter delays at 100 ms
    assert sum(delays) == pytest.approx(1000 * 31 / 30, abs=10)


def live_processes(pgid):
    """Pids of the processes, zombies aside, in process group ``pgid``."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        if fields[0] != "Z" and int(fields[2]) == pgid:
            pids.append(int(stat.parent.name))
    return pids


def alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_for(condition, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def child_env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [SRC, os.environ.get("PYTHONPATH")])),
                PYTHONUNBUFFERED="1")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from /proc")
def test_sigterm_to_the_process_group_leaves_no_file_and_no_process(tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    cmd = [sys.executable, "-m", "fishmotion.cli", "demo", "--seconds", "60", "--fish", "10", "--size", "160x90",
           "--out", str(folder / "X.mp4")]
    with open(tmp_path / "log", "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=log, start_new_session=True, env=child_env())
    try:
        assert wait_for(lambda: list(folder.glob("*.part.mp4")), 180), (tmp_path / "log").read_text()[-2000:]
        time.sleep(1.5)  # the first frames reach the child
        assert proc.poll() is None and len(live_processes(proc.pid)) >= 2  # the demo and its render child
        os.killpg(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=60) == 130, (tmp_path / "log").read_text()[-2000:]
        assert wait_for(lambda: not live_processes(proc.pid), 10), live_processes(proc.pid)
        assert list(folder.iterdir()) == []
    finally:
        if live_processes(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)


KILLED_PARENT = """
import dataclasses, sys
from fishmotion.exporters import exporter_for
from fishmotion.recording import RecordingInfo
from fishmotion.tank import load_scenario, tank_simulation

if __name__ == "__main__":
    sim = tank_simulation(load_scenario("paper-fig13", fish=100))
    frame = sim.frame(0)  # 80 kB pickled: more than a pipe holds, so the kill lands mid-frame
    n = 100_000
    info = RecordingInfo(sim.table, sim.library, sim.state.species.copy(), 30.0, 1 / 30, n, sim.scene, "")
    video = exporter_for(sys.argv[1], size=(160, 90), background=True)
    video.open(info)
    for i in range(n):  # far faster than the child renders: the queue stays full, a frame always half sent
        video.write(dataclasses.replace(frame, index=i, time=i / 30))
        if i == 20:
            print(video.worker.pid, flush=True)
"""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from /proc")
def test_child_of_a_killed_parent_exits_and_leaves_no_file(tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    script = tmp_path / "killed_parent.py"
    script.write_text(textwrap.dedent(KILLED_PARENT))
    proc = subprocess.Popen([sys.executable, str(script), str(folder / "X.mp4")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, env=child_env())
    child = None
    try:
        line = proc.stdout.readline()
        assert line.strip().isdigit(), proc.stderr.read()[-2000:] if proc.poll() is not None else line
        child = int(line)
        assert alive(child) and list(folder.glob("*.part.mp4"))
        time.sleep(1.0)
        proc.kill()
        proc.wait(timeout=10)
        assert wait_for(lambda: not alive(child), 8), "the render child outlived its killed parent"
        assert list(folder.iterdir()) == []
    finally:
        if child is not None and alive(child):
            os.kill(child, signal.SIGKILL)
        proc.stdout.close()
        proc.stderr.close()


def test_a_child_killed_outright_has_its_file_removed_by_the_parent(tmp_path):
    out = tmp_path / "bg.mp4"
    video = exporter_for(out, size=(160, 90), background=True)
    seen = []

    class KillChild:
        def open(self, info): pass
        def write(self, frame):
            if frame.index == 3:
                seen.extend(p.name for p in tmp_path.iterdir())
                os.kill(video.worker.pid, signal.SIGKILL)  # no clean-up of its own possible
                video.worker.join(timeout=10)
        def close(self): pass
        def abort(self): pass

    with pytest.raises(FishmotionError, match="video worker process died"):
        motion_setup("cruise").run(2.0, 10.0, [video, KillChild()])
    assert len(seen) == 1 and seen[0].endswith(".part.mp4")  # the child's file existed
    assert list(tmp_path.iterdir()) == []


def test_mp4_is_bt709_and_decodes_to_the_rendered_picture(tmp_path):
    """The planes the GPU converted reach the file as they were: tagged BT.709 limited range, and decoded back
    (with those tags) close to the renderer's own RGB picture."""
    from fishmotion.render import Renderer

    rec = school_recording(small_tank())
    out = tmp_path / "school.mp4"
    sink = exporter_for(out, size=(320, 180))
    sink.open(rec.info)
    for frame in rec.frames:
        sink.write(frame)
    sink.close()
    r = Renderer(rec.info, 320, 180)
    try:
        rgb = r.render(rec.frames[-1]).astype(float)
        y = r.yuv420()[:180].astype(float)
    finally:
        r.release()
    with av.open(str(out)) as c:
        cc = c.streams.video[0].codec_context
        assert (cc.colorspace, cc.color_primaries, cc.color_trc, cc.color_range) == (1, 1, 1, 1)
        last = list(c.decode(video=0))[-1]
    decoded_y = last.to_ndarray()[:180].astype(float)
    decoded = last.reformat(format="rgb24", src_colorspace="itu709", src_color_range="MPEG").to_ndarray()

    def psnr(a, b):
        return 10 * np.log10(255**2 / np.mean((a - b) ** 2))

    assert psnr(decoded_y, y) > 40  # crf 20
    assert psnr(decoded.astype(float), rgb) > 33  # and chroma at half resolution


def test_a_background_writer_that_fails_ends_the_run_with_one_line_naming_the_file(tmp_path):
    """The demo's video is written by a child process: when it fails (here its disk is full: every process
    started with this sitecustomize makes GIF encoding raise ENOSPC), the parent stops feeding it and fails with
    one line naming the file, exit 2, nothing left (it blocked for ever on the full frame queue before)."""
    patch = tmp_path / "patch"
    patch.mkdir()
    (patch / "sitecustomize.py").write_text(
        "import errno\n"
        "import fishmotion.exporters.video as video\n"
        "def full(self, image):\n"
        "    raise OSError(errno.ENOSPC, 'No space left on device')\n"
        "video.GifWriter._encode = full\n")
    out = tmp_path / "out" / "demo.gif"
    out.parent.mkdir()
    env = child_env()
    env["PYTHONPATH"] = os.pathsep.join([str(patch), env["PYTHONPATH"]])  # before any other sitecustomize
    run = subprocess.run([sys.executable, "-m", "fishmotion.cli", "demo", "--seconds", "3", "--fish", "5",
                          "--size", "160x90", "--out", str(out)], env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2, run.stderr
    # (the last line: a GL driver may print warnings of its own before it)
    assert run.stderr.splitlines()[-1] == f"fishmotion: error: cannot write {str(out)!r}: No space left on device"
    # the queues to the child are let go before exit: let go during it, their semaphores made the resource
    # tracker warn of a leak after that line (seen in 1 run of 6 to 16 before)
    assert "resource_tracker" not in run.stderr
    assert list(out.parent.iterdir()) == []


def test_a_full_disk_under_the_mp4_encoder_or_the_still_names_that_file(tmp_path, monkeypatch):
    """The encoder thread's OSError, and one while saving the still, name the file asked for (not errno and the
    temporary file's name, nor the video for the still's disk)."""
    import errno

    import av

    out, still = tmp_path / "turn.mp4", tmp_path / "still.png"

    class FullContainer:
        def __init__(self, real):
            self.real = real

        def mux(self, packet):
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / ".turn.mp4.x.part.mp4"))

        def __getattr__(self, name):
            return getattr(self.real, name)

    real_open = av.open
    monkeypatch.setattr(av, "open", lambda *a, **k: FullContainer(real_open(*a, **k)))
    with pytest.raises(FishmotionError, match=rf"^cannot write {str(out)!r}: No space left on device$"):
        run_motion(out, size=(160, 90))
    monkeypatch.setattr(av, "open", real_open)
    assert list(tmp_path.iterdir()) == []

    def full(self, fp, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Image.Image, "save", full)
    with pytest.raises(FishmotionError, match=rf"^cannot write {str(still)!r}: No space left on device$"):
        run_motion(out, size=(160, 90), still=str(still))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("background", [True, False], ids=["background", "in-process"])
def test_an_abort_with_frames_still_queued_leaves_nothing(tmp_path, background):
    """Frames sent and not yet drawn or encoded when the run stops (taken back from the child's queue, or skipped
    by the encoder): the worker gone, no file left."""
    rec = Recording()
    motion_setup("cruise").run(1.0, 10.0, [rec])
    out = tmp_path / "q.mp4"
    video = exporter_for(out, size=(160, 90), background=background)
    video.open(rec.info)
    for frame in rec.frames:
        video.write(frame)
    video.abort()
    assert video.worker is None and list(tmp_path.iterdir()) == []


def test_a_still_past_the_last_frame_kept_is_the_last_frame_kept(tmp_path):
    """A video that keeps one frame in 2.5 (4 fps of a 10 fps run) and a still asked for past the run's end: the
    still is the last frame the video kept, not never drawn (an empty still, then a false error)."""
    out, still = tmp_path / "s.mp4", tmp_path / "s.png"
    motion_setup("glide").run(0.9, 10, [exporter_for(out, size=(160, 90), fps=4, still=still, still_at=100)])
    assert Image.open(still).size == (160, 90)
    with av.open(str(out)) as c:
        assert len(list(c.decode(video=0))) == 4  # frames 0, 3, 5, 8 of 0–9
