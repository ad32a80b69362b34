"""MuJoCo's passive viewer for a running simulation, paced to real time.

    viewer = RealTimeViewer(world.model, world.data)   # RuntimeError without a display
    run(world, controllers, duration=10.0, callbacks=[viewer])   # synced after each control period
    viewer.close()

The simulation stays in the caller's loop (``mujoco.viewer.launch_passive``); the viewer only
shows ``data`` and sleeps so that simulated time does not run ahead of the wall clock. Closing the
window makes ``is_running()`` False; the scenarios then stop early. On macOS the passive viewer
needs the ``mjpython`` launcher (MuJoCo's documentation).
"""
from __future__ import annotations

import time

from .._public import public_dir as _public_dir
from ._gl import has_display

__all__ = ["RealTimeViewer", "has_display"]
__dir__ = _public_dir(__all__)


class RealTimeViewer:
    """A passive MuJoCo viewer over (model, data); calling it syncs the window and paces to real time."""

    def __init__(self, model, data, *, speed: float | None = 1.0, fps: float = 60.0, launch=None):
        """model, data: the MjModel/MjData being simulated. speed: simulated seconds per wall second
        (> 0), None: no pacing. fps: the window is redrawn at most this often [1/s] (calls in between
        only pace). launch: the viewer factory (default mujoco.viewer.launch_passive; tests pass a fake)."""
        if speed is not None and not speed > 0:
            raise ValueError(f"RealTimeViewer: speed must be > 0 simulated seconds per wall second, got {speed!r}")
        if not fps > 0:
            raise ValueError(f"RealTimeViewer: fps must be > 0 [1/s], got {fps!r}")
        if launch is None:
            if not has_display():
                raise RuntimeError("the viewer needs a display: neither DISPLAY nor WAYLAND_DISPLAY is set "
                                   "(head-less runs write a video: VideoRecorder, or a scenario without --viewer)")
            import mujoco.viewer

            launch = mujoco.viewer.launch_passive
        self._data = data
        self._speed = None if speed is None else float(speed)
        self._period = 1.0 / fps
        self._handle = launch(model, data)
        self._wall0 = self._last_sync = time.perf_counter()
        self._last_sync -= self._period  # the first call draws
        self._sim0 = float(data.time)

    def is_running(self) -> bool:
        """False once the user closed the window."""
        return bool(self._handle.is_running())

    def __call__(self, *_ignored) -> None:
        """Show the current state (at most fps times a second); sleep while the simulation is ahead
        of the wall clock."""
        if not self.is_running():
            return
        now = time.perf_counter()
        if now - self._last_sync >= self._period:
            self._handle.sync()
            self._last_sync = now
        if self._speed is not None:
            ahead = (float(self._data.time) - self._sim0) / self._speed - (now - self._wall0)
            if ahead > 0:
                time.sleep(ahead)

    def close(self) -> None:
        """Close the viewer window."""
        self._handle.close()

    def __enter__(self) -> "RealTimeViewer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
