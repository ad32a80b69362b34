"""The MuJoCo iCub (dshumanoid.sim.icub_mujoco) against its URDF and the controller's model."""
import math
import time

import mujoco
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid.sim import icub_mujoco as im

ICUB_ORDER = [
    "l_hip_pitch", "l_hip_roll", "l_hip_yaw", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_pitch", "r_hip_roll", "r_hip_yaw", "r_knee", "r_ankle_pitch", "r_ankle_roll",
    "torso_pitch", "torso_roll", "torso_yaw",
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow", "l_wrist_prosup", "l_wrist_pitch", "l_wrist_yaw",
    "neck_pitch", "neck_roll", "neck_yaw",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow", "r_wrist_prosup", "r_wrist_pitch", "r_wrist_yaw",
]


@pytest.fixture(scope="module")
def robot_only():
    t0 = time.perf_counter()
    spec, info = im.build_icub_spec()
    model = spec.compile()
    build_time = time.perf_counter() - t0
    return model, info, build_time


def test_model_build_and_mass(robot_only):
    model, info, build_time = robot_only
    print(f"iCub MjSpec build + compile: {build_time:.2f} s")
    assert info.total_mass == pytest.approx(33.06, abs=0.01)
    assert model.body_subtreemass[model.body("root_link").id] == pytest.approx(33.06, abs=0.01)
    assert model.nu == 32 and model.njnt == 33   # 32 revolute + the free joint on root_link
    assert model.jnt_type[model.joint("root").id] == mujoco.mjtJoint.mjJNT_FREE
    assert model.body("root_link").parentid[0] == 0
    assert build_time < 10.0


def test_joint_order_matches_controller_model(robot_only):
    _, info, _ = robot_only
    assert info.joint_names == ICUB_ORDER
    assert info.joint_names == list(models.load_icub().joint_names)


def test_actuators_are_pd_with_urdf_effort_limits(robot_only):
    model, info, _ = robot_only
    for name in ICUB_ORDER:
        a = model.actuator(name)
        assert a.gainprm[0] == pytest.approx(300.0)          # kp
        assert a.biasprm[1] == pytest.approx(-300.0)
        assert a.biasprm[2] == pytest.approx(-10.0)          # kd
        j = model.joint(name)
        assert a.ctrlrange == pytest.approx(j.range)
        assert model.dof_damping[j.dofadr[0]] == pytest.approx(1.0)   # URDF <dynamics damping>
    assert info.effort_limits["l_hip_pitch"] == 55.5 and info.effort_limits["r_hip_pitch"] == 55.5
    assert info.effort_limits["l_knee"] == 37.0
    # torso/arms/neck carry a 50000 placeholder in this URDF: the 37 N.m clipping is used instead
    assert info.effort_limits["l_elbow"] == 37.0 and info.effort_limits["torso_pitch"] == 37.0
    for name, lim in info.effort_limits.items():
        assert model.actuator(name).forcerange == pytest.approx([-lim, lim])


def test_joint_ranges_in_radians(robot_only):
    model, _, _ = robot_only
    lo, hi = model.joint("l_knee").range
    assert lo == pytest.approx(-2.1642082724729685) and hi == pytest.approx(0.06981317007977318)


def test_frames_kept_as_sites_and_sensors(robot_only):
    model, info, _ = robot_only
    for site in ("l_sole", "r_sole", "l_foot_ft", "r_foot_ft", "l_hand_dh_frame", "r_hand_dh_frame",
                 "l_arm_ft", "imu_frame", "base_link", im.IMU_SITE):
        model.site(site)
    for ft, body in im.FT_SENSORS.items():
        site = model.site(info.ft_sensors[ft])
        assert model.body(site.bodyid[0]).name == body
        assert model.sensor(f"{ft}_force").dim[0] == 3 and model.sensor(f"{ft}_torque").dim[0] == 3
    for j in ICUB_ORDER:
        model.sensor(f"jpos_{j}")
        model.sensor(f"jvel_{j}")
    for s in ("imu_quat", "imu_gyro", "imu_acc"):
        model.sensor(s)
    # F/T bodies on fixed joints are kept as joint-less bodies (MuJoCo measures across their weld)
    for body in ("l_foot", "r_foot", "l_upper_arm", "l_hip_3"):
        assert model.body(body).jntnum[0] == 0
    assert not any("_skin_" in model.site(i).name for i in range(model.nsite))


