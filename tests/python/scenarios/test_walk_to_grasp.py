"""Walk-to-grasp (issue 15 part 1): the box out of reach, the robot walks to a stance in front of it (walk-DS),
stops, grasps and lifts it, then carries it to a second table and sets it down. Success read from MuJoCo only:
the base's travel, the box's height and the tables' forces on it. Each has a twin with the behaviour broken (no
walking speed: it cannot get to the box; Place at 1 mm/s: the box is never set down; Place straight down where a
walk stopped short: the box is left on the table's edge; Place without turning a box tilted in the grip level: it
lands on its edge and falls) that fails the same check."""
import functools

import numpy as np
import pytest

from dshumanoid.scenarios import walk_to_grasp as wtg

STRAIGHT = wtg.Layout(distance=0.8, bearing=0.0)   # 0.8 m ahead: 0.5 m beyond the grasp scenario's reach


@functools.lru_cache(maxsize=None)
def pick(speed_limits=None):
    settings = {} if speed_limits is None else {"walk_speed_limits": np.array(speed_limits)}
    return wtg.run(STRAIGHT, duration=18.0, **settings)


def _picked_after_walking(log):
    """(picked, base travel [m] before the pick), from MuJoCo."""
    box = np.asarray(log.box)
    rest = wtg.TABLE_HEIGHT + wtg.BOX_SIZE[2] / 2
    lifted = (box[:, 2] > rest + wtg.LIFT_CLEAR_M) & (np.asarray(log.on_pick) < 0.5)
    if not lifted.any():
        return False, float(np.linalg.norm(np.asarray(log.base)[-1, :2] - np.asarray(log.base)[0, :2]))
    k = int(np.argmax(lifted))
    return True, float(np.linalg.norm(np.asarray(log.base)[k, :2] - np.asarray(log.base)[0, :2]))


def test_walks_to_a_box_out_of_reach_and_lifts_it():
    log, m = pick()
    assert not m["fell"], m
    picked, travel = _picked_after_walking(log)
    assert picked, "the box never rose clear of the pick table"
    assert travel >= 0.3, f"picked after {travel:.2f} m of walking: it was out of reach at the start"
    assert not any(log.touching_robot[:100]), "the box touched the robot at the start"


def test_without_walking_speed_it_does_not_get_to_the_box():
    # the behaviour broken: the walking speed limits 0, so the walk-DS's requests saturate to nothing
    log, m = pick(speed_limits=(0.0, 0.0, 1.0))
    picked, travel = _picked_after_walking(log)
    assert not picked and travel < 0.1, (picked, travel)


@functools.lru_cache(maxsize=None)
def mission(place_speed=None):
    settings = {} if place_speed is None else {"place_speed": place_speed}
    return wtg.run(STRAIGHT, duration=60.0, **settings)


def test_carries_the_box_to_the_drop_table_and_sets_it_down():
    log, m = mission()
    assert m["success"] and m["failure_mode"] == "", m
    # from MuJoCo: resting on the drop table near the drop point, out of the hands, the robot up
    assert m["place_error_m"] <= wtg.PLACE_TOL_M and m["placed"] and not m["box_touches_robot_at_end"], m
    assert m["set_down"], "let fall onto the table, not set down"
    assert not m["fell"] and not m["box_dropped"], m
    # carried: off both tables while the robot walked from the pick to the drop
    box, base = np.asarray(log.box), np.asarray(log.base)
    off = (np.asarray(log.on_pick) < 0.5) & (np.asarray(log.on_drop) < 0.5) & (box[:, 2] > 0.55)
    k = np.flatnonzero(off)
    assert len(k) and np.linalg.norm(base[k[-1], :2] - base[k[0], :2]) >= 0.5, "not carried 0.5 m"
    assert [s for _, s in m["mission_events"]][-1] == "done", m["mission_events"]
    # the controller's own account: it let go once, on the drop table's support
    assert m["release_reasons"] == "set_down", m["releases"]


def test_without_setting_it_down_the_box_stays_in_the_hands():
    # the behaviour broken: Place goes down at 1 mm/s, so the hands never bring the box to the table (it is let go
    # above it, or kept)
    log, m = mission(place_speed=0.001)
    assert not m["success"] and m["failure_mode"] in ("not_placed", "still_held", "not_set_down"), m


@functools.lru_cache(maxsize=None)
def campaign_trial(trial: int, **settings):
    """Trial `trial` of the campaign at seed 7 (its layout and person's move), 100 s."""
    from dshumanoid.campaign.runner import trial_seed
    return wtg.run(wtg.draw_layout(trial_seed(7, trial)), duration=100.0, **settings)


