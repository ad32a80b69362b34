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


def test_standing_without_stepping_fails_the_stepping_check():
    # the behaviour broken: no walk requested, the robot stands; the check above must say so. (swing_height 0
    # no longer breaks it: with the IK's collision rows the sway alone unloads and lifts each foot 3.5-4 cm in
    # turn, 22 steps in 10 s, measured; without the rows that run fell at ~6 s, which is what failed the check)
    log, m = walk.run(10.5, commands=())
    assert not m["fell"], m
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


# measured: all 8 survive (5 of 8 before the 3 cm lift, the landing correction and the damper)
@pytest.mark.parametrize("case", list(PUSHES))
def test_a_5_Ns_sideways_push_while_stepping_is_survived(case):
    m = pushed(case)
    assert not m["fell"] and m["duration_s"] >= 10.0 - 1e-6, m


def test_the_footstep_feedback_keeps_the_robot_upright_after_a_7_5_Ns_push():
    # 5 and 7.5 N.s sideways pushes are now survived with the feedback off too; what the feedback still
    # does is to step under the push: the peak tilt after a 7.5 N.s push to the right at 5.0 s is 0.085 rad
    # with it and 0.202 rad without (measured); the twin is the run without it. Both with the trunk upright
    # against the tilt off (trunk_tilt_gain 0): it holds the base within 0.034 rad either way
    push = ((5.0, (0.0, -75.0, 0.0), 0.1),)
    on = walk.run(10.0, commands=IN_PLACE, pushes=push, trunk_tilt_gain=0.0)[1]
    off = walk.run(10.0, commands=IN_PLACE, pushes=push, footstep_feedback=False, trunk_tilt_gain=0.0)[1]
    assert not on["fell"] and on["duration_s"] >= 10.0 - 1e-6, on
    assert on["max_tilt_rad"] < 0.75 * off["max_tilt_rad"], (on["max_tilt_rad"], off["max_tilt_rad"])


@functools.lru_cache(maxsize=None)
def pushed_into_a_self_collision(**settings):
    # a 10 N.s push to the right at 5.0 s while stepping in place: the IK's result meets a self-collision
    return walk.run(10.0, commands=IN_PLACE, pushes=((5.0, (0.0, -100.0, 0.0), 0.1),), **settings)


def test_a_10_Ns_push_into_a_self_collision_is_survived_holding_only_the_colliding_chain():
    # the IK's own collision rows off (ik_collision_distance 0): the hold is the fallback behind them
    log, m = pushed_into_a_self_collision(ik_collision_distance=0.0)
    assert "chains_held" in log.status, "no self-collision met: the case does not test the hold"
    assert not m["fell"] and m["duration_s"] >= 10.0 - 1e-6, m


def test_holding_the_whole_command_at_a_self_collision_while_walking_falls():
    # the behaviour broken: collision_hold_chains False, the whole command held (the legs too) while it collides
    log, m = pushed_into_a_self_collision(collision_hold_chains=False, ik_collision_distance=0.0)
    assert "collision" in log.status and "chains_held" not in log.status and m["fell"], m


def test_with_collision_rows_in_the_ik_the_push_is_survived_without_any_hold():
    # ik_collision_distance (the default 0.02 m): the IK keeps the pairs 5 mm apart itself, so no tick's command
    # meets a collision and the whole-command hold (collision_hold_chains False), which falls without the rows
    # (the test above), is never needed
    log, m = pushed_into_a_self_collision(ik_collision_distance=0.02, collision_hold_chains=False)
    assert set(log.status) == {"tracking"}, sorted(set(log.status))
    assert not m["fell"] and m["duration_s"] >= 10.0 - 1e-6, m


TURN = ((0.5, (0.0, 0.0, 0.0)), (2.0, (0.0, 0.0, 1.0)), (10.0, None))
MIN_TURN_RAD = 6.0  # 8 s at 1 rad/s less the approach (2 1/s) and plus the decay: 8.3 rad measured


def test_turns_in_place_at_one_radian_per_second():
    # measured: 8.32 rad turned (MuJoCo's facing direction), 28 steps, tilt <= 0.082 rad, drift 3 mm
    log, m = walk.run(16.0, commands=TURN)
    assert not m["fell"] and m["duration_s"] >= 16.0 - 1e-6, m
    assert m["turned_rad"] > MIN_TURN_RAD and m["distance_m"] < 0.1, m


