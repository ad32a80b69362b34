"""Boxes in reach the whole time that the grasp campaign (seed 7, 200 trials with moves and pushes)
failed on, each run here without the perturbations that came after its failure: the robot lifts
them and keeps holding them while a person moves them within reach (a heavy one creeping in the
grip is a known failure)."""
import numpy as np
import pytest

from dshumanoid.scenarios import grasp


def options(**box):
    return grasp.GraspOptions(duration=12.0, video=False, person=False, **box).validated()


def test_a_squeezed_box_is_not_released_for_one_reach_checks_collision():
    # trial 171: 0.23 kg turned -0.33 rad; 1.5 s into the squeeze one reachability check's own posture was
    # in self-collision, the box was released, and the second approach stalled 3.2 cm short for 8 s
    o = options(mass=0.23, size=(0.1302, 0.1443, 0.1297), position=(0.3806, -0.0136), yaw=-0.3346, friction=0.589)
    log, m = grasp.run(8.0, **o.run_kwargs())
    phases = log.phase
    assert "hold" in phases, f"never lifted; phases {sorted(set(phases))}"
    assert "release" not in phases[:phases.index("hold")], "let go of the box it was squeezing"
    assert m["success"] is True and m["box_lift_while_held_m"] >= grasp.LIFT_MIN_M, m


def test_an_approach_the_ik_cannot_finish_within_the_tolerance_still_closes(monkeypatch):
    # trial 171's box at the edge of reach: its far (left) hand's command settles 2.6-3.2 cm from its
    # target; with a 2.5 cm approach tolerance the approach used to stall there (tau_x 1) and never close
    make = grasp.make_controller
    monkeypatch.setattr(grasp, "make_controller", lambda *a, **k: make(*a, **{"approach_tolerance": 0.025, **k}))
    o = options(mass=0.23, size=(0.1302, 0.1443, 0.1297), position=(0.3806, -0.0136), yaw=-0.3346, friction=0.589)
    log, m = grasp.run(8.0, **o.run_kwargs())
    assert "grasp" in log.phase, "the approach never closed"
    assert m["success"] is True and m["box_lift_while_held_m"] >= grasp.LIFT_MIN_M, m


def test_a_box_a_person_moves_within_reach_is_still_held_after_the_move():
    # trial 89: 1.43 kg; a person moves the held box 11 cm back and 8 cm left (1.5 s); the reach check's own
    # posture, one iteration per check, lagged the moving box by 6.1 cm and called it out of reach: let go
    o = options(mass=1.432, size=(0.1400, 0.1425, 0.0964), position=(0.3401, 0.0242), yaw=-0.1682, friction=0.821)
    log, m = grasp.run(11.0, moves=[("hold", 1.0, (-0.1073, 0.0839, 0.0), 1.5)], **o.run_kwargs())
    assert m["move_reachable"] is True
    assert any(e["what"] == "person lets go of the box" for e in m["events"]), m["events"]
    assert "release" not in log.phase, "let go of the box the person moved within reach"
    assert m["success"] is True and m["failure_mode"] == "" and m["box_held_at_end"], m


@pytest.mark.xfail(strict=True, reason="trial 185: gripped 2-3 cm behind its centre, the 2.72 kg box turns in the "
                   "grip (0.02 rad/s at the 40 N squeeze limit): tilt 0.29 rad at 12 s. Turning the hands back by the "
                   "in-grip tilt kept it level (0.09 rad) but the creep went on to lost_angle: dropped")
def test_a_heavy_box_turning_in_the_grip_is_kept_level():
    # trial 185: 2.72 kg, 9 cm tall, gripped 2-3 cm behind its centre: it creeps about the squeeze axis
    # (0.02 rad/s at the 40 N squeeze limit), tilted 0.14 rad when lifted off the table, 0.29 at 12 s
    o = options(mass=2.719, size=(0.1226, 0.1816, 0.0894), position=(0.3668, -0.0150), yaw=0.0118, friction=1.023)
    log, m = grasp.run(12.0, **o.run_kwargs())
    held = np.array(log.held, bool)
    assert held.any()
    tilt = np.array(log.box_tilt)[held]
    assert tilt.max() <= 0.15, f"the held box tilted {tilt.max():.3f} rad"
    assert m["success"] is True, m
