"""Kinematics against Pinocchio loaded from the same URDF with a free-flyer, on 1000 random
configurations within limits: every frame's placement and Jacobian, CoM and CoM Jacobian."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models

pin = pytest.importorskip("pinocchio", reason="Pinocchio (pip 'pin') is a test dependency: install .[test]")

N_CONFIGURATIONS = 1000


@pytest.fixture(scope="module")
def pin_model(icub_urdf):
    model = pin.buildModelFromUrdf(str(icub_urdf), pin.JointModelFreeFlyer())
    return model, model.createData()


def to_pinocchio(q):
    qp = q.copy()
    qp[3:7] = q[[4, 5, 6, 3]]  # (w,x,y,z) -> Pinocchio's (x,y,z,w)
    return qp


def base_twist_conversion(q, nv):
    """T with J_ours = J_pin @ T: Pinocchio's free-flyer velocity is in base axes, ours in world axes."""
    R = dsh.quat_to_matrix(q[3:7])
    T = np.eye(nv)
    T[0:3, 0:3] = R.T
    T[3:6, 3:6] = R.T
    return T


def test_same_joints_and_frames(icub, pin_model):
    model, _ = pin_model
    assert icub.nq == model.nq and icub.nv == model.nv
    assert icub.joint_names == list(model.names)[2:]
    pin_links = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    assert set(icub.frame_names) == pin_links
    np.testing.assert_allclose(icub.lower_limits, model.lowerPositionLimit[7:], atol=0)
    np.testing.assert_allclose(icub.upper_limits, model.upperPositionLimit[7:], atol=0)
    np.testing.assert_allclose(icub.velocity_limits, model.velocityLimit[6:], atol=0)
    np.testing.assert_allclose(icub.effort_limits, model.effortLimit[6:], atol=0)
    assert icub.total_mass == pytest.approx(sum(i.mass for i in model.inertias), abs=1e-12)


def test_placements_jacobians_and_com_match_pinocchio(icub, pin_model):
    model, pdata = pin_model
    data = icub.create_data()
    rng = np.random.default_rng(2024)
    frames = icub.frame_names
    pin_ids = [model.getFrameId(f, pin.FrameType.BODY) for f in frames]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    worst = dict(pos=0.0, rot=0.0, jac=0.0, com=0.0, com_jac=0.0)
    for _ in range(N_CONFIGURATIONS):
        q = models.random_configuration(icub, rng)
        qp = to_pinocchio(q)
        dsh.forward_kinematics(icub, data, q)
        pin.computeJointJacobians(model, pdata, qp)
        pin.updateFramePlacements(model, pdata)
        T = base_twist_conversion(q, icub.nv)
        J_ours = dsh.frame_jacobians(icub, data, frames)
        for k, (name, fid) in enumerate(zip(frames, pin_ids)):
            M = pdata.oMf[fid]
            P = dsh.frame_placement(icub, data, name)
            worst["pos"] = max(worst["pos"], np.abs(P[:3, 3] - M.translation).max())
            worst["rot"] = max(worst["rot"], np.linalg.norm(dsh.rotation_log(P[:3, :3].T @ M.rotation)))
            J_pin = pin.getFrameJacobian(model, pdata, fid, lwa) @ T
            worst["jac"] = max(worst["jac"], np.abs(J_ours[k] - J_pin).max())
        com_pin = pin.centerOfMass(model, pdata, qp)
        worst["com"] = max(worst["com"], np.abs(dsh.center_of_mass(icub, data) - com_pin).max())
        J_com_pin = pin.jacobianCenterOfMass(model, pdata, qp) @ T
        worst["com_jac"] = max(worst["com_jac"], np.abs(dsh.com_jacobian(icub, data) - J_com_pin).max())
    assert worst["pos"] < 1e-10, worst
    assert worst["rot"] < 1e-10, worst
    assert worst["jac"] < 1e-9, worst
    assert worst["com"] < 1e-10, worst
    assert worst["com_jac"] < 1e-9, worst


def test_jacobian_columns_are_pinocchio_supports(icub, pin_model):
    model, _ = pin_model
    for name in ("l_hand", "r_sole", "head", "chest", "root_link", "l_foot_dh_frame"):
        frame = model.frames[model.getFrameId(name, pin.FrameType.BODY)]
        # Pinocchio's support lists joint ids from the universe; map them to velocity columns.
        columns = []
        for jid in model.supports[frame.parentJoint][1:]:
            j = model.joints[jid]
            columns.extend(range(j.idx_v, j.idx_v + j.nv))
        assert icub.jacobian_columns(name) == sorted(columns)


def test_jacobian_is_zero_outside_its_columns(icub, data, rng):
    dsh.forward_kinematics(icub, data, models.random_configuration(icub, rng))
    for name in ("l_hand", "r_hand", "l_sole", "head"):
        J = dsh.frame_jacobian(icub, data, name)
        others = np.setdiff1d(np.arange(icub.nv), icub.jacobian_columns(name))
        assert len(others) > 0
        assert np.all(J[:, others] == 0.0)


def test_static_joint_torques_match_pinocchio_rnea(icub, pin_model):
    # rnea(q, 0, 0, fext) of a free-flyer: the joint part is what each joint holds of the bodies distal of
    # it; forces at two frames (a hand, a sole), expressed for Pinocchio as spatial forces in the local frame
    # of the frame's parent joint
    model, pdata = pin_model
    data = icub.create_data()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(50):
        q = models.random_configuration(icub, rng)
        qp = to_pinocchio(q)
        dsh.forward_kinematics(icub, data, q)
        wrenches = [("l_hand", rng.normal(size=3) * 20, rng.normal(size=3) * 2), ("r_sole", rng.normal(size=3) * 200)]
        tau = dsh.static_joint_torques(icub, data, wrenches)
        pin.forwardKinematics(model, pdata, qp)
        pin.updateFramePlacements(model, pdata)
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        for w in wrenches:
            frame = model.frames[model.getFrameId(w[0], pin.FrameType.BODY)]
            p = pdata.oMf[model.getFrameId(w[0], pin.FrameType.BODY)].translation
            moment = (w[2] if len(w) == 3 else np.zeros(3)) + np.cross(p, w[1])   # about the world origin
            f_world = pin.Force(np.asarray(w[1]), moment)
            fext[frame.parentJoint] += pdata.oMi[frame.parentJoint].actInv(f_world)
        tau_pin = pin.rnea(model, pdata, qp, np.zeros(model.nv), np.zeros(model.nv), fext)[6:]
        worst = max(worst, np.abs(tau - tau_pin).max())
    assert worst < 1e-8, worst
    dsh.forward_kinematics(icub, data, q)
    with pytest.raises(ValueError, match="wrench 0 must be \\(frame, force"):
        dsh.static_joint_torques(icub, data, [("l_hand",)])
    with pytest.raises(ValueError, match="wrench 0 is not finite"):
        dsh.static_joint_torques(icub, data, [("l_hand", [np.nan, 0, 0])])
