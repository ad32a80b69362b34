"""The approach starts from outside the object (issue 13 part 4): a box standing against a resting
hand is reached through pre-grasp points clear of it and grasped without being shoved, read from
the physics (the box's pose in MuJoCo)."""
import numpy as np

from dshumanoid.scenarios import grasp
from dshumanoid.sim.backend import MujocoBackend

SIZE = (0.12, 0.20, 0.12)
SHOVE_MAX_M = 0.02


def box_at(y: float) -> tuple[float, float, float]:
    return (0.31, y, grasp.TABLE_HEIGHT + SIZE[2] / 2)


def touches_a_hand(y: float) -> bool:
    backend = MujocoBackend(grasp.make_scene(box_at(y), size=SIZE))
    return bool(grasp.PhysicalProbe(backend).read()["on_robot"])


def first_contact_y(lo: float = 0.0, hi: float = 0.10, tol: float = 5e-4) -> float:
    """The smallest y [m] at which the box, moved left, touches the left resting hand (bisection)."""
    assert not touches_a_hand(lo) and touches_a_hand(hi)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if touches_a_hand(mid) else (mid, hi)
    return hi


def test_a_box_against_the_left_hand_is_grasped_without_being_shoved():
    y = first_contact_y()
    log, m = grasp.run(9.0, script=False, box_pos=box_at(y), box_size=SIZE)
    assert m["box_touches_robot_at_start"], "placed against the hand"
    box = np.array(log.box_pos)
    phase = np.array(log.phase)
    closing = np.flatnonzero(phase == "grasp")
    assert closing.size, set(log.phase)
    shove = np.linalg.norm(box[: closing[0], :2] - box[0, :2], axis=1).max()
    assert shove <= SHOVE_MAX_M, f"shoved {100 * shove:.1f} cm before the hands closed"
    assert m["success"] is True, m
