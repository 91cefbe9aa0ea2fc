"""`fishmotion live` without a window: its size check, follow camera and simulation clock.

The window itself is tested under Xvfb in test_commands.py; here `LiveView` is built around stand-ins so the
camera and the clock can be driven frame by frame."""

from types import SimpleNamespace

import numpy as np
import pytest
from render_scenes import school_recording, small_tank

from fishmotion.cli import main
from fishmotion.render import live
from fishmotion.render.camera import camera_rig
from fishmotion.render.live import CAMERA_MODES, LiveView


@pytest.mark.parametrize("size", ["0x0", "20000x20000"])
def test_live_bad_size_is_one_line_before_any_window(size, capsys):
    assert main(["live", "--size", size, "--frames", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "out of range" in err[0] and "display" not in err[0]


def test_live_screenshot_that_is_not_a_png_is_one_line_before_any_window(tmp_path, capsys):
    assert main(["live", "--screenshot", str(tmp_path / "shot.jpg"), "--frames", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must end in .png" in err[0]
    assert list(tmp_path.iterdir()) == []


def bare_view(**attributes) -> LiveView:
    view = object.__new__(LiveView)  # no window, no renderer: only what the method under test reads
    view.__dict__.update(attributes)
    return view


def test_follow_camera_is_the_smoothed_rig_of_the_videos():
    rec = school_recording(small_tank(), seconds=1.5, fps=30.0)
    view = bare_view(sim=SimpleNamespace(scene=rec.info.scene), info=rec.info, follow=None,
                     renderer=SimpleNamespace(width=320, height=180), mode=CAMERA_MODES.index("follow"))
    rig = camera_rig("follow", rec.info, 320 / 180)
    targets = []
    for frame in rec.frames:
        cam, ref = view._camera(frame), rig(frame)
        np.testing.assert_allclose(cam.eye, ref.eye, atol=1e-12)
        np.testing.assert_allclose(cam.target, ref.target, atol=1e-12)
        targets.append(cam.target)
    head = np.array([frame.points[0, 8] for frame in rec.frames])
    shake = np.linalg.norm(np.diff(np.array(targets), 2, axis=0), axis=1).sum()
    assert shake < 0.5 * np.linalg.norm(np.diff(head, 2, axis=0), axis=1).sum()  # the tail beat is smoothed out


class CountingSim:
    def __init__(self):
        self.time = 0.0

    def step(self, dt):
        self.time += dt


@pytest.mark.parametrize("speed", [0.125, 0.5, 1.0, 4.0])
def test_clock_carries_leftover_time_so_slow_speeds_run_slow(speed, monkeypatch):
    clock = SimpleNamespace(now=0.0)
    monkeypatch.setattr(live.time, "perf_counter", lambda: clock.now)
    sim = CountingSim()
    view = bare_view(sim=sim, dt=1 / 60, carry=0.0, paused=False, deterministic=False, speed=speed, last=0.0)
    zero_step_frames = 0
    for _ in range(600):  # 10 s of 60 Hz display
        clock.now += 1 / 60
        before = sim.time
        view._advance()
        zero_step_frames += sim.time == before
    assert sim.time == pytest.approx(10.0 * speed, abs=1 / 60)  # rounding to ≥ 1 step ran ×0.125 at ×1
    assert (zero_step_frames > 0) == (speed < 1.0)


def test_only_a_missing_display_reads_as_no_display(monkeypatch):
    mglw = pytest.importorskip("moderngl_window")
    from pyglet.display.xlib import NoSuchDisplayException

    from fishmotion import FishmotionError

    def fail(exc):
        def create():
            raise exc
        return create

    monkeypatch.setattr(mglw, "create_window_from_settings", fail(NoSuchDisplayException('Cannot connect to ":9"')))
    with pytest.raises(FishmotionError, match="no display"):
        live.run_live(fish=3, size=(320, 180), frames=1)
    monkeypatch.setattr(mglw, "create_window_from_settings", fail(RuntimeError("a bug, not a display")))
    with pytest.raises(RuntimeError, match="a bug"):  # no longer reported as "no display?"
        live.run_live(fish=3, size=(320, 180), frames=1)
