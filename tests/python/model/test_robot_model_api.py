"""RobotModel / RobotData Python API on the iCub from icub-models."""
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models


def test_icub_urdf_comes_from_icub_models():
    import icub_models

    path = models.icub_urdf()
    assert path == Path(icub_models.get_model_file("iCubGazeboV2_5"))
    assert path.is_file()
    with pytest.raises(ValueError, match="iCubGazeboV9"):
        models.icub_urdf("iCubGazeboV9")


def test_sizes_names_and_mass(icub, icub_urdf):
    root = ET.parse(icub_urdf).getroot()
    movable = [j.get("name") for j in root.iter("joint") if j.get("type") in ("revolute", "prismatic", "continuous")]
    links = [link.get("name") for link in root.findall("link")]
    masses = [float(m.get("value")) for m in root.findall("link/inertial/mass")]
    assert icub.njoints == len(movable) == 32
    assert sorted(icub.joint_names) == sorted(movable)
    assert icub.nq == 7 + 32 and icub.nv == 6 + 32
    assert sorted(icub.frame_names) == sorted(links)
    assert icub.total_mass == pytest.approx(sum(masses), abs=1e-9)
    assert icub.total_mass == pytest.approx(33.06, abs=0.005)
    assert sum(icub.body_masses) == pytest.approx(icub.total_mass, abs=1e-12)
    assert icub.root_link == "root_link"
    assert icub.nbodies == 33


def test_limits_come_from_the_urdf(icub, icub_urdf):
    root = ET.parse(icub_urdf).getroot()
    for joint in root.iter("joint"):
        if joint.get("type") != "revolute":
            continue
        i = icub.joint_id(joint.get("name"))
        limit = joint.find("limit")
        assert icub.lower_limits[i] == float(limit.get("lower"))
        assert icub.upper_limits[i] == float(limit.get("upper"))
        assert icub.velocity_limits[i] == float(limit.get("velocity"))
        assert icub.effort_limits[i] == float(limit.get("effort"))


def test_neutral_is_within_limits(icub):
    q = icub.neutral()
    assert q.shape == (icub.nq,)
    np.testing.assert_array_equal(q[:7], [0, 0, 0, 1, 0, 0, 0])
    assert np.all(q[7:] >= icub.lower_limits) and np.all(q[7:] <= icub.upper_limits)


def test_shapes(icub, data, rng):
    dsh.forward_kinematics(icub, data, models.random_configuration(icub, rng))
    assert dsh.frame_placement(icub, data, "l_hand").shape == (4, 4)
    assert dsh.frame_jacobian(icub, data, "l_hand").shape == (6, icub.nv)
    assert dsh.frame_jacobians(icub, data, ["l_hand", "r_hand", 0]).shape == (3, 6, icub.nv)
    assert dsh.center_of_mass(icub, data).shape == (3,)
    assert dsh.com_jacobian(icub, data).shape == (3, icub.nv)
    frame_id = icub.frame_id("r_sole")
    np.testing.assert_array_equal(dsh.frame_placement(icub, data, frame_id), dsh.frame_placement(icub, data, "r_sole"))


def test_frame_velocity_matches_integration(icub, data, rng):
    """J v equals the finite-difference velocity of the frame under integrate (base twist in world axes)."""
    q = models.random_configuration(icub, rng)
    v = rng.normal(size=icub.nv)
    h = 1e-6
    dsh.forward_kinematics(icub, data, q)
    J = dsh.frame_jacobian(icub, data, "r_hand")
    T0 = dsh.frame_placement(icub, data, "r_hand")
    dsh.forward_kinematics(icub, data, dsh.integrate(icub, q, v, h))
    T1 = dsh.frame_placement(icub, data, "r_hand")
    np.testing.assert_allclose((T1[:3, 3] - T0[:3, 3]) / h, J[:3] @ v, atol=1e-4)
    np.testing.assert_allclose(dsh.rotation_log(T1[:3, :3] @ T0[:3, :3].T) / h, J[3:] @ v, atol=1e-4)


def test_locked_joints_are_fixed_at_their_value(icub, rng):
    locked = {"l_elbow": 0.6, "neck_yaw": -0.3}
    small = models.load_icub(locked_joints=locked)
    assert small.nq == icub.nq - 2 and small.nv == icub.nv - 2
    assert "l_elbow" not in small.joint_names and small.locked_joints == locked
    assert small.frame_names == icub.frame_names
    q_small = models.random_configuration(small, rng)
    q_full = np.empty(icub.nq)
    q_full[:7] = q_small[:7]
    for i, name in enumerate(icub.joint_names):
        q_full[7 + i] = locked[name] if name in locked else q_small[7 + small.joint_id(name)]
    d_small, d_full = small.create_data(), icub.create_data()
    dsh.forward_kinematics(small, d_small, q_small)
    dsh.forward_kinematics(icub, d_full, q_full)
    for f in ("l_hand", "r_hand", "head", "l_sole"):
        np.testing.assert_allclose(dsh.frame_placement(small, d_small, f), dsh.frame_placement(icub, d_full, f), atol=1e-12)
    np.testing.assert_allclose(dsh.center_of_mass(small, d_small), dsh.center_of_mass(icub, d_full), atol=1e-12)
    by_name = models.load_icub(locked_joints=["neck_pitch"])
    assert by_name.locked_joints == {"neck_pitch": 0.0}


def test_collision_meshes_resolve_to_files(icub):
    geometry = icub.collision_geometry()
    meshes = [g for g in geometry if g["type"] == "mesh"]
    assert len(meshes) >= 30
    for g in meshes:
        assert Path(g["mesh_path"]).is_file(), g
        np.testing.assert_allclose(g["scale"], [1e-3] * 3)  # icub-models meshes are in millimetres
    for g in geometry:
        assert g["origin"].shape == (4, 4)
        if g["type"] != "mesh":
            assert np.all(g["size"][: {"box": 3, "cylinder": 2, "sphere": 1}[g["type"]]] > 0), g
    assert {g["link"] for g in geometry} <= set(icub.frame_names)


def test_standing_configuration_puts_soles_on_the_floor(icub, data):
    q = models.standing_configuration(icub)
    dsh.forward_kinematics(icub, data, q)
    z = [dsh.frame_placement(icub, data, f)[2, 3] for f in ("l_sole", "r_sole")]
    assert min(z) == pytest.approx(0.0, abs=1e-12)
    assert max(z) < 1e-3
    com = dsh.center_of_mass(icub, data)
    feet_x = [dsh.frame_placement(icub, data, f)[0, 3] for f in ("l_sole", "r_sole")]
    assert abs(com[0] - np.mean(feet_x)) < 0.05  # CoM above the feet
    assert 0.4 < com[2] < 0.7
