"""Cameras: a pinhole camera (eye, target, field of view) and the presets that place it for a frame.

Presets (``camera_rig(name, info)`` returns a callable ``rig(frame) -> Camera``):
- ``front`` — the tank seen through its front glass (+Z side), as in the paper's Fig. 13; without a tank, the fish's
  side, following the school's centroid smoothly.
- ``top`` — straight down on the tank (X to the right, +Z toward the bottom of the picture).
- ``follow`` (or ``follow:K`` for fish K) — behind and above one fish, smoothed so the tail beat does not shake it.
- ``orbit`` — a moving camera sweeping slowly around the tank's front, for the demo.
All matrices are float32, column-vector convention (``clip = proj @ view @ world``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FishmotionError

CAMERAS = ("front", "top", "follow", "orbit")


@dataclass(frozen=True)
class Camera:
    eye: tuple  # (3,) m, world
    target: tuple  # (3,) m
    up: tuple = (0.0, 1.0, 0.0)
    fov_deg: float = 45.0  # vertical field of view
    near: float = 0.01  # m
    far: float = 100.0

    def view(self) -> np.ndarray:
        """(4, 4) world → camera."""
        eye, target, up = (np.asarray(v, float) for v in (self.eye, self.target, self.up))
        f = target - eye
        f /= np.linalg.norm(f)
        s = np.cross(f, up)
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = s, u, -f
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection(self, aspect: float) -> np.ndarray:
        """(4, 4) OpenGL perspective projection."""
        t = 1.0 / np.tan(np.radians(self.fov_deg) / 2)
        n, f = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = t / aspect, t
        m[2, 2], m[2, 3] = (f + n) / (n - f), 2 * f * n / (n - f)
        m[3, 2] = -1.0
        return m

    def view_projection(self, aspect: float) -> np.ndarray:
        return self.projection(aspect) @ self.view()

    def project(self, points, width: int, height: int) -> np.ndarray:
        """Pixel coordinates (..., 2) (x right, y down, row 0 at the top) of world points (..., 3) m."""
        p = np.asarray(points, float)
        h = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1) @ self.view_projection(width / height).T
        ndc = h[..., :2] / h[..., 3:4]
        return np.stack([(ndc[..., 0] + 1) * 0.5 * width, (1 - ndc[..., 1]) * 0.5 * height], axis=-1)


def _fit_distance(extent: float, fov_deg: float) -> float:
    """Distance at which ``extent`` m fills the field of view ``fov_deg``."""
    return extent / (2 * np.tan(np.radians(fov_deg) / 2))


def front_camera(size, aspect: float = 16 / 9, fov_deg: float = 40.0) -> Camera:
    """The tank of ``size`` (3,) m seen from the front (+Z): its middle plane (z = size_z / 2) fills the view,
    so the front corners are cut a little and the fish are as large as the tank allows."""
    sx, sy, sz = (float(v) for v in size)
    dist = _fit_distance(max(sy, sx / aspect) * 1.02, fov_deg)
    centre = (sx / 2, sy * 0.47, sz / 2)
    return Camera((sx / 2, sy * 0.55, sz / 2 + dist), centre, fov_deg=fov_deg, near=0.02 * dist, far=dist + sz * 3)


def top_camera(size, aspect: float = 16 / 9, fov_deg: float = 40.0) -> Camera:
    """Straight down on the tank: X to the right, +Z down the picture; the mid-depth plane fills the view."""
    sx, sy, sz = (float(v) for v in size)
    dist = max(_fit_distance(max(sz, sx / aspect) * 1.02, fov_deg), sy * 0.75)
    return Camera((sx / 2, sy / 2 + dist, sz / 2), (sx / 2, 0.0, sz / 2), up=(0.0, 0.0, -1.0), fov_deg=fov_deg,
                  near=0.02 * dist, far=dist + sy * 2)


def orbit_camera(size, t: float, aspect: float = 16 / 9, period: float = 40.0) -> Camera:
    """The front view swung ±25° about the tank's vertical axis and gently bobbing, ``t`` seconds into the run."""
    base = front_camera(size, aspect, fov_deg=44.0)
    centre = np.asarray(base.target)
    offset = np.asarray(base.eye) - centre
    angle = np.radians(25.0) * np.sin(2 * np.pi * t / period)
    c, s = np.cos(angle), np.sin(angle)
    offset = np.array([c * offset[0] + s * offset[2], offset[1], -s * offset[0] + c * offset[2]])
    offset[1] += 0.08 * float(size[1]) * np.sin(2 * np.pi * t / (period * 0.7))
    return Camera(tuple(centre + offset), tuple(centre), fov_deg=base.fov_deg, far=base.far)


