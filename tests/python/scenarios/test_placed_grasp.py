"""The grasp on the controller architecture, with robots placed anywhere: one iCub at (2, 1) m
yawed 90 degrees, and two iCubs facing each other 1.2 m apart in one world, each with its own
controller and box. Success from MuJoCo's ground truth: the box lifted >= 8 cm and still up at
the end (held by the squeeze alone: no actor, weld or mocap in these runs), each hand pushing on it
within 10 % of F_d (contact forces), no self-collision, no fall."""
import math

import pytest

from dshumanoid.scenarios.placed_grasp import run_placed_grasps
from dshumanoid.sim.world import RobotPlacement

LIFT = 0.08  # [m]


def check_grasped(r):
    assert {"approach", "grasp", "lift", "hold"} <= set(r["phases"]), r["phases"]
    # each hand's push on the box (MuJoCo contact forces) within 10 % of F_d during Hold
    assert r["squeeze_N"] is not None
    for f in r["squeeze_N"]:
        assert f == pytest.approx(r["squeeze_desired_N"], rel=0.10), r
    assert r["max_rise_m"] >= LIFT, r
    assert r["final_rise_m"] >= LIFT, r           # still held at the end
    assert r["self_contact_ticks"] == 0, r
    assert r["min_base_z_m"] > 0.5, r               # standing (root_link ~0.60 m)


def test_grasp_with_the_robot_placed_at_2_1_and_yawed_90_degrees():
    out = run_placed_grasps([RobotPlacement("icub", "", (2.0, 1.0), math.pi / 2)], duration=14.0)
    check_grasped(out["icub"])


def test_two_icubs_facing_each_other_each_grasp_their_own_box():
    out = run_placed_grasps([RobotPlacement("a", "a/", (-0.6, 0.0), 0.0),
                             RobotPlacement("b", "b/", (0.6, 0.0), math.pi)], duration=20.0)
    for name in ("a", "b"):
        check_grasped(out[name])
    print(out["stats"].summary())
