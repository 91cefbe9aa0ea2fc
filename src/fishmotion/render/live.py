"""`fishmotion live`: a window (moderngl-window, pyglet) that simulates a tank and renders it as it runs.

Each displayed frame advances the simulation by the wall time since the last one times the speed factor (at most
0.1 s, so a slow frame does not snowball) in whole steps, carrying the remainder to the next frame (so a frame may
take no step, and speed ×0.125 really runs at an eighth), poses the fish and draws them with the same `Renderer`
as the videos, then blits the picture to the window and draws a text overlay (fps, fish, speed, motions in
progress). Controls: drag to orbit, scroll to zoom, space pauses, + and - change the simulation speed, C cycles
the camera (orbit, front, top, follow: the videos' smoothed `camera_rig` behind fish 0), Esc quits. With
``frames`` the run is deterministic (1/30 s of simulation per frame) and closes itself, for tests.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..errors import FishmotionError, option
from ..recording import RecordingInfo
from ..simulation import step_size
from .camera import Camera, camera_rig, front_camera, top_camera
from .renderer import Renderer

OVERLAY_VERT = """#version 330
uniform vec4 rect;  // x, y, width, height in normalised device coordinates
out vec2 v_uv;
void main() {
    vec2 c = vec2(gl_VertexID & 1, gl_VertexID >> 1);
    v_uv = vec2(c.x, 1.0 - c.y);
    gl_Position = vec4(rect.xy + c * rect.zw, 0.0, 1.0);
}
"""
OVERLAY_FRAG = """#version 330
uniform sampler2D text;
in vec2 v_uv;
out vec4 f_colour;
void main() { f_colour = texture(text, v_uv); }
"""
CAMERA_MODES = ("orbit", "front", "top", "follow")


class LiveView:
    """The window's state: simulation, camera, speed; ``frame()`` draws one displayed frame."""

    def __init__(self, sim, wnd, deterministic: bool = False):
        self.sim, self.wnd = sim, wnd
        self.ctx = wnd.ctx
        self.deterministic = deterministic
        self.dt, _ = step_size(60.0)
        self.carry = 0.0  # simulated seconds owed but not yet stepped (less than one step)
        self.follow = None  # (aspect, rig) of the follow camera, made on entering the mode
        self.info = info = RecordingInfo(sim.table, sim.library, sim.state.species.copy(), 60.0, self.dt, 0, sim.scene,
                             "fishmotion live")
        w, h = wnd.buffer_size
        self.renderer = Renderer(info, w, h, samples=0, camera=self._camera, ctx=self.ctx)
        size = np.asarray(sim.scene.size, float)
        self.centre = size * [0.5, 0.45, 0.5]
        self.radius = float(np.linalg.norm(np.asarray(front_camera(size).eye) - self.centre))
        self.yaw, self.pitch = 0.0, 0.12  # orbit angles, rad
        self.mode, self.paused, self.speed = 0, False, 1.0
        self.count, self.last, self.fps = 0, time.perf_counter(), 0.0
        self._fps_clock, self._fps_frames = self.last, 0
        self.overlay_prog = self.ctx.program(vertex_shader=OVERLAY_VERT, fragment_shader=OVERLAY_FRAG)
        self.overlay_vao = self.ctx.vertex_array(self.overlay_prog, [])
        self.overlay_tex = None
        self.overlay_text = None
        wnd.mouse_drag_event_func = self.on_drag
        wnd.mouse_scroll_event_func = self.on_scroll
        wnd.key_event_func = self.on_key
        wnd.resize_func = lambda w, h: self.renderer.resize(*wnd.buffer_size)

    # --- input --------------------------------------------------------------------------------------------------

    def on_drag(self, x, y, dx, dy):
        self.mode = 0
        self.yaw -= dx * 0.005
        self.pitch = float(np.clip(self.pitch + dy * 0.005, -0.2, 1.45))

    def on_scroll(self, x_offset, y_offset):
        self.radius = float(np.clip(self.radius * 0.9 ** y_offset, 0.2, 50.0))

    def on_key(self, key, action, modifiers):
        keys = self.wnd.keys
        if action != keys.ACTION_PRESS:
            return
        if key == keys.SPACE:
            self.paused = not self.paused
        elif key in (keys.EQUAL, keys.NUMPAD_ADD):
            self.speed = min(self.speed * 2, 8.0)
        elif key in (keys.MINUS, keys.NUMPAD_SUBTRACT):
            self.speed = max(self.speed / 2, 0.125)
        elif key == keys.C:
            self.mode = (self.mode + 1) % len(CAMERA_MODES)
        elif key == keys.ESCAPE:
            self.wnd.close()

    # --- drawing ------------------------------------------------------------------------------------------------

    def _camera(self, frame) -> Camera:
        size = np.asarray(self.sim.scene.size, float)
        aspect = self.renderer.width / self.renderer.height
        mode = CAMERA_MODES[self.mode]
        if mode == "front":
            return front_camera(size, aspect)
        if mode == "top":
            return top_camera(size, aspect)
        if mode == "follow":
            if self.follow is None or self.follow[0] != aspect:  # new on entering the mode or a resize
                self.follow = aspect, camera_rig("follow", self.info, aspect)
            return self.follow[1](frame)
        self.follow = None
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        offset = self.radius * np.array([s * np.cos(self.pitch), np.sin(self.pitch), c * np.cos(self.pitch)])
        return Camera(tuple(self.centre + offset), tuple(self.centre), fov_deg=44.0, near=0.01 * self.radius,
                      far=self.radius * 6)

    def _advance(self) -> None:
        now = time.perf_counter()
        wall, self.last = now - self.last, now
        if self.paused:
            return
        owed = self.carry + (1 / 30 if self.deterministic else min(wall, 0.1) * self.speed)
        steps = int(owed / self.dt + 1e-9)
        self.carry = max(owed - steps * self.dt, 0.0)
        for _ in range(steps):
            self.sim.step(self.dt)

    def _overlay(self) -> None:
        st, lib = self.sim.state, self.sim.library
        counts = np.bincount(st.motion, minlength=len(lib.names))
        busy = ", ".join(f"{lib.names[m]} {counts[m]}" for m in np.argsort(-counts) if counts[m])
        text = (f"{self.fps:4.0f} fps   {st.n} fish   t {st.time:6.1f} s   speed x{self.speed:g}"
                f"{'   PAUSED' if self.paused else ''}   camera {CAMERA_MODES[self.mode]}\n{busy}")
        if text != self.overlay_text:
            from PIL import Image, ImageDraw

            image = Image.new("RGBA", (520, 34), (0, 0, 0, 110))
            ImageDraw.Draw(image).multiline_text((6, 3), text, fill=(255, 255, 255, 255), spacing=3)
            if self.overlay_tex is None:
                self.overlay_tex = self.ctx.texture(image.size, 4)
            self.overlay_tex.write(image.tobytes())
            self.overlay_text = text
        w, h = self.wnd.buffer_size
        tw, th = self.overlay_tex.size
        self.overlay_prog["rect"] = (-1.0, 1.0 - 2 * th / h, 2 * tw / w, 2 * th / h)
        self.ctx.enable(self.ctx.BLEND)
        self.ctx.blend_func = self.ctx.SRC_ALPHA, self.ctx.ONE_MINUS_SRC_ALPHA
        self.ctx.disable(self.ctx.DEPTH_TEST)
        self.overlay_tex.use(0)
        self.overlay_prog["text"] = 0
        self.overlay_vao.render(self.ctx.TRIANGLE_STRIP, vertices=4)
        self.ctx.disable(self.ctx.BLEND)

    def frame(self) -> None:
        if self.count:
            self._advance()
        fbo = self.renderer.draw(self.sim.frame(self.count))
        self.ctx.copy_framebuffer(self.wnd.fbo, fbo)
        self.wnd.use()
        self._overlay()
        self.count += 1
        self._fps_frames += 1
        now = time.perf_counter()
        if now - self._fps_clock >= 0.5:
            self.fps = self._fps_frames / (now - self._fps_clock)
            self._fps_clock, self._fps_frames = now, 0

    def screenshot(self) -> np.ndarray:
        """What the window shows now, (h, w, 3) uint8, top row first."""
        w, h = self.wnd.buffer_size
        data = self.wnd.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]