# trial 14: after a 3 m carry the walk stops with the box short of the drop point (its 5 cm arrive radius, the stop and
# the odometry), its centre near the drop table's near edge (0.08 m short of the point)
SHORT_STOP = 14
# trial 32: the carry's jolts leave the box tilted 0.72 rad in the grip at the drop table
TILTED_IN_THE_GRIP = 32
# both at the turn limit they were found with: at the scenario's 0.2 rad/s (session 20) trial 14 stops elsewhere and
# trial 32 reaches the drop table after the tests' 100 s
FOUND_AT = dict(walk_speed_limits=(0.15, 0.05, 0.3))


def test_a_walk_stopped_short_of_the_drop_point_sets_the_box_down_on_it():
    log, m = campaign_trial(SHORT_STOP, **FOUND_AT)
    assert m["success"], m
    assert m["place_error_m"] <= 0.04, f"{m['place_error_m']:.3f} m from the drop point (MuJoCo)"
    assert m["max_box_tilt_rad"] < 0.5 and not m["box_dropped"], m


def test_set_down_straight_below_where_the_walk_stopped_the_box_is_left_on_the_tables_edge():
    # the behaviour broken: place_reach 0, so Place goes straight down where the walk left the box
    log, m = campaign_trial(SHORT_STOP, place_reach=0.0, **FOUND_AT)
    assert not m["success"] and m["failure_mode"] in ("dropped", "not_placed", "missed_drop"), m


def test_a_box_tilted_in_the_grip_is_turned_level_and_set_down():
    log, m = campaign_trial(TILTED_IN_THE_GRIP, **FOUND_AT)
    assert m["success"], m
    # turned back: as the drop table first carries half its weight in Place, the box tilted less than half as much
    # as when Place began (0.72 rad; measured 0.29: it tilts again in the descent); its low edge had rested on the
    # table walking in, so the landing is read in Place only
    mission = np.asarray(log.mission)
    begin = int(np.argmax(mission == "place"))
    on_table = (np.asarray(log.on_drop) > 0.5 * wtg.BOX_MASS * 9.81) & (mission == "place")
    k = np.flatnonzero(on_table)
    assert log.box_tilt[begin] > 0.5, f"tilted {log.box_tilt[begin]:.2f} rad in the grip as Place began: not the case"
    assert len(k) and log.box_tilt[k[0]] < 0.5 * log.box_tilt[begin], \
        f"set down {log.box_tilt[k[0]] if len(k) else np.nan:.2f} rad tilted (Place began at {log.box_tilt[begin]:.2f})"


def test_set_down_tilted_the_box_lands_on_its_edge_and_falls():
    # the behaviour broken: place_level_rate 0, so Place lowers the box as tilted as the carry left it
    log, m = campaign_trial(TILTED_IN_THE_GRIP, place_level_rate=0.0, **FOUND_AT)
    assert not m["success"] and m["box_dropped"], m


class _FakeController:
    """What the mission reads and requests: info(), world_transform, request_walk_to."""

    def __init__(self):
        self.world_transform = np.eye(4)
        self.walks = []
        self.heading = 0.0      # the robot's [rad], controller world
        self.com = np.zeros(3)  # [m], controller world

    def info(self):
        return {"measured_com": self.com, "forward": np.array([np.cos(self.heading), np.sin(self.heading), 0.0])}

    def request_walk_to(self, x, y, heading, **kw):
        self.walks.append((x, y, heading))


