"""Offscreen rendering to MP4 and the optional interactive viewer.

Head-less machines: `dshumanoid.sim` sets MUJOCO_GL (egl, else osmesa) before `mujoco` is imported
when no display exists (see `_gl`). MP4 files are written with imageio + imageio-ffmpeg (H.264,
yuv420p, playable everywhere; the ffmpeg binary ships in the imageio-ffmpeg wheel).
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Callable

import numpy as np

from . import _gl

_gl.configure_gl()
import mujoco  # noqa: E402

from .scene import CAMERAS  # noqa: E402


def _camera_id(model: mujoco.MjModel, camera: str | int | None) -> int:
    if camera is None:
        return -1
    if isinstance(camera, (int, np.integer)):
        if not -1 <= camera < model.ncam:
            raise ValueError(f"camera id {camera} out of range (model has {model.ncam})")
        return int(camera)
    try:
        return model.camera(camera).id
    except KeyError:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise ValueError(f"unknown camera {camera!r}; cameras: {', '.join(names) or 'none'}") from None


def make_renderer(model: mujoco.MjModel, width: int = 640, height: int = 480) -> mujoco.Renderer:
    """A mujoco.Renderer, with a message saying what to install when no OpenGL context can be made."""
    if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
        raise ValueError(f"frame {width}x{height} larger than the model's offscreen buffer "
                         f"{model.vis.global_.offwidth}x{model.vis.global_.offheight} "
                         "(SceneSettings.offscreen_size, WorldSettings.offscreen_size)")
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # ImportError, RuntimeError or mujoco.FatalError depending on the back-end
        raise RuntimeError(f"cannot create an OpenGL context for offscreen rendering: {e}. {_gl.gl_help()}") from e


class VideoRecorder:
    """Records frames of a running simulation at `fps` (simulated time) and writes an MP4.

    Call `capture()` after every step (it renders only when a frame is due), then `close()`
    (or use it as a context manager). `frames` counts the frames written.

        with VideoRecorder(backend.model, backend.data, "out.mp4") as rec:
            for _ in range(1000):
                backend.step(); rec.capture()
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, path: str | os.PathLike, *,
                 fps: float = 30.0, width: int = 640, height: int = 480, camera: str | int | None = "front",
                 shadows: bool = False, quality: int = 7):
        """model, data: what is simulated; path: the MP4 (its folder is made); fps [1/s] of simulated time;
        width, height [px] within the model's offscreen buffer; camera: name, id or None (the free
        camera); quality: the encoder's 0-10. ValueError for fps <= 0, an unknown camera or a frame larger
        than the offscreen buffer; RuntimeError when no OpenGL context can be made."""
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0, got {fps!r}")
        self.model, self.data = model, data
        self.path = Path(path)
        self.fps = float(fps)
        self.camera = _camera_id(model, camera)
        self._renderer = make_renderer(model, width, height)
        # Shadows cost ~2.5x per frame with Mesa's software rasteriser (0.29 vs 0.11 s at 640x480).
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        import imageio.v2 as imageio  # imported here: only recording needs it

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(os.fspath(self.path), fps=self.fps, codec="libx264",
                                          quality=quality, pixelformat="yuv420p", macro_block_size=8)
        self._next_t = float(data.time)
        self.frames = 0

    def render(self) -> np.ndarray:
        """The current frame (height x width x 3, uint8)."""
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def capture(self, force: bool = False) -> bool:
        """Render and write a frame if one is due at the current simulated time (or `force`)."""
        if not force and self.data.time + 1e-9 < self._next_t:
            return False
        self._writer.append_data(self.render())
        self.frames += 1
        self._next_t += 1.0 / self.fps
        return True

    def close(self) -> None:
        """Finish the MP4 and free the renderer; calling it again does nothing."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_frame(model: mujoco.MjModel, data: mujoco.MjData, *, width: int = 640, height: int = 480,
                 camera: str | int | None = "front", shadows: bool = True) -> np.ndarray:
    """One frame as a (height, width, 3) uint8 array (creates and frees a renderer)."""
    r = make_renderer(model, width, height)
    r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
    try:
        r.update_scene(data, camera=_camera_id(model, camera))
        return r.render()
    finally:
        r.close()


def has_display() -> bool:
    """True when an X11 or Wayland display is available (the interactive viewer needs one)."""
    return _gl.has_display()


def launch_viewer(model: mujoco.MjModel, data: mujoco.MjData, *,
                  step: Callable[[], None] | None = None, duration: float | None = None,
                  realtime: bool = True) -> None:
    """Interactive viewer (needs a display). With `step`, runs the simulation by calling `step()`
    (e.g. one controller tick + `backend.step()`) in real time until the window closes or
    `duration` simulated seconds pass; without, opens a passive view of `data`."""
    from .viewer import RealTimeViewer

    t_end = None if duration is None else data.time + duration
    with RealTimeViewer(model, data, speed=1.0 if realtime and step is not None else None) as view:
        while view.is_running() and (t_end is None or data.time < t_end):
            if step is not None:
                step()
            view()
            if step is None:
                time.sleep(1 / 60)


__all__ = ["CAMERAS", "VideoRecorder", "has_display", "launch_viewer", "make_renderer", "render_frame"]