def _display_errors() -> tuple[type[Exception], ...]:
    """What pyglet raises when there is no display, or none that gives an OpenGL 3.3 window.

    pyglet.window cannot even be imported without a display, so its exceptions are looked up only if it was."""
    import sys

    errors = []
    try:
        from pyglet.display.xlib import NoSuchDisplayException  # X11's own, not a WindowException

        errors.append(NoSuchDisplayException)
    except ImportError:  # not an X11 platform
        pass
    if (window := sys.modules.get("pyglet.window")) is not None:
        errors.append(window.WindowException)  # no such display or config (no OpenGL 3.3)
    if (gl := sys.modules.get("pyglet.gl")) is not None:
        errors.append(gl.ContextException)
    return tuple(errors)


def run_live(scenario="paper-fig13", fish=None, size=(1280, 720), seed=None, frames=None, screenshot=None) -> int:
    """Open the window and run until it is closed (or ``frames`` are shown); returns the frames shown."""
    from ..exporters.video import _check_size

    size = _check_size(size)  # before the window: a bad size is not a missing display
    if screenshot and Path(screenshot).suffix.lower() != ".png":
        raise FishmotionError(f"{option('screenshot')} saves a PNG: its name must end in .png, got {str(screenshot)!r}")
    try:
        import moderngl_window as mglw
        from moderngl_window.conf import settings
    except ImportError:
        raise FishmotionError("fishmotion live needs moderngl-window: pip install 'fishmotion[live]'") from None
    from ..exporters import AtomicFile
    from ..tank import load_scenario, tank_simulation

    if frames is not None and frames < 1:
        raise FishmotionError(f"{option('frames')} must be a positive whole number, got {frames!r}")
    shot = AtomicFile(screenshot) if screenshot else None
    sim = tank_simulation(load_scenario(scenario, fish=fish, seed=seed))
    settings.WINDOW.update({"class": "moderngl_window.context.pyglet.Window", "size": tuple(size),
                            "title": f"fishmotion live: {scenario}", "vsync": frames is None, "aspect_ratio": None,
                            "resizable": True, "gl_version": (3, 3), "samples": 0})
    try:
        wnd = mglw.create_window_from_settings()
    except Exception as exc:
        if not isinstance(exc, _display_errors()):
            raise
        if shot:
            shot.discard()
        raise FishmotionError(f"cannot open a window ({type(exc).__name__}: {exc}); no display? "
                              "try: xvfb-run fishmotion live") from None
    view = LiveView(sim, wnd, deterministic=frames is not None)
    try:
        while not wnd.is_closing:
            view.frame()
            if frames is not None and view.count >= frames:
                break
            wnd.swap_buffers()
        if shot:
            from PIL import Image

            Image.fromarray(view.screenshot()).save(shot.tmp, format="PNG")
            shot.commit()
    except BaseException:
        if shot:
            shot.discard()
        raise
    finally:
        wnd.destroy()
    return view.count
