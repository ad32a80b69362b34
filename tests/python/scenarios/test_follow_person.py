"""`dshumanoid run follow-person` (issue 15 part 2): a person hands the iCub a box and leads it by the box (a
force-limited spring on the box, no weld); the robot follows holding it. Read from MuJoCo: the robot's CoM
along the person's path, the box in both hands at the end, no fall. Each with the behaviour broken beside it."""
import pytest

from dshumanoid.scenarios import follow_person

# 0.6 m ahead, a left turn, 0.4 m: one 90-degree turn, short enough for the suite
SHORT = ((0.0, 0.0), (0.6, 0.0), (0.6, 0.4))


def test_the_robot_follows_the_person_holding_the_box():
    log, m = follow_person.run(points=SHORT)
    assert {"success", "failure_mode", "mean_speed_mps", "rms_speed_error_mps", "steps", "fell"} <= set(m)
    assert m["lifted_s"] is not None and m["lead_start_s"] is not None, m
    assert not m["fell"] and not m["box_dropped"] and m["box_held_at_end"], m
    assert m["progress_m"] >= follow_person.FOLLOW_SHARE * m["path_length_m"], m
    assert m["lag_s"] <= follow_person.MAX_LAG_S and m["success"], m
    assert m["max_pull_N"] <= follow_person.SPRING["max_force"] + 1e-9, "the person's pull is force-limited"
    # it walked while holding: the hold phase spans the walk
    walking_held = [p == "hold" and loco == "walk" for p, loco in zip(log.phase, log.locomotion)]
    assert sum(walking_held) * 0.005 > 5.0, "walked at least 5 s holding the box"


def test_the_robot_follows_the_issues_path_with_two_turns():
    # the issue's: 3 m, 1 m ahead, 1 m left, 1 m ahead (two 90-degree turns), lag <= 1 s, no drop
    _, m = follow_person.run()
    assert m["path_length_m"] == pytest.approx(3.0)
    assert not m["fell"] and not m["box_dropped"] and m["box_held_at_end"], m
    assert m["lag_s"] <= follow_person.MAX_LAG_S and m["success"], m


def test_with_guidance_gain_zero_the_robot_does_not_follow():
    # the behaviour broken: the hands' displacement is not walked along (the person drags the box out of the
    # hands or the robot stands)
    _, m = follow_person.run(points=SHORT, guidance={"gain": 0.0})
    assert not m["success"], m
    assert m["fell"] or not m["box_held_at_end"] or m["progress_m"] < follow_person.FOLLOW_SHARE * m["path_length_m"], m


def test_with_stiff_arms_the_held_box_is_not_followed():
    # the behaviour broken: no arm admittance in Hold (led, the hold pose does not yield either): the servos'
    # deflection is all the displacement there is
    _, m = follow_person.run(points=SHORT, guidance={"arm_compliance": 0.0})
    assert not m["success"], m


def test_a_bad_path_names_the_argument():
    with pytest.raises(ValueError, match=r"path: expected >= 2 points"):
        follow_person.run(points=((0.0, 0.0),))
    with pytest.raises(ValueError, match=r"path: speed must be > 0"):
        follow_person.Person(SHORT, speed=0.0)