def test_without_a_yaw_rate_it_does_not_turn():
    # the behaviour broken: the yaw rate saturated at zero; the turn check must fail
    log, m = walk.run(16.0, commands=TURN, walk_speed_limits=np.array([0.3, 0.3, 0.0]))
    assert m["turned_rad"] < MIN_TURN_RAD, m


# Forward at 0.3 m/s: 13 s here (7 s, ~2 m, after the 4 s approach); the 10 m run is
# `python scripts/walk_quality.py forward-0.3` (docs/walking.md)
FAST = ((0.5, (0.0, 0.0, 0.0)), (2.0, (0.3, 0.0, 0.0)))
FAST_S = 13.0
MAX_RMS_SPEED_ERROR = 0.05  # the bound [m/s]


@functools.lru_cache(maxsize=None)
def fast(**settings):
    return walk.run(FAST_S, commands=FAST, **settings)[1]


def test_walks_forward_at_0_3_mps_with_a_small_speed_error():
    # measured: mean 0.296 m/s, RMS error 0.0096 m/s, tilt <= 0.057 rad, 29 steps
    m = fast()
    assert not m["fell"] and m["duration_s"] >= FAST_S - 1e-6, m
    assert m["rms_speed_error_mps"] <= MAX_RMS_SPEED_ERROR and abs(m["mean_speed_mps"] - 0.3) < 0.03, m


NO_TILT_ANSWERS = dict(com_lead=0.0, trunk_tilt_gain=0.0, swing_level_gain=0.0)


def test_walking_at_0_3_mps_the_trunk_turned_against_the_tilt_keeps_the_base_upright():
    # measured: tilt <= 0.030 rad; 0.057 rad without the trunk and swing foot answers (the twin)
    on, off = fast(), fast(trunk_tilt_gain=0.0, swing_level_gain=0.0)
    assert not on["fell"] and on["max_tilt_rad"] < 0.75 * off["max_tilt_rad"], (on["max_tilt_rad"], off["max_tilt_rad"])


# Forward at 0.4 m/s for 30 s (9.3 m after the approach; the RMS speed error <= 0.05 m/s over 10 m is not
# met: 0.081 m/s measured, `python scripts/walk_quality.py forward-0.4`)
FASTER = ((0.5, (0.0, 0.0, 0.0)), (2.0, (0.4, 0.0, 0.0)))
FASTER_S = 32.0
MIN_FASTER_MPS = 0.33


@functools.lru_cache(maxsize=None)
def faster(**settings):
    return walk.run(FASTER_S, commands=FASTER, walk_speed_limits=np.array([0.4, 0.3, 1.0]), **settings)[1]


def test_walks_forward_at_0_4_mps_for_30_s_without_a_fall():
    # measured: mean 0.358 m/s after the approach, RMS speed error 0.081 m/s, tilt <= 0.096 rad, 77 steps
    m = faster()
    assert not m["fell"] and m["duration_s"] >= FASTER_S - 1e-6, m
    assert m["mean_speed_mps"] >= MIN_FASTER_MPS, m


def test_without_the_com_lead_it_does_not_walk_at_0_4_mps():
    # the behaviour broken: the CoM target on the 3LP's (com_lead 0); measured: the body lags the plan, leans
    # and falls at 7.3 s
    m = faster(com_lead=0.0)
    assert m["fell"] or m["mean_speed_mps"] < MIN_FASTER_MPS, m


def test_without_the_swing_foot_levelled_it_does_not_keep_up_0_4_mps():
    # the behaviour broken: the swing foot's target not turned against the base's tilt (swing_level_gain 0);
    # measured: no fall, but 0.297 m/s and tilt 0.182 rad (the trunk answer alone off: 0.359 m/s, tilt 0.254 rad)
    m = faster(swing_level_gain=0.0)
    assert m["fell"] or m["mean_speed_mps"] < MIN_FASTER_MPS, m


def test_with_the_previous_gait_it_does_not_walk_at_0_3_mps():
    # the behaviour broken: the previous gait, the swing foot lifted 2 cm (it scuffs and lands late), no
    # landing correction (the steps ~1 cm longer than planned), no sideways lift and none of the tilt answers;
    # measured: RMS error 0.092 m/s, mean 0.227 m/s, tilt 0.287 rad
    m = fast(swing_height=0.02, walk_landing_correction_rate=0.0, sideways_lift=0.0, **NO_TILT_ANSWERS)
    assert m["fell"] or m["rms_speed_error_mps"] > MAX_RMS_SPEED_ERROR or abs(m["mean_speed_mps"] - 0.3) >= 0.03, m


