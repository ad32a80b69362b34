"""Walk-to-grasp (issue 15 part 1): the box out of reach, the robot walks to a stance in front of it (walk-DS),
stops, grasps and lifts it, then carries it to a second table. Success read from MuJoCo only: the base's travel,
the box's height and the pick table's force on it. The pick has a twin with the behaviour broken (no walking
speed: it cannot get there) that fails the same check; carrying it to the drop table is not achieved yet (strict
xfail with the measured reason)."""
import functools

import numpy as np
import pytest

from dshumanoid.scenarios import walk_to_grasp as wtg

STRAIGHT = wtg.Layout(distance=0.8, bearing=0.0)   # 0.8 m ahead: 0.5 m beyond the grasp scenario's reach


@functools.lru_cache(maxsize=None)
def pick(speed_limits=None):
    settings = {} if speed_limits is None else {"walk_speed_limits": np.array(speed_limits)}
    return wtg.run(STRAIGHT, duration=14.0, **settings)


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


@pytest.mark.xfail(strict=True, reason="measured: picked at 11 s, then carried while walking the box slides out of "
                   "the grip (6 cm in the left hand's frame in MuJoCo over ~8 s of walking at up to 0.12 m/s with a "
                   "turn, at the 40 N squeeze limit) and is dropped before the drop table (docs/walking.md)")
def test_carries_the_box_to_the_drop_table_and_sets_it_down():
    _, m = wtg.run(wtg.Layout(distance=0.8, bearing=0.0), duration=50.0)
    assert m["success"] and m["place_error_m"] <= wtg.PLACE_TOL_M, m
