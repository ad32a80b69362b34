"""The grasp's success flag is read from the physics (MuJoCo contacts, the person's grip, the box's
height), so it fails when the behaviour is broken: no squeeze, a box out of reach, a box taken
out of the hands; and time the person grips the box never counts as held by the robot."""
import numpy as np
import pytest

from dshumanoid.scenarios import grasp


def test_the_default_box_is_grasped_held_and_the_flag_says_so():
    log, m = grasp.run(10.0, script=False)
    assert m["success"] is True and m["failure_mode"] == "", m
    assert m["reachable"] is True
    assert m["box_longest_hold_s"] >= grasp.HOLD_MIN_S and m["box_held_at_end"]
    assert m["box_lift_while_held_m"] >= grasp.LIFT_MIN_M
    assert m["squeeze_contact_N"] == pytest.approx(m["squeeze_desired_N"], rel=0.2)   # MuJoCo contact forces
    assert 0 < m["min_com_margin_m"] < 0.2                                           # the simulated CoM, varies
    assert m["min_com_margin_m"] != pytest.approx(m["min_commanded_com_margin_m"], abs=1e-4)
    held = np.array(log.held)
    contact = np.array(log.hand_contact)
    assert np.all(contact[held]) and not np.any(np.array(log.box_on_table)[held])


def test_no_squeeze_fails_as_not_lifted(blind_squeeze):
    # the behaviour broken: the hands close on the box with 0.5 N instead of 15 N, and no slip detection
    blind_squeeze(0.5)
    log, m = grasp.run(10.0, script=False)
    assert "hold" in log.phase                                   # the controller believes it holds the box ...
    assert m["success"] is False and m["failure_mode"] == "not_lifted", m   # ... the physics says it does not
    assert m["box_held_s"] == 0.0 and m["hold_phase_without_box_s"] > 1.0


def test_a_box_out_of_reach_fails_as_unreachable_object():
    log, m = grasp.run(6.0, script=False, box_pos=(0.50, 0.0, grasp.TABLE_HEIGHT + grasp.BOX_SIZE[2] / 2))
    assert m["reachable"] is False and m["reach_position_error_m"] > 0.05
    assert m["success"] is False and m["failure_mode"] == "unreachable_object", m
    assert set(log.phase) == {"idle"} and not m["fell"]


def test_a_box_pulled_out_of_reach_is_handed_over_and_that_is_a_failure():
    # 1 s into the hold a person pulls the box 30 cm away (1 s), out of reach: the robot lets go, and
    # the person, letting go at the end of the move, catches the falling box and keeps it
    log, m = grasp.run(10.0, script=False, moves=[("hold", 1.0, (0.30, 0.0, 0.0), 1.0)])
    assert np.array(log.held).any()
    assert m["move_reachable"] is False
    assert m["success"] is False and m["failure_mode"] == "handed_over", m
    assert not m["box_held_at_end"] and m["box_taken_by_person"]


def test_a_box_taken_out_of_reach_is_released_to_the_person_and_that_is_a_success():
    # the campaign's move: a person pulling the held box out of reach takes it away (keep "if_unreachable");
    # the robot is asked to give it up: hands off the box, standing, the person holding it
    log, m = grasp.run(10.0, script=False, moves=[("hold", 1.0, (0.30, 0.0, 0.0), 1.0, grasp.KEEP_IF_UNREACHABLE)])
    assert m["move_reachable"] is False and m["box_taken_away"] is True
    assert m["held_until_person_gripped"] and m["box_taken_by_person"] and not m["fell"]
    assert not np.array(log.hand_contact)[-50:].any()            # the last 0.25 s: no hand on the box
    assert m["success"] is True and m["failure_mode"] == "", m
    assert log.phase[-1] == "idle"


def test_a_move_if_unreachable_that_ends_in_reach_lets_go_and_the_robot_holds_on():
    log, m = grasp.run(12.0, script=False, moves=[("hold", 1.0, (0.0, 0.05, 0.0), 1.0, grasp.KEEP_IF_UNREACHABLE)])
    assert m["move_reachable"] is True and m["box_taken_away"] is False
    assert any(e["what"] == "person lets go of the box" for e in m["events"]), m["events"]
    assert m["box_held_at_end"] and m["success"] is True, m