# Sideways at 0.15 m/s (the issue's), to either side: 14 s, the speed read from MuJoCo's base over 6-12 s
SIDEWAYS_MPS, SIDEWAYS_S = 0.15, 14.0
MAX_SIDEWAYS_SPEED_ERROR = 0.03  # [m/s]


@functools.lru_cache(maxsize=None)
def sideways(vy: float, **settings):
    log, m = walk.run(SIDEWAYS_S, commands=((0.5, (0.0, 0.0, 0.0)), (2.0, (0.0, vy, 0.0)), (12.0, None)), **settings)
    t, base = np.asarray(log.t), np.asarray(log.base)
    i, j = np.searchsorted(t, 6.0), min(np.searchsorted(t, 12.0), len(t) - 1)
    return m, float((base[j, 1] - base[i, 1]) / (t[j] - t[i])) if j > i else float("nan")


@pytest.mark.parametrize("vy", [SIDEWAYS_MPS, -SIDEWAYS_MPS], ids=["left", "right"])
def test_walks_sideways_at_0_15_mps_to_either_side(vy):
    # measured: 0.141 m/s to the left and 0.164 m/s to the right over 6-12 s, tilt <= 0.098 rad
    m, speed = sideways(vy)
    assert not m["fell"] and m["duration_s"] >= SIDEWAYS_S - 1e-6, m
    assert abs(speed - vy) <= MAX_SIDEWAYS_SPEED_ERROR, (speed, m)


def test_without_the_sideways_lift_it_does_not_walk_sideways_at_0_15_mps():
    # the behaviour broken: the feet lifted 3 cm as walking forward; the body's roll with the step brings the
    # swing sole down on the floor mid-swing (measured: falls at 5.6 s after 0.35 m)
    m, speed = sideways(SIDEWAYS_MPS, sideways_lift=0.0)
    assert m["fell"] or not abs(speed - SIDEWAYS_MPS) <= MAX_SIDEWAYS_SPEED_ERROR, (speed, m)


# A constant 15 N pull forward at the pelvis for 3 s while stepping in place
PULL_N, PULL_START, PULL_S, PULL_RUN_S = 15.0, 4.0, 3.0, 13.0
MIN_PULL_TRAVEL_M = 0.1  # along the pull while it lasts (PULL_MEASURED)


@functools.lru_cache(maxsize=None)
def pulled(**settings):
    log, m = walk.run(PULL_RUN_S, commands=IN_PLACE, pushes=((PULL_START, (PULL_N, 0.0, 0.0), PULL_S),), **settings)
    t, base = np.asarray(log.t), np.asarray(log.base)
    i0, i1 = np.searchsorted(t, PULL_START), min(np.searchsorted(t, PULL_START + PULL_S), len(t) - 1)
    last = t >= t[-1] - 2.0
    return m, {"travel_during_pull_m": float(base[i1, 0] - base[i0, 0]),
               "sideways_m": float(abs(base[-1, 1] - base[i0, 1])),
               "base_speed_last_2_s_mps": float(np.linalg.norm(base[last][-1, :2] - base[last][0, :2]) / 2.0)}


def test_a_15_N_pull_at_the_pelvis_is_walked_along_and_it_stops_after():
    m, s = pulled()
    assert not m["fell"] and m["duration_s"] >= PULL_RUN_S - 1e-6, (m, s)
    assert s["travel_during_pull_m"] >= MIN_PULL_TRAVEL_M and s["sideways_m"] < 0.1, s
    assert s["base_speed_last_2_s_mps"] < 0.02, s


def test_without_stepping_on_it_a_15_N_pull_is_not_walked_along():
    # the behaviour broken: neither the footstep feedback nor the damper (walk_compliance 0) answers the
    # pull, the steps stay in place (measured: falls at 5.5 s; the feedback alone walks along, 0.14 m)
    m, s = pulled(walk_compliance=0.0, footstep_feedback=False)
    assert m["fell"] or s["travel_during_pull_m"] < MIN_PULL_TRAVEL_M, (m, s)
