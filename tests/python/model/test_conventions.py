"""Frame Jacobians in the three references and the velocity conversions, against Pinocchio and MuJoCo
built from the same iCub URDF at random configurations and velocities: J_ours(reference) @ v is the
frame twist Pinocchio (Jacobian and velocity propagation) and MuJoCo (mj_objectVelocity) compute from
the converted velocity; the conversions round-trip; bad input is named."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models

pin = pytest.importorskip("pinocchio", reason="Pinocchio (pip 'pin') is a test dependency: install .[test]")
mujoco = pytest.importorskip("mujoco", reason="MuJoCo is a dependency of dshumanoid.sim")

REFERENCES = ("local_world_aligned", "world", "local")
FRAMES = ("l_hand", "r_hand", "l_sole", "r_sole", "chest", "head", "root_link", "l_hand_dh_frame", "r_lower_leg")
N_CONFIGURATIONS = 50


def random_state(model, rng):
    q = models.random_configuration(model, rng)
    v = rng.normal(size=model.nv)
    return q, v


@pytest.fixture(scope="module")
def pin_model(icub_urdf):
    model = pin.buildModelFromUrdf(str(icub_urdf), pin.JointModelFreeFlyer())
    return model, model.createData()


def pin_reference(name):
    return {"local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, "world": pin.ReferenceFrame.WORLD,
            "local": pin.ReferenceFrame.LOCAL}[name]


def test_jacobian_times_v_is_pinocchios_twist_in_every_reference(icub, pin_model):
    model, pdata = pin_model
    assert icub.joint_names == list(model.names)[2:]  # same joint order: the conversion keeps it
    data = icub.create_data()
    rng = np.random.default_rng(77)
    fids = [model.getFrameId(f, pin.FrameType.BODY) for f in FRAMES]
    worst = {r: 0.0 for r in REFERENCES}
    for _ in range(N_CONFIGURATIONS):
        q, v = random_state(icub, rng)
        qp, vp = dsh.configuration_to_pinocchio(q), dsh.velocity_to_pinocchio(q, v)
        dsh.forward_kinematics(icub, data, q)
        pin.computeJointJacobians(model, pdata, qp)
        pin.updateFramePlacements(model, pdata)
        for reference in REFERENCES:
            J = dsh.frame_jacobians(icub, data, FRAMES, reference=reference)
            for k, (name, fid) in enumerate(zip(FRAMES, fids)):
                np.testing.assert_array_equal(J[k], dsh.frame_jacobian(icub, data, name, reference=reference))
                twist_pin = pin.getFrameJacobian(model, pdata, fid, pin_reference(reference)) @ vp
                worst[reference] = max(worst[reference], np.abs(J[k] @ v - twist_pin).max())
        # Pinocchio's velocity propagation, a second path to the same twists
        pin.forwardKinematics(model, pdata, qp, vp)
        for name, fid in zip(FRAMES, fids):
            for reference in REFERENCES:
                twist = pin.getFrameVelocity(model, pdata, fid, pin_reference(reference)).vector
                ours = dsh.frame_jacobian(icub, data, name, reference=reference) @ v
                worst[reference] = max(worst[reference], np.abs(ours - twist).max())
    assert all(w < 1e-9 for w in worst.values()), worst


def test_the_references_differ(icub, data, rng):
    """Otherwise the cross-checks could not tell them apart."""
    q, v = random_state(icub, rng)
    dsh.forward_kinematics(icub, data, q)
    twists = {r: dsh.frame_jacobian(icub, data, "l_hand", reference=r) @ v for r in REFERENCES}
    assert np.abs(twists["world"][:3] - twists["local_world_aligned"][:3]).max() > 1e-2
    np.testing.assert_allclose(twists["world"][3:], twists["local_world_aligned"][3:], atol=1e-12)
    assert np.abs(twists["local"] - twists["local_world_aligned"]).max() > 1e-2
    # the default is local_world_aligned
    np.testing.assert_array_equal(dsh.frame_jacobian(icub, data, "l_hand"),
                                  dsh.frame_jacobian(icub, data, "l_hand", reference="local_world_aligned"))


# ---------------------------------------------------------------- MuJoCo

@pytest.fixture(scope="module")
def mj():
    from dshumanoid.sim import icub_mujoco as im

    spec, info = im.build_icub_spec(im.IcubSimSettings(visual_meshes=False))
    model = spec.compile()
    return model, mujoco.MjData(model), info


def to_mujoco(icub, mj_model, q, qvel_ours):
    """qpos, qvel of the MuJoCo model (joints placed by name) from our q and our-order qvel."""
    qpos, qvel = mj_model.qpos0.copy(), np.zeros(mj_model.nv)
    root = mj_model.joint("root")
    qpos[root.qposadr[0]:root.qposadr[0] + 7] = q[:7]  # (w, x, y, z) in both
    qvel[root.dofadr[0]:root.dofadr[0] + 6] = qvel_ours[:6]
    for i, name in enumerate(icub.joint_names):
        j = mj_model.joint(name)
        qpos[j.qposadr[0]] = q[7 + i]
        qvel[j.dofadr[0]] = qvel_ours[6 + i]
    return qpos, qvel


def mujoco_objects(mj_model):
    """(frame name, object type) for FRAMES: MuJoCo sites (massless URDF links) or body frames."""
    out = []
    for name in FRAMES:
        if mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, name) >= 0:
            out.append((name, mujoco.mjtObj.mjOBJ_SITE))
        else:
            assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0, name
            out.append((name, mujoco.mjtObj.mjOBJ_XBODY))  # XBODY: the body frame (BODY is its inertial frame)
    assert {t for _, t in out} == {mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_XBODY}
    return out


def test_jacobian_times_v_is_mujocos_object_velocity(icub, mj):
    mj_model, mj_data, info = mj
    assert sorted(info.joint_names) == sorted(icub.joint_names)
    data = icub.create_data()
    rng = np.random.default_rng(78)
    objects = mujoco_objects(mj_model)
    res = np.zeros(6)
    worst = {"position": 0.0, "local_world_aligned": 0.0, "local": 0.0}
    for _ in range(N_CONFIGURATIONS):
        q, v = random_state(icub, rng)
        mj_data.qpos[:], mj_data.qvel[:] = to_mujoco(icub, mj_model, q, dsh.velocity_to_mujoco(q, v))
        mujoco.mj_forward(mj_model, mj_data)
        dsh.forward_kinematics(icub, data, q)
        for name, objtype in objects:
            oid = mujoco.mj_name2id(mj_model, objtype, name)
            xpos = mj_data.site_xpos[oid] if objtype == mujoco.mjtObj.mjOBJ_SITE else mj_data.xpos[oid]
            worst["position"] = max(worst["position"], np.abs(dsh.frame_placement(icub, data, name)[:3, 3] - xpos).max())
            for flg_local, reference in ((0, "local_world_aligned"), (1, "local")):
                mujoco.mj_objectVelocity(mj_model, mj_data, objtype, oid, res, flg_local)
                ours = dsh.frame_jacobian(icub, data, name, reference=reference) @ v
                # MuJoCo's object velocity is [angular; linear]
                worst[reference] = max(worst[reference], np.abs(ours - np.r_[res[3:], res[:3]]).max())
    assert worst["position"] < 1e-9, worst
    assert worst["local_world_aligned"] < 1e-9 and worst["local"] < 1e-9, worst


def test_mujoco_free_joint_velocity_layout(icub, mj, rng):
    """The base's own velocity: qvel[:3] is the world linear velocity of root_link's origin, qvel[3:6] its
    angular velocity in root_link axes (MuJoCo's base_angvel sensor gives it in world axes)."""
    mj_model, mj_data, _ = mj
    q, v = random_state(icub, rng)
    mj_data.qpos[:], mj_data.qvel[:] = to_mujoco(icub, mj_model, q, dsh.velocity_to_mujoco(q, v))
    mujoco.mj_forward(mj_model, mj_data)
    res = np.zeros(6)
    site = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, "imu")  # at root_link's origin, its axes
    mujoco.mj_objectVelocity(mj_model, mj_data, mujoco.mjtObj.mjOBJ_SITE, site, res, 0)
    np.testing.assert_allclose(res[3:], v[:3], atol=1e-12)
    np.testing.assert_allclose(res[:3], v[3:6], atol=1e-12)


