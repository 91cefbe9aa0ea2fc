"""Rendering recordings with moderngl: offscreen (EGL) for video and sheets, or into a window (`fishmotion live`).

Needs the ``video`` extra (moderngl). See `Renderer` and the camera presets in `fishmotion.render.camera`.
"""

from .camera import CAMERAS, Camera, camera_rig, front_camera, orbit_camera, top_camera
from .renderer import Renderer

__all__ = ["CAMERAS", "Camera", "Renderer", "camera_rig", "front_camera", "orbit_camera", "top_camera"]