def test_a_person_keeping_the_box_the_robot_still_grips_fails_as_not_released():
    # the scoring of a take-away broken on purpose: the person keeps the box 3 cm aside, inside the reach
    # set, so the robot keeps holding it: a tug of war, not a handover
    log, m = grasp.run(10.0, script=False, moves=[("hold", 1.0, (0.0, 0.03, 0.0), 1.0, True)])
    assert m["box_taken_away"] is True and m["box_taken_by_person"]
    assert np.array(log.hand_contact)[-1].all()
    assert m["success"] is False and m["failure_mode"] == "not_released", m


def test_after_a_handover_the_robot_does_not_reach_for_the_box_again():
    # a person leads the held box 6 cm out and 14 cm aside (campaign seed 7, trial 2): the robot bows after
    # it beyond max_bow and lets go; the person keeps it within reach, and the robot used to approach it
    # again at once (bowing 0.36 rad after the person's box). Now it stands until request_grasp().
    o = grasp.GraspOptions(mass=0.48, size=(0.101, 0.143, 0.103), position=(0.344, 0.011), yaw=0.044,
                           friction=0.81, duration=12.0, video=False, person=False).validated()
    log, m = grasp.run(12.0, moves=[("hold", 1.0, (0.06, 0.14, 0.0), 1.5)], **o.run_kwargs())
    assert m["failure_mode"] == "handed_over" and not m["fell"], m
    phases = log.phase
    released = phases.index("release")
    assert "approach" not in phases[released:], "reached for the box the person took"
    assert phases[-1] == "idle"


def test_a_box_pulled_down_out_of_the_hands_onto_the_table_fails_as_dropped():
    # 1 s into the hold a person pulls the box down (30 cm, stopped by the table) out of the hands and
    # lets go: it lies on the table (so the person lets go), neither the robot nor the person holds it
    log, m = grasp.run(10.0, script=False, moves=[("hold", 1.0, (0.0, 0.0, -0.30), 1.0)])
    assert np.array(log.held).any()
    assert m["success"] is False and m["failure_mode"] == "dropped", m
    assert not m["box_held_at_end"] and not m["box_taken_by_person"]


def test_time_the_person_grips_the_box_is_not_held_by_the_robot():
    # the demo's person grips the box 3 s into the hold (at ~8.2 s) and moves it for 2 s; the run ends
    # during the move; the hands stay on it
    log, m = grasp.run(10.0)
    assert not any(e["what"] == "person lets go of the box" for e in m["events"]), m["events"]
    person = np.array(log.person)
    held = np.array(log.held)
    contact = np.array(log.hand_contact)
    carried = person & contact[:, 0] & contact[:, 1] & ~np.array(log.box_on_table)
    assert carried.sum() > 300                       # hands on a box off the table, while the person grips it
    assert not held[person].any() and not held[np.array(log.attached)].any()
    t = np.array(log.t)
    tick = float(np.median(np.diff(t)))
    assert m["box_held_s"] <= (len(t) - person.sum()) * tick - m["first_held_s"] + 1e-6
    assert person[-1] and not m["box_held_at_end"]   # still gripping at the end: not the robot's box
    assert m["box_taken_by_person"] and m["success"] is True, m   # held >= HOLD_MIN_S before the person took it


def test_one_reach_check_gives_each_pose_the_verdict_of_a_fresh_one():
    # ReachCheck is reset between poses: reused on a reachable, an unreachable and the reachable pose
    # again it answers as a new checker would each time
    from dshumanoid import models
    from dshumanoid.sim.backend import MujocoBackend

    model = models.load_icub()
    q0 = models.standing_configuration(model)
    s0 = MujocoBackend(grasp.make_scene()).read_sensors()
    far = {**s0, "object_pos": np.asarray(s0["object_pos"]) + [0.15, 0.0, 0.0]}
    checker = grasp.ReachCheck(model, q0)
    answers = [checker(s) for s in (s0, far, s0)]
    assert [a["reachable"] for a in answers] == [True, False, True]
    for s, a in zip((s0, far), answers):
        fresh = grasp.reach_check(model, q0, s)
        assert fresh["reachable"] == a["reachable"]
        assert fresh["reach_position_error_m"] == pytest.approx(a["reach_position_error_m"], abs=1e-9)
    assert answers[2] == answers[0]
