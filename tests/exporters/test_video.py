"""Video and sheet outputs read back by real readers: PyAV decodes the MP4, Pillow opens the GIF and PNG."""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("moderngl")
av = pytest.importorskip("av")
from PIL import Image  # noqa: E402

from fishmotion import FishmotionError  # noqa: E402
from fishmotion.api import motion_setup  # noqa: E402
from fishmotion.exporters import exporter_for  # noqa: E402

sys.path.insert(0, str(Path(__file__).parents[1] / "render"))
from render_scenes import school_recording, small_tank  # noqa: E402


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


def test_png_sheet_of_a_tank_run(tmp_path):
    out = tmp_path / "tank.png"
    sink = exporter_for(out, size=(480, 180))
    rec = school_recording(small_tank())
    sink.open(rec.info)
    for frame in rec.frames:
        sink.write(frame)
    sink.close()
    im = Image.open(out)
    assert im.size == (480, 180)
    px = np.asarray(im.convert("RGB")).astype(int)
    panels = [px[r * 90:(r + 1) * 90, c * 160:(c + 1) * 160] for r in range(2) for c in range(3)]
    assert np.abs(panels[0] - panels[5]).mean() > 1  # the top view differs from the front views


def test_interrupted_render_leaves_no_file(tmp_path):
    out = tmp_path / "broken.mp4"
    sim = motion_setup("cruise")

    class Boom:
        def open(self, info): pass
        def write(self, frame):
            if frame.index == 3:
                raise KeyboardInterrupt
        def close(self): pass
        def abort(self): pass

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
    out.unlink()

    sim = motion_setup("cruise")

    class Boom:
        def open(self, info): pass
        def write(self, frame):
            if frame.index == 3:
                raise KeyboardInterrupt
        def close(self): pass
        def abort(self): pass

    with pytest.raises(KeyboardInterrupt):
        sim.run(1.0, 10.0, [exporter_for(out, size=(160, 90), background=True), Boom()])
    assert list(tmp_path.iterdir()) == []
