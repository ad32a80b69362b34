"""Grasp feasibility (Section II-C): reachability via the IK, balance, support polygon."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models


@pytest.fixture(scope="module")
def checker():
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    ik = dsh.ik.WholeBodyIk(model)
    fc = dsh.ik.FeasibilityChecker(ik, models.foot_patches(model))
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    hands = [dsh.frame_placement(model, d, f) for f in ("l_hand", "r_hand")]
    return model, q0, ik, fc, hands


def grasp(fc, data, q0, hands, dl, dr):
    (L, R) = hands
    return fc.check(data, q0, L[:3, 3] + dl, dsh.quat_from_matrix(L[:3, :3]), R[:3, 3] + dr, dsh.quat_from_matrix(R[:3, :3]))


def test_convex_hull_margin_of_the_standing_feet(checker):
    model, q0, ik, fc, _ = checker
    data = fc.create_data(q0)
    margin = fc.com_margin(data, q0)
    # the soles are 0.16 m long, 0.072 m wide, 0.14 m apart: the CoM sits well inside
    assert 0.03 < margin < 0.11
    shifted = q0.copy()
    shifted[0] += 0.3  # the whole robot moved: the margin is unchanged
    assert fc.com_margin(data, shifted) == pytest.approx(margin, abs=1e-12)


def test_foot_patches_are_the_icub_soles(checker):
    model, *_ = checker
    for frame, corners in models.foot_patches(model):
        assert frame in ("l_sole", "r_sole") and corners.shape == (4, 3)
        extent = corners.max(axis=0) - corners.min(axis=0)
        np.testing.assert_allclose(extent[:2], [0.16, 0.072], atol=1e-9)


def test_a_near_target_is_feasible_and_a_far_one_is_not(checker):
    model, q0, ik, fc, hands = checker
    data = fc.create_data(q0)
    near = grasp(fc, data, q0, hands, [0.08, 0.0, 0.04], [0.08, 0.0, 0.04])
    assert near["feasible"] and near["reachable"] and near["balanced"], near
    assert near["hand_position_errors"].max() < 0.02
    far = grasp(fc, data, q0, hands, [0.6, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert not far["feasible"] and not far["reachable"]
    assert far["hand_position_errors"][0] > 0.1
    assert np.all(np.isfinite(far["q"]))


def test_support_polygon_margin_requirement_makes_it_infeasible(checker):
    model, q0, ik, _, hands = checker
    strict = dsh.ik.FeasibilityChecker(ik, models.foot_patches(model), support_margin=0.5)
    r = grasp(strict, strict.create_data(q0), q0, hands, [0.05, 0, 0], [0.05, 0, 0])
    assert r["reachable"] and not r["balanced"] and not r["feasible"]


def test_bad_feasibility_input(checker):
    model, q0, ik, _, _ = checker
    with pytest.raises(ValueError, match="corners must be"):
        dsh.ik.FeasibilityChecker(ik, [("l_sole", np.zeros((4, 2)))])
    with pytest.raises(ValueError, match="unknown frame 'l_soel'"):
        dsh.ik.FeasibilityChecker(ik, [("l_soel", np.zeros((4, 3)))])
    with pytest.raises(ValueError, match="unknown IK task 'hand_l'"):
        dsh.ik.FeasibilityChecker(ik, models.foot_patches(model), left_hand_task="hand_l")


def test_hands_driven_into_each_other_are_reported_in_collision(checker):
    model, q0, ik, _, hands = checker
    cmodel = dsh.collision.CollisionModel.from_robot(model)
    fc = dsh.ik.FeasibilityChecker(ik, models.foot_patches(model), collision=cmodel, position_tolerance=0.05)
    data = fc.create_data(q0)
    # the standing posture and a two-handed reach are free
    assert grasp(fc, data, q0, hands, [0.05, 0.0, 0.03], [0.05, 0.0, 0.03])["collision_free"]
    (L, R) = hands
    middle = 0.5 * (L[:3, 3] + R[:3, 3]) + [0.1, 0.0, 0.05]
    r = fc.check(data, q0, middle, dsh.quat_from_matrix(L[:3, :3]), middle, dsh.quat_from_matrix(R[:3, :3]))
    assert not r["collision_free"] and not r["feasible"]
