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


def test_person_moves_the_box_then_takes_it_out_of_reach():
    log, m = grasp.run(21.0)
    t = np.array(log.t)
    phase = np.array(log.phase)
    assert [e["what"] for e in m["events"]] == ["person moves the box 10 cm left", "person moves the box out of reach"]
    t_move, t_away = m["events"][0]["t"], m["events"][1]["t"]
    # the hands follow the 10 cm move and keep the box
    follow = (t > t_move + 3.0) & (t < t_away)
    assert np.all(phase[follow] == "hold")
    assert np.all(np.array(log.box_pos)[follow, 2] - TABLE_TOP_BOX_Z > 0.08)
    # out of reach: released, back at the standing posture within 3 s of the release
    t_release = t[(phase == "release") & (t > t_away)][0]
    hands = np.array(log.cmd_hands)
    dev = np.max(np.linalg.norm(hands - hands[0], axis=2), axis=1)  # from the standing hand positions
    back = t[(t > t_release) & (dev < 0.01)]
    assert len(back) and back[0] - t_release <= 3.0, back[:1] - t_release
    # no lunge after the box: the commanded bow stays small after the release (it was 0.4 rad)
    assert np.max(np.array(log.cmd_tilt)[t > t_release]) < 0.2
    assert phase[-1] == "idle"
    assert not m["fell"] and min(log.base_z) > 0.5
    assert m["max_tilt_error_rad"] < 0.2  # the base tilts as commanded (the IK bows the pelvis), no more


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
    assert len(m["events"]) == 1 and m["events"][0]["what"].startswith("person moves the box")
    t_move = m["events"][0]["t"]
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