def test_kinematics_match_controller_model():
    """Same URDF, same frames: MuJoCo's FK equals dshumanoid's at the standing posture."""
    from dshumanoid.sim import MujocoBackend

    b = MujocoBackend()
    s = b.read_sensors()
    rm = models.load_icub()
    assert tuple(rm.joint_names) == b.joint_names
    rd = rm.create_data()
    q = np.concatenate([s["base_pos"], s["base_quat"], s["q"]])
    dsh.forward_kinematics(rm, rd, q)
    for frame in ("l_sole", "r_sole", "l_hand_dh_frame", "r_hand_dh_frame", "l_foot_ft", "imu_frame"):
        T = dsh.frame_placement(rm, rd, frame)
        p, R = b.site_pose(frame)
        np.testing.assert_allclose(T[:3, 3], p, atol=1e-9, err_msg=frame)
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-9, err_msg=frame)
    np.testing.assert_allclose(dsh.center_of_mass(rm, rd), b.robot_com(), atol=1e-9)


def test_standing_posture_on_the_floor(backend):
    backend.reset()
    m, d = backend.model, backend.data
    # The robot faces +x: root_link's x axis (pointing backwards) is the world's -x axis.
    R = d.xmat[m.body("root_link").id].reshape(3, 3)
    np.testing.assert_allclose(R[:, 0], [-1, 0, 0], atol=1e-9)
    q = backend.read_sensors()["q"]
    for name, value in im.STANDING_JOINTS.items():
        assert q[backend.joint_names.index(name)] == pytest.approx(value)
    # Sole boxes: the URDF footprint 0.16 x 0.072 m, bottom face on the floor.
    for side in "lr":
        g = m.geom(im.SOLE_GEOMS[side])
        assert 2 * m.geom_size[g.id][:2] == pytest.approx([0.16, 0.072])
        zs = [(d.geom_xpos[g.id] + d.geom_xmat[g.id].reshape(3, 3) @ (m.geom_size[g.id] * [sx, sy, sz]))[2]
              for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        assert min(zs) == pytest.approx(0.0, abs=1e-4)      # the URDF's feet differ by 36 um
        assert max(zs) - min(zs) == pytest.approx(0.01, abs=1e-4)     # sole thickness, flat
        # l_sole is the URDF's sole frame, 10.5 mm above the bottom of its collision box
        p, Rs = backend.site_pose(f"{side}_sole")
        assert p[2] == pytest.approx(0.0105, abs=1e-4)
        np.testing.assert_allclose(Rs[:, 2], [0, 0, 1], atol=1e-9)


def test_self_collision_rule(backend):
    m = backend.model
    robot = backend.info.robot.body_names
    pairs = im.collision_pairs(m, robot)
    parent = {m.body(n).name: m.body(m.body(n).parentid[0]).name for n in robot}
    for a, b in pairs:
        assert parent[a] != b and parent[b] != a, f"adjacent bodies {a}, {b} may collide"
        assert a[:2] != b[:2] or not ({a, b} <= im._ARM_LINKS[a[0]]), f"same-arm pair {a}, {b}"
    # the meaningful pairs are there
    for pair in (("l_hand", "r_hand"), ("chest", "l_hand"), ("chest", "r_forearm"), ("l_hand", "l_upper_leg")):
        assert tuple(sorted(pair)) in pairs
    # hips, shoulders and upper arms never collide with the robot itself; shanks, ankles and feet
    # only as a foot against the other leg's shank, ankle or foot
    lower_leg = {f"{s}_{n}" for s in "lr" for n in ("lower_leg", "ankle_1", "ankle_2", "foot")}
    feet = {"l_ankle_2", "l_foot", "r_ankle_2", "r_foot"}
    for a, b in pairs:
        for n in (a, b):
            assert not any(k in n for k in ("hip", "shoulder", "upper_arm")), (a, b)
        if {a, b} & lower_leg:
            assert {a, b} <= lower_leg and a[0] != b[0] and {a, b} & feet, f"leg pair {a}, {b}"
    for foot in ("l_foot", "l_ankle_2"):
        for other in ("r_lower_leg", "r_ankle_1", "r_ankle_2", "r_foot"):
            assert tuple(sorted((foot, other))) in pairs
    assert ("l_lower_leg", "r_lower_leg") not in pairs and ("l_ankle_1", "l_foot") not in pairs
    # every robot geom can hit the floor, the feet only through their soles
    floor = m.geom("floor").id
    for g in range(m.ngeom):
        if m.geom_bodyid[g] in backend._robot_bodies and (m.geom_contype[g] or m.geom_conaffinity[g]):
            assert m.geom_contype[g] & m.geom_conaffinity[floor]


def test_no_self_contact_standing_and_hands_collide(backend):
    backend.reset()
    assert backend.self_contacts() == []
    # Arms crossed in front of the chest: hands and forearms touch each other.
    crossed = dict(im.STANDING_JOINTS, l_shoulder_pitch=-0.8, r_shoulder_pitch=-0.8, l_shoulder_roll=0.1,
                   r_shoulder_roll=0.1, l_shoulder_yaw=0.6, r_shoulder_yaw=0.6, l_elbow=1.2, r_elbow=1.2)
    backend.reset(crossed)
    contacts = backend.self_contacts()
    assert ("l_hand", "r_hand") in contacts
    backend.reset()


def test_settings_validation(tmp_path):
    with pytest.raises(ValueError, match="kp"):
        im.IcubSimSettings(kp=-1.0).validated()
    with pytest.raises(ValueError, match="unknown IcubSimSettings field.*kpp"):
        im.IcubSimSettings.from_dict({"kpp": 3})
    with pytest.raises(ValueError, match="timestep"):
        im.IcubSimSettings.from_dict({"timestep": float("nan")})
    with pytest.raises(ValueError, match="unknown iCub model 'nope'"):
        im.build_icub_spec(im.IcubSimSettings(robot="nope"))
    with pytest.raises(FileNotFoundError):
        im.build_icub_spec(im.IcubSimSettings(urdf=str(tmp_path / "missing.urdf")))
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
                   "<child link='b'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>")
    with pytest.raises(ValueError, match=r"bad.urdf.*child link \[b\] of joint \[j\] not found"):
        im.read_urdf(bad)  # urdfdom's message, through the controller's loader
    bad.write_text("<robot")
    with pytest.raises(ValueError, match="cannot read URDF"):
        im.read_urdf(bad)
    with pytest.raises(ValueError, match="unknown joint 'l_knees'"):
        spec, _ = im.build_icub_spec()
        im.standing_qpos(spec.compile(), joints={"l_knees": 0.1})


def test_gains_are_settings(robot_only):
    spec, _ = im.build_icub_spec(im.IcubSimSettings(kp=100.0, kd=2.0, placeholder_effort_limit=20.0))
    m = spec.compile()
    assert m.actuator("l_elbow").gainprm[0] == 100.0 and m.actuator("l_elbow").biasprm[2] == -2.0
    assert m.actuator("l_elbow").forcerange[1] == 20.0 and m.actuator("l_knee").forcerange[1] == 37.0
    assert math.isclose(m.opt.timestep, 0.001)


def test_sim_and_controller_read_the_same_urdf_tree(icub):
    """One parser (urdfdom): the sim's links and joints are the controller model's, with the masses
    the RobotModel merges across fixed joints summing to the same total and the same joint order."""
    from dshumanoid.models import icub_urdf

    robot = im.read_urdf(icub_urdf())
    assert robot.actuated_joint_order() == list(icub.joint_names)
    assert sum(link.mass for link in robot.links.values()) == pytest.approx(icub.total_mass, rel=1e-12)
    j = robot.joints["l_knee"]
    k = list(icub.joint_names).index("l_knee")
    assert (j.lower, j.upper) == pytest.approx((icub.lower_limits[k], icub.upper_limits[k]))
