"""The real-time viewer (sim/viewer.py) with a fake passive-viewer handle: it syncs on every call,
sleeps only while the simulation is ahead of the wall clock, refuses a bad speed, and the grasp
scenario stops when the window is closed. (MuJoCo's own viewer needs a display, which CI lacks.)"""
import types

import pytest

from dshumanoid.sim import viewer as viewer_module
from dshumanoid.sim.viewer import RealTimeViewer


class FakeHandle:
    def __init__(self, open_for: int = 10**9):
        self.syncs, self.closed, self.open_for = 0, False, open_for

    def is_running(self):
        return self.syncs < self.open_for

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
    view = RealTimeViewer(None, data, speed=2.0, launch=lambda m, d: handle)
    data.time = 1.0           # 1 simulated s at speed 2 is 0.5 wall s: 0.5 s ahead
    clock["now"] += 0.0
    view()
    data.time = 2.0           # 1.0 wall s due, 3 s elapsed: behind, no sleep
    clock["now"] += 3.0
    view()
    assert handle.syncs == 2 and sleeps == [pytest.approx(0.5)]
    view.close()
    assert handle.closed


def test_a_bad_speed_is_refused():
    with pytest.raises(ValueError, match=r"speed must be > 0 simulated seconds per wall second, got 0"):
        RealTimeViewer(None, types.SimpleNamespace(time=0.0), speed=0, launch=lambda m, d: FakeHandle())


def test_without_a_display_the_error_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="the viewer needs a display: neither DISPLAY nor WAYLAND_DISPLAY"):
        RealTimeViewer(None, types.SimpleNamespace(time=0.0))


def test_closing_the_window_stops_the_grasp_scenario(monkeypatch):
    from dshumanoid.scenarios import grasp

    monkeypatch.setattr(viewer_module.time, "sleep", lambda s: None)  # no pacing in the test
    handle = FakeHandle(open_for=20)
    log, metrics = grasp.run(5.0, script=False, viewer=lambda model, data: handle)
    assert handle.syncs == 20 and handle.closed
    assert len(log.t) == 19  # the window closed at the 20th tick's sync: 19 ticks ran of the 5 s' 1000
    assert any(e["what"] == "viewer closed: run stopped" for e in metrics["events"])
