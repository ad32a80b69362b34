"""The grasp scenario (issue 5) on the MuJoCo iCub: short runs of dshumanoid.scenarios.grasp."""
import json

import numpy as np
import pytest

from dshumanoid._core.collision import CollisionModel, in_collision
from dshumanoid._core.model import forward_kinematics
from dshumanoid.scenarios import grasp

TABLE_TOP_BOX_Z = grasp.TABLE_HEIGHT + grasp.BOX_SIZE[2] / 2


@pytest.fixture(scope="module")
def lift_run():
    # no person: reach, squeeze, lift, hold until 12 s
    return grasp.run(12.0, script=False)


def test_stands_10_s_with_the_box_out_of_reach():
    log, m = grasp.run(10.0, script=False, box_pos=(0.55, 0.0, TABLE_TOP_BOX_Z))
    assert set(log.phase) == {"idle"}
    z = np.array(log.base_z)
    assert z.min() > 0.55 and z.max() < 0.65, (z.min(), z.max())
    assert max(log.tilt) < 0.15
    assert not m["fell"]
    assert np.all(np.isfinite(np.array(log.q_cmd)))


def test_grasp_and_lift(lift_run):
    log, m = lift_run
    phase = np.array(log.phase)
    assert "hold" in phase, m
    box = np.array(log.box_pos)
    t = np.array(log.t)
    assert box[-1, 2] - TABLE_TOP_BOX_Z >= 0.08, m          # ends >= 8 cm above the table
    assert m["box_lift_while_held_m"] >= 0.08, m
    # squeeze within 20 % of F_d while held
    assert m["squeeze_measured_N"] == pytest.approx(m["squeeze_desired_N"], rel=0.2), m
    # held >= 5 s without slipping more than 1 cm relative to the hands
    hb = np.array(log.hand_box)
    held = t[phase == "hold"]
    assert held[-1] - held[0] >= 5.0, (held[0], held[-1])
    late = (phase == "hold") & (t > t[-1] - 5.0)
    assert late.sum() > 100
    assert np.max(np.linalg.norm(hb[late] - hb[late][0], axis=1)) < 0.01
    assert not m["fell"]
    assert np.all(np.isfinite(np.array(log.q_cmd)))


def test_no_self_collision_on_the_executed_trajectory(lift_run, icub, tmp_path):
    log, m = lift_run
    assert m["sim_self_contact_ticks"] == 0
    cm = CollisionModel.from_robot(icub, cache_dir=str(tmp_path))
    cd = cm.create_data()
    data = icub.create_data()
    for q in log.q_cmd[::10]:
        forward_kinematics(icub, data, q)
        assert not in_collision(cm, cd, icub, data)


