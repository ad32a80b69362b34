"""The real-time viewer (sim/viewer.py) with a fake passive-viewer handle: it syncs on every call,
sleeps only while the simulation is ahead of the wall clock, refuses a bad speed, and the grasp
scenario stops when the window is closed. (MuJoCo's own viewer needs a display, which CI lacks.)"""
import types

import pytest

from dshumanoid.sim import viewer as viewer_module
from dshumanoid.sim.viewer import RealTimeViewer


class FakeHandle:
    def __init__(self, data=None, close_at: float = float("inf")):
        self.syncs, self.closed, self.data, self.close_at = 0, False, data, close_at

    def is_running(self):  # the user closes the window at simulated time close_at [s]
        return self.data is None or self.data.time < self.close_at

    def sync(self):
        self.syncs += 1

    def close(self):
        self.closed = True


def test_syncs_and_paces_to_the_wall_clock(monkeypatch):
    clock = {"now": 100.0}
    sleeps = []
    monkeypatch.setattr(viewer_module.time, "perf_counter", lambda: clock["now"])
    monkeypatch.setattr(viewer_module.time, "sleep", sleeps.append)
    data = types.SimpleNamespace(time=0.0)
    handle = FakeHandle()
    view = RealTimeViewer(None, data, speed=2.0, fps=1.0, launch=lambda m, d: handle)
    data.time = 1.0           # 1 simulated s at speed 2 is 0.5 wall s: 0.5 s ahead
    clock["now"] += 0.0
    view()
    data.time = 2.0           # 1.0 wall s due, 3 s elapsed: behind, no sleep
    clock["now"] += 3.0
    view()
    data.time = 2.1           # 0.1 wall s after the last redraw, below 1/fps: paced, not redrawn
    clock["now"] += 0.1
    view()
    assert handle.syncs == 2 and sleeps == [pytest.approx(0.5)]
    view.close()
    assert handle.closed


def test_a_bad_speed_or_rate_is_refused():
    with pytest.raises(ValueError, match=r"speed must be > 0 simulated seconds per wall second, got 0"):
        RealTimeViewer(None, types.SimpleNamespace(time=0.0), speed=0, launch=lambda m, d: FakeHandle())
    with pytest.raises(ValueError, match=r"fps must be > 0 \[1/s\], got -1"):
        RealTimeViewer(None, types.SimpleNamespace(time=0.0), fps=-1, launch=lambda m, d: FakeHandle())


def test_without_a_display_the_error_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="the viewer needs a display: neither DISPLAY nor WAYLAND_DISPLAY"):
        RealTimeViewer(None, types.SimpleNamespace(time=0.0))


def test_closing_the_window_stops_the_grasp_scenario(monkeypatch):
    from dshumanoid.scenarios import grasp

    monkeypatch.setattr(viewer_module.time, "sleep", lambda s: None)  # no pacing in the test
    handles = []
    log, metrics = grasp.run(5.0, script=False, viewer=lambda model, data: handles.append(FakeHandle(data, 0.1))
                             or handles[-1])
    assert handles[0].syncs >= 1 and handles[0].closed
    assert 0.09 <= max(log.t) < 0.1  # closed at 0.1 s: the run stopped instead of simulating 5 s
    assert any(e["what"] == "viewer closed: run stopped" for e in metrics["events"])
