"""Every bad input gives a ValueError naming the file, element, index or value."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models

LINK = '<link name="{n}"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>{extra}</link>'
JOINT = '<joint name="{n}" type="{t}"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/>{limit}</joint>'
LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="2"/>'


def urdf(tmp_path, body, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?><robot name="toy">{body}</robot>')
    return path


def two_links(joint_type="revolute", limit=LIMIT, extra=""):
    return (LINK.format(n="base", extra="") + LINK.format(n="arm", extra=extra)
            + JOINT.format(n="shoulder", t=joint_type, p="base", c="arm", limit=limit))


def test_missing_file(tmp_path):
    with pytest.raises(ValueError, match="nowhere.urdf.*cannot be opened"):
        dsh.RobotModel.from_urdf(tmp_path / "nowhere.urdf")


def test_malformed_xml(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x"><link name="a"></robot')
    with pytest.raises(ValueError, match="broken.urdf.*malformed XML at line 1, column"):
        dsh.RobotModel.from_urdf(path)


def test_two_roots(tmp_path):
    body = LINK.format(n="a", extra="") + LINK.format(n="b", extra="")
    with pytest.raises(ValueError, match=r"robot.urdf.*(root|Two).*\b(a|b)\b"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, body))


def test_revolute_joint_without_limits(tmp_path):
    with pytest.raises(ValueError, match="robot.urdf.*shoulder"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, two_links(limit="")))


def test_unsupported_joint_type(tmp_path):
    with pytest.raises(ValueError, match="shoulder.*floating"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, two_links("floating", limit="")))


def test_unknown_locked_joint(tmp_path):
    with pytest.raises(ValueError, match="elbow.*does not exist"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, two_links()), locked_joints={"elbow": 0.0})


def test_unresolvable_mesh_only_fails_when_geometry_is_requested(tmp_path):
    mesh = '<collision><geometry><mesh filename="package://nopkg/meshes/arm.stl"/></geometry></collision>'
    model = dsh.RobotModel.from_urdf(urdf(tmp_path, two_links(extra=mesh)))
    assert model.njoints == 1
    with pytest.raises(ValueError, match="link 'arm' collision 0.*package://nopkg/meshes/arm.stl"):
        model.collision_geometry()


def test_relative_mesh_resolves_next_to_the_urdf(tmp_path):
    (tmp_path / "arm.stl").write_text("solid arm\nendsolid arm\n")
    mesh = '<collision><geometry><mesh filename="arm.stl"/></geometry></collision>'
    model = dsh.RobotModel.from_urdf(urdf(tmp_path, two_links(extra=mesh)))
    (g,) = model.collision_geometry()
    assert g["mesh_path"] == str(tmp_path / "arm.stl")


@pytest.fixture(scope="module")
def icub_and_data():
    model = models.load_icub()
    return model, model.create_data()


def test_configuration_of_wrong_size(icub_and_data):
    model, data = icub_and_data
    with pytest.raises(ValueError, match="size 38, expected nq = 39"):
        dsh.forward_kinematics(model, data, np.zeros(38))


def test_configuration_with_nan_names_index_and_joint(icub_and_data):
    model, data = icub_and_data
    q = model.neutral()
    q[7 + model.joint_id("l_knee")] = np.nan
    with pytest.raises(ValueError, match=r"q\[10\].*l_knee.*nan"):
        dsh.forward_kinematics(model, data, q)


def test_unnormalised_base_quaternion(icub_and_data):
    model, data = icub_and_data
    q = model.neutral()
    q[3:7] = [1.0, 0.1, 0.0, 0.0]
    with pytest.raises(ValueError, match="base quaternion.*norm 1.00499"):
        dsh.forward_kinematics(model, data, q)


def test_unknown_frame_suggests_the_closest(icub_and_data):
    model, data = icub_and_data
    dsh.forward_kinematics(model, data, model.neutral())
    with pytest.raises(ValueError, match="unknown frame 'l_hadn'.*closest: 'l_hand'"):
        dsh.frame_placement(model, data, "l_hadn")
    with pytest.raises(ValueError, match="frame index 9999 out of range"):
        dsh.frame_jacobian(model, data, 9999)


def test_kinematics_before_forward_kinematics(icub_and_data):
    model, _ = icub_and_data
    with pytest.raises(RuntimeError, match="forward_kinematics"):
        dsh.frame_placement(model, model.create_data(), "l_hand")


def test_data_of_another_model(icub_and_data, tmp_path):
    model, _ = icub_and_data
    toy = dsh.RobotModel.from_urdf(urdf(tmp_path, two_links()))
    with pytest.raises(ValueError, match="another model"):
        dsh.forward_kinematics(model, toy.create_data(), model.neutral())
