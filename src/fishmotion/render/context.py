"""The OpenGL context: headless EGL (Mesa llvmpipe on a CPU, the vendor driver on a GPU), made once per process."""

from __future__ import annotations

from functools import cache

from ..errors import FishmotionError


@cache
def offscreen_context():
    """A standalone moderngl context on EGL (needs no display); FishmotionError saying what to install if none."""
    try:
        import moderngl
    except ImportError:
        raise FishmotionError("rendering needs moderngl: pip install 'fishmotion[video]'") from None
    try:
        return moderngl.create_context(standalone=True, backend="egl", require=330)
    except Exception as exc:  # moderngl raises a bare Exception when EGL is missing
        raise FishmotionError(f"no OpenGL context ({exc}); install EGL: apt-get install libegl1 libgl1"
                              ) from None
