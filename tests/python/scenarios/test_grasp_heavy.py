"""Heavy and slippery boxes, read from the physics: the hands squeeze the box, not the table it
stands on (a short box's hands rested on the table and the wrists read its friction as the
squeeze); a slip while lifting raises the squeeze to its limit before the box slides out."""
import functools

import numpy as np
import pytest

from dshumanoid.scenarios import grasp

# campaign seed 7 trial 84's box (8.1 cm tall, yawed): its right hand lay on the table for all of Grasp
SHORT_BOX = dict(box_size=(0.124, 0.165, 0.081), box_mass=2.94, box_friction=0.6, box_yaw=-0.164,
                 box_pos=(0.313, 0.010, grasp.TABLE_HEIGHT + 0.081 / 2))


def test_a_heavy_slippery_box_is_lifted_to_the_lift_height():
    # 2 kg at friction 0.3: 2 x 0.3 x 40 N = 24 N of its 19.6 N. F_d x1.25 per cm of slip reached only
    # 36.6 N after ~4 cm of the hands sliding up it: lifted 6.6 cm, not_lifted (main at 151e290)
    log, m = grasp.run(10.0, script=False, box_mass=2.0, box_friction=0.3)
    assert m["success"] is True, m
    assert m["box_lift_while_held_m"] >= grasp.LIFT_MIN_M, m["box_lift_while_held_m"]
    assert np.max(np.array(log.f_des)) > 0.99 * 40.0, "F_d raised to max_squeeze"


def without_clearance(monkeypatch):
    make = grasp.make_controller
    monkeypatch.setattr(grasp, "make_controller", lambda *a, **k: make(*a, **{"support_clearance": 0.0, **k}))


def grasp_end_squeeze(log) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Over the last 0.3 s of Grasp: hand-box contact (ticks, 2), contact squeeze [N] (ticks, 2), |F_d| [N]."""
    t, phase = np.array(log.t), np.array(log.phase)
    in_grasp = np.flatnonzero(phase == "grasp")
    assert in_grasp.size, "never grasped"
    last = in_grasp[t[in_grasp] >= t[in_grasp[-1]] - 0.3]
    return (np.array(log.hand_contact, bool)[last], np.array(log.squeeze_contact)[last], np.array(log.f_des)[last])


@functools.lru_cache(maxsize=None)
def short_box_run():
    return grasp.run(4.0, script=False, **SHORT_BOX)


def test_a_short_box_is_squeezed_by_both_hands():
    # with the 2.5 cm clearance both hands are on the box at the end of Grasp (measured: the right hand
    # still puts ~40 % of its squeeze into the table; a 4 cm clearance took all of it off the table but
    # tipped 11-12 cm boxes 0.4-0.5 rad)
    log, _ = short_box_run()
    contact, _, _ = grasp_end_squeeze(log)
    assert contact.all(), f"hand-box contact {contact.mean(axis=0)} of the last 0.3 s of Grasp"


def test_without_the_support_clearance_a_hand_squeezes_the_table(monkeypatch):
    # the behaviour broken: the hands dropped 4 cm whatever the box's height; the check above must say so
    without_clearance(monkeypatch)
    log, _ = grasp.run(4.0, script=False, **SHORT_BOX)
    contact, _, _ = grasp_end_squeeze(log)
    assert not contact.all(), contact.mean(axis=0)   # a hand lay on the table beside the box


@pytest.mark.xfail(strict=True, reason="measured: trial 84's 8 cm, 2.94 kg box is dropped with every clearance tried "
                                       "(0: not lifted, 2.5 cm: dropped after a 10 cm lift, 4 cm: dropped at 1.6 cm): "
                                       "the palms meet it at its top edge")
def test_a_short_heavy_box_is_lifted_and_held():
    log, m = grasp.run(10.0, script=False, **SHORT_BOX)
    assert m["success"] is True, m