def test_metrics_and_plot(lift_run, tmp_path):
    log, m = lift_run
    json.dumps(m)  # JSON-able
    grasp.plot(log, m, tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert m["real_time_factor"] > 0  # reported; the speed itself is `dshumanoid bench scenario-grasp`


@pytest.fixture(scope="module")
def scripted_run():
    # the demo's person: 3 s into the hold it moves the box 10 cm left in 2 s and lets go; 5 s after the
    # move's start it takes the box out of reach (4 s) and keeps it
    return grasp.run(21.0)


def hold_after_the_let_go(log, m) -> dict:
    """What the physics says of the robot's hold from the person's let-go after the 10 cm move to
    the next event (3 s later): held (MuJoCo: both hands on the box, off the table, nothing else
    acting on it) on every tick, the box's height above the table and its drift."""
    t = np.array(log.t)
    events = {e["what"]: e["t"] for e in m["events"]}
    t_move, t_let_go = events["person moves the box 10 cm left"], events["person lets go of the box"]
    t_next = min([e["t"] for e in m["events"] if e["t"] > t_let_go] + [t[-1]])
    after = (t >= t_let_go) & (t < t_next)
    held = np.array(log.held)[after]
    box = np.array(log.box_pos)[after]
    i_move = np.searchsorted(t, t_move)
    broken = np.flatnonzero(~held)
    return {"t_move": t_move, "t_let_go": t_let_go, "window_s": t_next - t_let_go,
            "held_throughout": bool(held.all()), "held_for_s": float((t[after][broken[0]] if len(broken) else t_next)
                                                                     - t_let_go),
            "min_height_m": float(np.min(box[:, 2]) - TABLE_TOP_BOX_Z),
            "drift_m": float(np.max(np.linalg.norm(box - box[0], axis=1))),
            "moved_y_m": float(box[0, 1] - np.array(log.box_pos)[i_move, 1])}


def test_the_person_lets_go_at_the_end_of_the_move(scripted_run):
    log, m = scripted_run
    assert [e["what"] for e in m["events"]] == ["person moves the box 10 cm left", "person lets go of the box",
                                                "person moves the box out of reach"]
    h = hold_after_the_let_go(log, m)
    assert h["t_let_go"] == pytest.approx(h["t_move"] + 2.0, abs=0.011)     # the 2 s path's end
    t = np.array(log.t)
    person, attached = np.array(log.person), np.array(log.attached)
    during = (t > h["t_move"] + 0.01) & (t < h["t_let_go"] - 0.01)
    assert person[during].all() and not np.array(log.held)[during].any()   # the person's time is not the robot's
    after = (t > h["t_let_go"]) & (t < h["t_let_go"] + h["window_s"] - 0.01)
    assert not person[after].any() and not attached[after].any()           # let go: nothing but contacts on the box
    assert h["moved_y_m"] > 0.06                                             # the person did move it (spring lag)


def test_person_moves_the_box_then_the_robot_alone_holds_it(scripted_run):
    log, m = scripted_run
    t = np.array(log.t)
    phase = np.array(log.phase)
    h = hold_after_the_let_go(log, m)
    assert np.all(phase[(t > h["t_move"]) & (t < h["t_let_go"] + h["window_s"])] == "hold")   # the hands follow
    # from the let-go on the robot alone holds it (MuJoCo contacts) where the person left it, >= 8 cm up
    assert h["window_s"] > 2.9 and h["held_throughout"], h
    assert h["min_height_m"] > 0.08, h
    assert h["drift_m"] < 0.02, h


def check_released_and_standing(log, m, t_away):
    """After the person takes the box out of reach at t_away: the robot releases it and stands."""
    t = np.array(log.t)
    phase = np.array(log.phase)
    # out of reach: released, back at the standing posture within 3 s of the release
    t_release = t[(phase == "release") & (t > t_away)][0]
    hands = np.array(log.cmd_hands)
    dev = np.max(np.linalg.norm(hands - hands[0], axis=2), axis=1)  # from the standing hand positions
    back = t[(t > t_release) & (dev < 0.01)]
    assert len(back) and back[0] - t_release <= 3.0, back[:1] - t_release
    # no lunge after the box: the commanded bow does not grow after the release (it grew to 0.4 rad); it
    # is what following the person bowed it, at most max_bow (0.2 rad forward, plus a sideways lean)
    bow = np.array(log.cmd_tilt)
    at_release = bow[np.searchsorted(t, t_release)]
    assert at_release < 0.25, at_release
    assert np.max(bow[t > t_release]) < at_release + 0.05, (np.max(bow[t > t_release]), at_release)
    assert phase[-1] == "idle" and m["box_taken_by_person"]                 # the person keeps it
    assert not m["fell"] and min(log.base_z) > 0.5
    assert m["max_tilt_error_rad"] < 0.2  # the base tilts as commanded (the IK bows the pelvis), no more


def test_person_takes_the_box_out_of_reach_after_the_move_then_the_robot_stands(scripted_run):
    log, m = scripted_run
    assert m["events"][-1]["what"] == "person moves the box out of reach"
    check_released_and_standing(log, m, m["events"][-1]["t"])


def test_person_takes_the_held_box_out_of_reach_then_the_robot_stands():
    # 3 s into the hold a person grips the box, takes it 35 cm forward in 4 s and keeps it
    log, m = grasp.run(15.0, script=False, moves=[("hold", 3.0, (0.35, 0.0, 0.0), 4.0, True)])
    assert len(m["events"]) == 1 and m["events"][0]["what"].startswith("person takes the box away")
    check_released_and_standing(log, m, m["events"][0]["t"])


def test_a_squeeze_too_low_to_hold_is_seen_after_the_person_lets_go(blind_squeeze):
    # the behaviour broken: F_d 2 N instead of 15 N, so friction holds at most 2 mu F_d = 4 N of the 0.5 kg
    # box's 4.9 N, and no slip detection to raise it; the person's move and let-go as in the demo. The check
    # of the demo's test must say so.
    blind_squeeze(2.0)
    log, m = grasp.run(15.0)     # the lift waits up to 2 s for the squeeze it never gets
    assert "hold" in log.phase                                 # the controller believes it holds the box ...
    h = hold_after_the_let_go(log, m)
    assert h["window_s"] > 2.0, h
    assert not h["held_throughout"] and h["held_for_s"] < 0.1, h     # ... the physics says it does not
    assert h["min_height_m"] < 0.01, h                               # the box is on the table
    assert m["success"] is False and m["failure_mode"] == "not_lifted", m


def test_pushed_while_holding_keeps_the_box_and_stays_up():
    # 30 N for 0.1 s (3 N.s) sideways at the pelvis, 2 s into the hold
    log, m = grasp.run(12.0, script=False, pushes=[(8.0, "root_link", (0.0, 30.0, 0.0), 0.1)])
    t = np.array(log.t)
    phase = np.array(log.phase)
    after = t > 8.0
    assert np.all(phase[after] == "hold")
    assert np.all(np.array(log.box_pos)[after, 2] - TABLE_TOP_BOX_Z > 0.07)
    assert not m["fell"] and min(log.base_z) > 0.5
    assert m["max_tilt_error_rad"] < 0.2


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["left", "right"])
def test_box_moved_15_cm_during_the_reach_is_still_grasped(side):
    # 0.3 s into the approach a person slides the box 15 cm sideways on the table (0.8 s), then lets go
    delta = (0.0, 0.15 * side, 0.0)
    log, m = grasp.run(13.0, script=False, moves=[("approach", 0.3, delta, 0.8)])
    t = np.array(log.t)
    phase = np.array(log.phase)
    box = np.array(log.box_pos)
    assert len(m["events"]) == 2 and m["events"][0]["what"].startswith("person moves the box")
    t_move = m["events"][0]["t"]
    assert m["events"][1] == {"t": pytest.approx(t_move + 0.8, abs=0.011), "what": "person lets go of the box"}
    assert phase[np.searchsorted(t, t_move)] == "approach"  # the move happens during the reach
    # the hands follow: approach -> grasp -> lift -> hold without giving up (no stand / release)
    after = phase[t >= t_move]
    assert "idle" not in after and "release" not in after
    assert "hold" in after
    first_grasp = np.argmax(phase == "grasp")
    assert side * (box[first_grasp, 1] - box[0, 1]) > 0.13  # grasped at the new place
    # ... and hold it: lifted >= 8 cm, squeeze within 20 % of F_d, no slip over the last 3 s
    assert m["box_lift_while_held_m"] >= 0.08, m
    assert box[-1, 2] - TABLE_TOP_BOX_Z >= 0.08
    assert abs(box[-1, 1] - box[0, 1]) > 0.12
    assert m["squeeze_measured_N"] == pytest.approx(m["squeeze_desired_N"], rel=0.2), m
    hb = np.array(log.hand_box)
    late = (phase == "hold") & (t > t[-1] - 3.0)
    assert late.sum() > 100
    assert np.max(np.linalg.norm(hb[late] - hb[late][0], axis=1)) < 0.01
    assert np.all(np.linalg.norm(hb[late][:, :2], axis=1) < 0.05)  # the box between the hands
    assert not m["fell"] and min(log.base_z) > 0.5
    assert m["sim_self_contact_ticks"] == 0
    assert np.all(np.isfinite(np.array(log.q_cmd)))
