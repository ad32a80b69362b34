"""Walking in MuJoCo (issue 14 part 3), success read from the physics: the base's tilt and height
(MuJoCo's root_link), the feet's floor contacts (MuJoCo's contact forces) and the base's travel,
never the controller's state. Each behaviour test has a twin that breaks the behaviour it claims
and checks that the same check then fails."""
import functools

import numpy as np
import pytest

from dshumanoid.scenarios import walk

IN_PLACE = ((0.5, (0.0, 0.0, 0.0)),)
MIN_STEPS_10_S = 15          # 2.5 steps/s at 0.4 s, less the start: 23 measured
MIN_SINGLE_SUPPORT_S = 2.0   # each foot alone on the floor (3.1 / 3.4 s measured; 1.3 / 1.9 without lift)


@functools.lru_cache(maxsize=None)
def stepping_in_place(**settings):
    return walk.run(10.5, commands=IN_PLACE, **settings)


def test_stepping_in_place_10_s_without_falling():
    log, m = stepping_in_place()
    assert m["duration_s"] >= 10.5 - 1e-6 and not m["fell"], m
    assert m["max_tilt_rad"] < walk.TILT_MAX_RAD and m["min_base_z_m"] > walk.BASE_MIN_Z_M, m
    # both feet alternate on the floor: single-support phases of each foot (MuJoCo's contacts)
    assert m["steps"] >= MIN_STEPS_10_S, m["steps"]
    assert m["left_single_support_s"] >= MIN_SINGLE_SUPPORT_S, m
    assert m["right_single_support_s"] >= MIN_SINGLE_SUPPORT_S, m
    assert m["distance_m"] < 0.1, f"stepping in place drifted {m['distance_m']:.3f} m"


def test_without_the_lift_stepping_in_place_does_not_alternate_the_feet():
    # the behaviour broken: swing_height 0, the feet are never lifted; the check above must say so
    log, m = stepping_in_place(swing_height=0.0)
    assert m["steps"] < MIN_STEPS_10_S or min(m["left_single_support_s"], m["right_single_support_s"]) < \
        MIN_SINGLE_SUPPORT_S, m


FORWARD = ((0.5, (0.0, 0.0, 0.0)), (2.0, (0.1, 0.0, 0.0)), (8.0, None))
FORWARD_S = 18.0
STAND_S = 3.0


def forward_then_stop(**settings):
    log, m = walk.run(FORWARD_S, commands=FORWARD, **settings)
    t = np.asarray(log.t)
    base = np.asarray(log.base)
    contact = np.asarray(log.contact, bool)
    last = t >= t[-1] - STAND_S
    speed = np.linalg.norm(np.diff(base[last, :2], axis=0), axis=1) / np.diff(t[last])
    return m, {"travel_x_m": float(base[-1, 0] - base[0, 0]),
               "both_feet_down_last_3_s": bool(contact[last].all()),
               "base_speed_last_3_s_mps": float(speed.mean())}


def test_walks_forward_at_0_1_mps_for_half_a_metre_then_stops_and_stands():
    m, s = forward_then_stop()
    assert not m["fell"] and m["duration_s"] >= FORWARD_S - 1e-6, m
    assert s["travel_x_m"] >= 0.5, s
    assert abs(m["travel_m"][1]) < 0.1, m["travel_m"]
    assert s["both_feet_down_last_3_s"] and s["base_speed_last_3_s_mps"] < 0.02, s


def test_without_forward_steps_it_does_not_walk_half_a_metre():
    # the behaviour broken: the requested velocity saturated at zero; the travel check must fail
    m, s = forward_then_stop(walk_speed_limits=np.zeros(3))
    assert s["travel_x_m"] < 0.5, s


PUSH_NS = 5.0          # 50 N for 0.1 s at the pelvis
PUSHES = {f"{side}-at-{t:.1f}s": (t, sign) for t in (5.0, 5.1, 5.2, 5.3)
          for side, sign in (("left", 1.0), ("right", -1.0))}


@functools.lru_cache(maxsize=None)
def pushed(case: str, **settings):
    t, sign = PUSHES[case]
    return walk.run(10.0, commands=IN_PLACE, pushes=((t, (0.0, sign * PUSH_NS / 0.1, 0.0), 0.1),), **settings)[1]


# measured (feedback on): these fall; with the feedback off the robot falls after every right push and
# after the left one at 5.3 s, and survives the left ones at 5.0-5.2 s
NOT_SURVIVED = {"right-at-5.1s": "fell at 7.67 s (tilt > 0.3 rad)", "left-at-5.2s": "fell at 6.43 s",
                "left-at-5.3s": "fell at 6.42 s"}


@pytest.mark.parametrize("case", [c if c not in NOT_SURVIVED else
                                  pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=NOT_SURVIVED[c]))
                                  for c in PUSHES])
def test_a_5_Ns_sideways_push_while_stepping_is_survived(case):
    m = pushed(case)
    assert not m["fell"] and m["duration_s"] >= 10.0 - 1e-6, m


@pytest.mark.parametrize("case", ["right-at-5.0s", "right-at-5.2s", "right-at-5.3s"])
def test_without_footstep_feedback_a_push_it_survives_is_not_survived(case):
    # the behaviour broken: no time-projection footstep feedback; the check above must fail (for the
    # left pushes at 5.0-5.1 s it does not: the robot survives those without stepping on the error)
    m = pushed(case, footstep_feedback=False)
    assert m["fell"], m


TURN = ((0.5, (0.0, 0.0, 0.0)), (2.0, (0.0, 0.0, 0.5)), (10.0, None))


def test_turns_in_place_at_half_a_radian_per_second():
    # measured: 4.04 rad turned (MuJoCo's facing direction), 29 steps, tilt <= 0.096 rad, drift 1.5 cm
    log, m = walk.run(16.0, commands=TURN)
    assert not m["fell"] and m["duration_s"] >= 16.0 - 1e-6, m
    assert m["turned_rad"] > 3.0 and m["distance_m"] < 0.1, m


def test_without_a_yaw_rate_it_does_not_turn():
    # the behaviour broken: the yaw rate saturated at zero; the turn check must fail
    log, m = walk.run(16.0, commands=TURN, walk_speed_limits=np.array([0.3, 0.3, 0.0]))
    assert m["turned_rad"] < 3.0, m
