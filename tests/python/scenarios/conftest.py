"""Shared by the scenario tests."""
import pytest

from dshumanoid.scenarios import grasp


@pytest.fixture
def blind_squeeze(monkeypatch):
    """Breaks the hold: make_controller(F_max=...) gives a squeeze that is never raised and a slip that is
    never noticed, so the controller goes on "holding" whatever the box does. Returns a function of F_max [N]."""
    make = grasp.make_controller

    def apply(F_max: float) -> None:
        blind = {"F_max": F_max, "max_squeeze": 0.0, "slip_distance": 1.0, "slip_angle": 3.14, "lost_distance": 10.0,
                 "lost_angle": 3.14}
        monkeypatch.setattr(grasp, "make_controller", lambda *a, **k: make(*a, **{**blind, **k}))
    return apply