def test_a_leg_after_a_turn_in_place_keeps_its_place_when_the_stop_moves_the_controllers_world():
    ctrl = _FakeController()
    mission = wtg.Mission(ctrl, STRAIGHT, reach_com_m=0.3)
    mission._walk_to(0.0, np.array([0.0, 1.0]), 1.0)      # to the left: turned to first, the leg kept
    assert len(ctrl.walks) == 1 and ctrl.walks[0][:2] == (0.0, 0.0)
    # the stop after the turn relocalises: the controller's world turned 0.2 rad and shifted
    c, s = np.cos(0.2), np.sin(0.2)
    ctrl.world_transform = np.array([[c, -s, 0, 0.3], [s, c, 0, -0.1], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    ctrl.heading, ctrl.com = np.pi / 2 + 0.2, np.array([0.3, -0.1, 0.0])   # turned toward the leg, in place
    stood = {"locomotion": "stand", "walk_command_mode": "walk_to", "walk_arrived": True}
    assert not mission._arrived(2.0, stood)                 # the kept leg starts instead
    x, y, h = ctrl.walks[1]
    np.testing.assert_allclose([x, y], [0.3 - s, -0.1 + c], atol=1e-12)   # the same place, in the moved world
    assert h == pytest.approx(1.2)


def test_a_box_moved_along_its_table_is_approached_from_in_front_of_the_table():
    ctrl = _FakeController()
    mission = wtg.Mission(ctrl, STRAIGHT, reach_com_m=0.3)
    ahead = np.array([1.0, 0.0, 0.0, 0.0])          # the box's axis along +x (w, x, y, z)
    stance_x = 0.8 - (0.3 + wtg.STANCE_BACK_M)
    # the box straight ahead: walked to its stance directly
    mission._approach(0.0, np.array([0.8, 0.0, 0.8]), ahead, np.zeros(2))
    assert ctrl.walks[-1][:2] == pytest.approx((stance_x, 0.0)) and mission.pending == []
    # moved 0.6 m along its table while the robot stood 0.1 m behind the old stance: a turn in place toward a
    # point PRE_STANCE_M behind the new stance, a walk there (clear of the table's edge), then the walk in
    ctrl.com = np.array([stance_x - 0.1, 0.0, 0.0])
    mission._approach(1.0, np.array([0.8, 0.6, 0.8]), ahead, ctrl.com[:2])
    pre = np.array([stance_x - wtg.PRE_STANCE_M, 0.6])
    assert ctrl.walks[-1][:2] == pytest.approx(tuple(ctrl.com[:2]))
    assert ctrl.walks[-1][2] == pytest.approx(np.arctan2(*(pre - ctrl.com[:2])[::-1]))
    legs = [mission._controller(*leg) for leg in mission.pending]
    assert [tuple(p) for p, _ in legs] == [pytest.approx(tuple(pre)), pytest.approx((stance_x, 0.6))]
    assert [h for _, h in legs] == [pytest.approx(0.0), pytest.approx(0.0)]   # both facing the table


def test_with_the_box_it_stops_and_turns_in_place_toward_the_drop_table_behind_it():
    # walked backward, sideways and turning at once toward a drop table behind it, the robot fell carrying the box
    ctrl = _FakeController()
    ctrl.stops = 0
    ctrl.request_stop = lambda: setattr(ctrl, "stops", ctrl.stops + 1)
    layout = wtg.Layout(distance=0.8, bearing=0.0, drop_distance=1.2, drop_bearing=np.pi)   # drop point behind
    mission = wtg.Mission(ctrl, layout, reach_com_m=0.3)
    mission._enter(0.0, "retreat")
    held = {**ctrl.info(), "phase": "hold", "locomotion": "walk",
            "object": {"pos": np.array([0.3, 0.0, 0.8]), "quat": np.array([1.0, 0.0, 0.0, 0.0])}}
    mission.update(wtg.RETREAT[1], held)
    assert ctrl.stops == 1 and mission.state == "settle" and ctrl.walks == []
    mission.update(wtg.RETREAT[1] + 0.5, {**held, "locomotion": "stop"})
    assert ctrl.walks == [], "walked before standing again"
    t = wtg.RETREAT[1] + wtg.SETTLE_S
    mission.update(t, {**held, "locomotion": "stand"})
    assert mission.state == "to_drop" and len(ctrl.walks) == 1
    x, y, h = ctrl.walks[0]
    assert (x, y) == pytest.approx((0.0, 0.0)) and abs(abs(h) - np.pi) < 0.05, "not a turn in place toward the table"
    (leg, heading), = mission.pending
    # the walk after the turn: the box (0.3 m ahead of the CoM) over the drop point, facing it
    assert leg == pytest.approx((-1.2 + 0.3, 0.0), abs=1e-9) and abs(abs(heading) - np.pi) < 1e-9


def test_it_steps_away_from_the_drop_table_once_the_hands_have_drawn_back_from_the_box():
    ctrl = _FakeController()
    ctrl.backs = []
    ctrl.request_walk = lambda vx, vy, w: ctrl.backs.append(vx)
    mission = wtg.Mission(ctrl, STRAIGHT, reach_com_m=0.3)
    mission._enter(0.0, "place")
    box = {"pos": np.array([0.3, 0.0, 0.8]), "quat": np.array([1.0, 0, 0, 0])}
    at_box = np.array([[0.3, 0.15, 0.8], [0.3, -0.15, 0.8]])     # let go, the hands still beside it
    i = {**ctrl.info(), "phase": "idle", "locomotion": "stand", "object": box, "measured_hand_pos": at_box}
    mission.update(1.0, i)
    assert ctrl.backs == [] and mission.state == "place", "stepped back with a hand beside the box"
    mission.update(1.5, {**i, "measured_hand_pos": at_box + [[-0.2, 0.0, -0.2], [0.0, 0.0, 0.0]]})
    assert ctrl.backs == [], "stepped back with the right hand beside the box"
    mission.update(2.0, {**i, "measured_hand_pos": at_box + [[-0.2, 0.0, -0.2], [-0.2, 0.0, -0.2]]})
    assert ctrl.backs == [wtg.WALK_AWAY[0]] and mission.state == "walk_away"
    # hands that never draw back: stepped away after HANDS_CLEAR[1] all the same
    mission._enter(0.0, "place")
    mission.let_go = None
    mission.update(1.0, i)
    mission.update(1.0 + wtg.HANDS_CLEAR[1], i)
    assert len(ctrl.backs) == 2