# ---------------------------------------------------------------- round trips and batches

def test_round_trips(icub, rng):
    for _ in range(20):
        q, v = random_state(icub, rng)
        assert np.abs(dsh.velocity_from_pinocchio(q, dsh.velocity_to_pinocchio(q, v)) - v).max() < 1e-14
        assert np.abs(dsh.velocity_from_mujoco(q, dsh.velocity_to_mujoco(q, v)) - v).max() < 1e-14
        np.testing.assert_array_equal(dsh.configuration_from_pinocchio(dsh.configuration_to_pinocchio(q)), q)
        # joints untouched; Pinocchio moves the linear part, MuJoCo keeps it
        np.testing.assert_array_equal(dsh.velocity_to_pinocchio(q, v)[6:], v[6:])
        np.testing.assert_array_equal(dsh.velocity_to_mujoco(q, v)[:3], v[:3])
        np.testing.assert_array_equal(dsh.velocity_to_mujoco(q, v)[6:], v[6:])
    # the identity orientation changes nothing, the quaternion reorders
    q = icub.neutral()
    v = rng.normal(size=icub.nv)
    np.testing.assert_allclose(dsh.velocity_to_pinocchio(q, v), v, atol=1e-15)
    np.testing.assert_array_equal(dsh.configuration_to_pinocchio(q)[3:7], [0, 0, 0, 1])