class _Smoothed:
    """Exponential smoothing of a 3-vector over frames (time constant ``tau`` s)."""

    def __init__(self, tau: float):
        self.tau, self.value, self.time = tau, None, None

    def __call__(self, x, t: float):
        x = np.asarray(x, float)
        if self.value is None or t <= self.time:
            self.value = x
        else:
            a = 1.0 - np.exp(-(t - self.time) / self.tau)
            self.value = self.value + a * (x - self.value)
        self.time = t
        return self.value


def parse_camera(name: str) -> tuple[str, int]:
    """('follow', 3) from 'follow:3'; FishmotionError for an unknown preset."""
    base, sep, arg = str(name).partition(":")
    if base not in CAMERAS:
        raise FishmotionError(f"unknown camera {name!r}; choose one of: {', '.join(CAMERAS)} (follow:K for fish K)")
    if sep and base != "follow":
        raise FishmotionError(f"camera {name!r}: only follow takes a fish (follow:K)")
    if sep and not (arg.isascii() and arg.isdigit()):
        raise FishmotionError(f"camera {name!r}: the fish after ':' must be a whole number ≥ 0")
    return base, int(arg) if sep else 0


TURNTABLE_S = 12.0  # s a turn of the orbit camera round fish without a tank


def camera_rig(name: str, info, aspect: float = 16 / 9):
    """A callable ``rig(frame) -> Camera`` for preset ``name`` and the run ``info`` (RecordingInfo)."""
    base, which = parse_camera(name)
    if which >= info.n_fish:
        raise FishmotionError(f"camera {name!r}: there {'is' if info.n_fish == 1 else 'are'} only {info.n_fish} "
                              f"fish (0 to {info.n_fish - 1})")
    scene = info.scene
    length = float(np.max(info.table.length_m[info.species])) if info.n_fish else 0.1
    if scene is not None and base in ("front", "top"):
        cam = (front_camera if base == "front" else top_camera)(scene.size, aspect)
        return lambda frame: cam
    if scene is not None and base == "orbit":
        return lambda frame: orbit_camera(scene.size, frame.time, aspect)
    focus = _Smoothed(0.6)
    heading = _Smoothed(0.8)

    def rig(frame):
        if base == "follow":
            centre = focus(frame.points[which, 8], frame.time)
            fwd = heading(frame.rotation[which, :, 0], frame.time)
            fwd = fwd / max(np.linalg.norm(fwd), 1e-9)
            eye = centre - fwd * 5 * length + np.array([0.0, 2.2 * length, 0.0])
            return Camera(tuple(eye), tuple(centre), fov_deg=50.0, near=length * 0.05, far=length * 200)
        centre = focus(frame.points[:, 8].mean(axis=0) if info.n_fish else np.zeros(3), frame.time)
        spread = float(np.ptp(frame.points[:, 8], axis=0).max()) if info.n_fish else 0.0
        dist = 8 * length + 1.5 * spread
        if base == "top":
            eye = centre + np.array([0.0, dist, 0.0])
            return Camera(tuple(eye), tuple(centre), up=(0.0, 0.0, -1.0), near=length * 0.05, far=dist * 20)
        # front: the fish's right side, a little from above; orbit, without a tank to sweep across, goes round
        # them once every TURNTABLE_S
        angle = 2 * np.pi * frame.time / TURNTABLE_S if base == "orbit" else 0.0
        eye = centre + np.array([dist * np.sin(angle), 0.35 * dist, dist * np.cos(angle)])
        return Camera(tuple(eye), tuple(centre), near=length * 0.05, far=dist * 20)

    return rig
