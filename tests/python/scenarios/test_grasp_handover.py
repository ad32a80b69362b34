"""Holding on and handing over, on boxes the grasp campaign (seed 7, 200 trials with moves and
pushes) failed on: a box pushed back toward the chest beyond where the arms go is held, not let
go; a push right after a let-go is no fall the person must catch; a box a person takes to a pose
the robot can still hold is carried off and released. Each with the behaviour broken beside it."""
import pytest

from dshumanoid.scenarios import grasp

# trial 19: 0.96 kg; the person pushes the held box 17 cm back and 10 cm left (1.5 s), toward the chest
TRIAL_19 = dict(mass=0.9559, size=(0.1035, 0.1849, 0.1037), position=(0.3298, 0.0035), yaw=0.3068, friction=0.8458)
MOVE_19 = ("hold", 1.0, (-0.1729, 0.0996, 0.0), 1.5, grasp.KEEP_IF_UNREACHABLE)
# trial 36: 0.50 kg; pushed 17 cm back, let go at 7.83 s, then a 28 N push on the pelvis at 8 s
TRIAL_36 = dict(mass=0.495, size=(0.1283, 0.1425, 0.11), position=(0.3457, -0.0136), yaw=0.2693, friction=0.705)
MOVE_36 = ("hold", 1.0, (-0.1673, 0.0055, 0.0), 1.5, grasp.KEEP_IF_UNREACHABLE)
PUSH_36 = (8.0, "root_link", (0.0, 28.4751, 0.0), 0.1)
# trial 20: 0.81 kg; taken 12 cm back and 8 cm right, out of the reach set from standing, which the
# holding robot still reaches
TRIAL_20 = dict(mass=0.8087, size=(0.1212, 0.1786, 0.1346), position=(0.3287, -0.0033), yaw=0.3055, friction=0.8658)
MOVE_20 = ("hold", 1.0, (-0.1203, -0.0764, 0.0), 1.5, grasp.KEEP_IF_UNREACHABLE)


def run(duration, box, moves, pushes=()):
    o = grasp.GraspOptions(duration=duration, video=False, person=False, **box).validated()
    return grasp.run(duration, moves=moves, pushes=pushes, **o.run_kwargs())


def with_settings(monkeypatch, **settings):
    make = grasp.make_controller
    monkeypatch.setattr(grasp, "make_controller", lambda *a, **k: make(*a, **{**settings, **k}))


def test_a_box_pushed_toward_the_chest_beyond_the_arms_is_held():
    # the IK left the hands 6 cm behind the hold pose, which went on yielding: the lag read as a lost hold
    log, m = run(11.0, TRIAL_19, [MOVE_19])   # 3 s held alone after the let-go (HOLD_MIN_S)
    assert m["move_reachable"] is True
    assert any(e["what"] == "person lets go of the box" for e in m["events"]), m["events"]
    assert "release" not in log.phase, "let go of the box pushed toward the chest"
    assert m["success"] is True and m["box_held_at_end"], m


def test_without_the_hold_poses_anti_windup_the_pushed_box_is_let_go(monkeypatch):
    with_settings(monkeypatch, follow_lag=1.0)   # the behaviour broken: the hold pose yields without a limit
    log, m = run(9.0, TRIAL_19, [MOVE_19])
    assert "release" in log.phase and m["success"] is False, m


def test_a_push_right_after_the_let_go_is_no_fall_for_the_person_to_catch():
    # the push jolted robot and box 1.4 cm down at 0.25 m/s: the person, watching for a fall, caught it
    log, m = run(11.0, TRIAL_36, [MOVE_36], [PUSH_36])
    assert "release" not in log.phase
    assert not m["box_taken_by_person"] and m["box_held_at_end"], m
    assert m["success"] is True, m


def test_watching_the_fall_in_the_world_the_person_catches_the_jolted_box(monkeypatch):
    monkeypatch.setattr(grasp, "CATCH_RELATIVE_TO", ())   # the behaviour broken: the box's fall not against the hands
    log, m = run(10.0, TRIAL_36, [MOVE_36], [PUSH_36])
    assert m["box_taken_by_person"] and m["failure_mode"] == "handed_over", m


def test_a_box_taken_to_a_pose_the_robot_still_holds_is_carried_off_and_released():
    log, m = run(12.0, TRIAL_20, [MOVE_20])
    assert m["move_reachable"] is False and m["box_taken_away"] is True
    assert any("carries the box off" in e["what"] for e in m["events"]), m["events"]
    assert "release" in log.phase and log.phase[-1] == "idle"
    assert m["held_until_person_gripped"] and m["box_taken_by_person"] and not m["fell"], m
    assert m["success"] is True, m


def test_a_take_away_without_the_carry_off_is_a_tug_of_war(monkeypatch):
    monkeypatch.setattr(grasp, "CARRY_OFF_M", 0.0)   # the scenario broken: the person stops at the moved pose
    log, m = run(12.0, TRIAL_20, [MOVE_20])
    assert m["failure_mode"] == "not_released", m


@pytest.mark.xfail(strict=True, reason="measured: pushed 20 cm straight back in 2 s, the held box leads the IK to lean the "
                   "pelvis back 0.19 rad (0.30 measured) with the person's push holding the robot up; the reach check "
                   "then lets go and the robot falls backward. At a196e06 the hold pose ran off, the lag let go at "
                   "about 7.3 s before the lean, and the person kept the box (handed_over, no fall)")
def test_a_box_pushed_20_cm_straight_back_is_held_or_handed_over_without_a_fall():
    log, m = grasp.run(12.0, script=False, moves=[("hold", 1.0, (-0.20, 0.0, 0.0), 2.0)])
    assert not m["fell"], m