def test_round_trip_through_pinocchio_and_mujoco_state(icub, pin_model, mj, rng):
    """The converted velocities, put in each library's state and read back, give v again."""
    mj_model, mj_data, _ = mj
    model, pdata = pin_model
    q, v = random_state(icub, rng)
    mj_data.qpos[:], mj_data.qvel[:] = to_mujoco(icub, mj_model, q, dsh.velocity_to_mujoco(q, v))
    mujoco.mj_forward(mj_model, mj_data)
    root = mj_model.joint("root")
    qvel_base = mj_data.qvel[root.dofadr[0]:root.dofadr[0] + 6]
    joints = [mj_data.qvel[mj_model.joint(n).dofadr[0]] for n in icub.joint_names]
    np.testing.assert_allclose(dsh.velocity_from_mujoco(q, np.r_[qvel_base, joints]), v, atol=1e-14)
    # Pinocchio: the base twist it propagates (root_link, LOCAL) is v_pin's base part
    qp, vp = dsh.configuration_to_pinocchio(q), dsh.velocity_to_pinocchio(q, v)
    pin.forwardKinematics(model, pdata, qp, vp)
    np.testing.assert_allclose(pdata.v[1].vector, vp[:6], atol=1e-14)
    np.testing.assert_allclose(dsh.velocity_from_pinocchio(dsh.configuration_from_pinocchio(qp), vp), v, atol=1e-14)


def test_batches_equal_row_by_row(icub, rng):
    qs = np.array([models.random_configuration(icub, rng) for _ in range(5)])
    vs = rng.normal(size=(5, icub.nv))
    for f in (dsh.velocity_to_pinocchio, dsh.velocity_from_pinocchio, dsh.velocity_to_mujoco, dsh.velocity_from_mujoco):
        batch = f(qs, vs)
        assert batch.shape == (5, icub.nv)
        for i in range(5):
            np.testing.assert_array_equal(batch[i], f(qs[i], vs[i]))
        one_q = f(qs[0], vs)  # one configuration, N velocities
        for i in range(5):
            np.testing.assert_array_equal(one_q[i], f(qs[0], vs[i]))
        one_v = f(qs, vs[0])  # N configurations, one velocity
        for i in range(5):
            np.testing.assert_array_equal(one_v[i], f(qs[i], vs[0]))
    np.testing.assert_array_equal(dsh.configuration_to_pinocchio(qs)[2], dsh.configuration_to_pinocchio(qs[2]))


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("f", [dsh.velocity_to_pinocchio, dsh.velocity_from_pinocchio, dsh.velocity_to_mujoco,
                               dsh.velocity_from_mujoco])
def test_conversions_name_what_is_wrong(icub, f):
    q, v = icub.neutral(), np.zeros(icub.nv)
    name = f.__name__
    with pytest.raises(ValueError, match=rf"{name}\(\): argument '\w+' has \d+ entries per vector, expected nv = nq - 1"):
        f(q, np.zeros(icub.nv + 1))
    bad = q.copy()
    bad[3] = 2.0
    with pytest.raises(ValueError, match=rf"{name}\(\): the base quaternion q\[3:7\] has norm 2(\.0)?, expected a unit"):
        f(bad, v)
    bad_rows = np.array([q, bad])
    with pytest.raises(ValueError, match=r"the base quaternion q\[3:7\] of row 1 has norm"):
        f(bad_rows, v)
    nan_v = v.copy()
    nan_v[10] = np.nan
    with pytest.raises(ValueError, match=rf"{name}\(\): argument '\w+' has a non-finite entry nan at index 10"):
        f(q, nan_v)
    nan_q = q.copy()
    nan_q[0] = np.inf
    with pytest.raises(ValueError, match=r"argument 'q' has a non-finite entry inf at index 0"):
        f(nan_q, v)
    with pytest.raises(ValueError, match=r"'q' holds 2 configurations and '\w+' 3 velocities"):
        f(np.array([q, q]), np.zeros((3, icub.nv)))
    with pytest.raises(ValueError, match=r"argument 'q' must have shape \(n,\) or \(N, n\), got shape \(1, 1, \d+\)"):
        f(q.reshape(1, 1, -1), v)
    with pytest.raises(ValueError, match=r"argument 'q' must have nq >= 7 entries"):
        f(q[:5], v[:4])
    with pytest.raises(TypeError, match=r"argument '\w+' must be a numeric array, got dtype bool"):
        f(q, np.zeros(icub.nv, dtype=bool))
    with pytest.raises(TypeError, match=r"argument 'q' must be a numeric array, got dtype <U1"):
        f(["a"] * icub.nq, v)


def test_bad_reference_is_named(icub, data):
    dsh.forward_kinematics(icub, data, icub.neutral())
    for f, frame in ((dsh.frame_jacobian, "l_hand"), (dsh.frame_jacobians, ["l_hand"])):
        with pytest.raises(ValueError, match=r"^reference must be 'local_world_aligned', 'world' or 'local', got 'LOCAL'$"):
            f(icub, data, frame, reference="LOCAL")
        with pytest.raises(TypeError, match=r"argument 'reference' must be a string, got int"):
            f(icub, data, frame, reference=1)
