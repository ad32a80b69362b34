"""RobotModel pickles (rebuilt from its URDF text and options) and deep-copies to an equal model:
same names, limits, masses and bit-identical kinematics; it crosses to a multiprocessing spawn worker;
RobotData and IkData deep-copy; a state of the wrong shape is named."""
import copy
import multiprocessing
import pickle

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core.ik import WholeBodyIk

ATTRIBUTES = ("nq", "nv", "njoints", "nbodies", "name", "urdf_path", "root_link", "package_dirs", "joint_names",
              "joint_types", "frame_names", "body_names", "body_parents", "total_mass", "locked_joints", "body_masses")
ARRAYS = ("lower_limits", "upper_limits", "velocity_limits", "effort_limits")


def kinematics(model, configurations):
    """Every frame's placement and Jacobian (both references that rotate), the CoM and its Jacobian."""
    data = model.create_data()
    out = []
    for q in configurations:
        dsh.forward_kinematics(model, data, q)
        out.append([dsh.frame_placement(model, data, f) for f in model.frame_names])
        out.append(dsh.frame_jacobians(model, data, model.frame_names))
        out.append(dsh.frame_jacobians(model, data, model.frame_names, reference="local"))
        out.append([dsh.center_of_mass(model, data), dsh.com_jacobian(model, data)])
    return out


def assert_same_model(a, b, configurations):
    assert a is not b
    for name in ATTRIBUTES:
        assert getattr(a, name) == getattr(b, name), name
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.collision_geometry() and len(a.collision_geometry()) == len(b.collision_geometry())
    for ka, kb in zip(kinematics(a, configurations), kinematics(b, configurations)):
        for x, y in zip(ka, kb):
            np.testing.assert_array_equal(x, y)  # bit for bit


@pytest.fixture(scope="module")
def configurations(icub):
    rng = np.random.default_rng(3)
    return [models.random_configuration(icub, rng) for _ in range(3)]


@pytest.mark.parametrize("how", ["pickle", "deepcopy", "copy"])
def test_icub_round_trip_is_the_same_model(icub, configurations, how):
    clone = {"pickle": lambda m: pickle.loads(pickle.dumps(m)), "deepcopy": copy.deepcopy, "copy": copy.copy}[how](icub)
    assert type(clone) is dsh.RobotModel
    assert clone.package_dirs == models.icub_package_dirs() and clone.urdf_path == str(models.icub_urdf())
    assert_same_model(icub, clone, configurations)
    # package:// meshes still resolve (package_dirs and the URDF's folder came along)
    assert [g.get("mesh_path") for g in clone.collision_geometry()] == [g.get("mesh_path") for g in icub.collision_geometry()]


def test_locked_joints_and_string_models_round_trip(icub_urdf, rng):
    locked = models.load_icub(locked_joints={"neck_yaw": 0.3, "l_elbow": 0.5})
    clone = pickle.loads(pickle.dumps(locked))
    assert clone.locked_joints == {"neck_yaw": 0.3, "l_elbow": 0.5} and "l_elbow" not in clone.joint_names
    assert_same_model(locked, clone, [models.random_configuration(locked, rng) for _ in range(2)])
    from_string = dsh.RobotModel.from_urdf_string(icub_urdf.read_text(), locked_joints={"torso_yaw": -0.1})
    clone = copy.deepcopy(pickle.loads(pickle.dumps(from_string)))
    assert clone.urdf_path == "" and clone.locked_joints == {"torso_yaw": -0.1}
    for name in ATTRIBUTES:
        assert getattr(clone, name) == getattr(from_string, name), name
    for a, b in zip(*(kinematics(m, [models.random_configuration(from_string, np.random.default_rng(1))])
                      for m in (from_string, clone))):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


def test_state_is_the_urdf_text_and_options(icub, icub_urdf):
    state = icub.__getstate__()
    assert set(state) == {"urdf_xml", "urdf_path", "package_dirs", "locked_joints"}
    assert state["urdf_xml"] == icub_urdf.read_text()
    assert state["package_dirs"] == models.icub_package_dirs() and state["locked_joints"] == {}


@pytest.mark.parametrize("change,message", [
    (lambda s: s.pop("urdf_xml"), r"RobotModel pickle state: missing field\(s\) 'urdf_xml'; expected exactly: "
                                  r"urdf_xml, urdf_path, package_dirs, locked_joints"),
    (lambda s: s.update(mass=1.0), r"RobotModel pickle state: unknown field\(s\) 'mass';"),
    (lambda s: (s.pop("package_dirs"), s.update(dirs=[])), r"missing field\(s\) 'package_dirs'; unknown field\(s\) 'dirs';"),
    (lambda s: s.update(locked_joints=["neck_yaw"]), r"RobotModel pickle state: field 'locked_joints' has the wrong type or size \(list\)"),
    (lambda s: s.update(locked_joints={"no_such_joint": 0.0}), r"locked joint 'no_such_joint' does not exist"),
    (lambda s: s.update(urdf_xml="<robot"), r"'.*model.urdf'"),
])
def test_bad_states_are_named(icub, change, message):
    state = dict(icub.__getstate__())
    change(state)
    model = dsh.RobotModel.__new__(dsh.RobotModel)
    with pytest.raises(ValueError, match=message):
        model.__setstate__(state)
    with pytest.raises(ValueError, match=r"RobotModel pickle state must be a dict of fields, got tuple"):
        dsh.RobotModel.__new__(dsh.RobotModel).__setstate__(("x",))


def forward_kinematics_in_worker(model, q):
    """Runs in the spawned worker: the unpickled model's placements, Jacobians and CoM at q."""
    data = model.create_data()
    dsh.forward_kinematics(model, data, q)
    return (np.array([dsh.frame_placement(model, data, f) for f in model.frame_names]),
            dsh.frame_jacobians(model, data, model.frame_names), dsh.center_of_mass(model, data), model.joint_names)


def test_model_crosses_to_a_spawned_worker(icub, configurations):
    q = configurations[0]
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        placements, jacobians, com, joints = pool.apply(forward_kinematics_in_worker, (icub, q))
    expected = forward_kinematics_in_worker(icub, q)
    np.testing.assert_array_equal(placements, expected[0])
    np.testing.assert_array_equal(jacobians, expected[1])
    np.testing.assert_array_equal(com, expected[2])
    assert joints == icub.joint_names


def test_robot_data_deepcopy_is_independent(icub, configurations):
    data = icub.create_data()
    dsh.forward_kinematics(icub, data, configurations[0])
    clone = copy.deepcopy(data)
    np.testing.assert_array_equal(clone.q, data.q)
    np.testing.assert_array_equal(dsh.frame_placement(icub, clone, "l_hand"), dsh.frame_placement(icub, data, "l_hand"))
    dsh.forward_kinematics(icub, data, configurations[1])  # the copy keeps its state
    np.testing.assert_array_equal(clone.q, configurations[0])
    assert not np.array_equal(clone.body_positions, data.body_positions)


def test_ik_data_deepcopy_keeps_targets_and_is_independent(icub):
    ik = WholeBodyIk(icub)
    data = ik.create_data()
    q = models.standing_configuration(icub)
    ik.set_targets_from_configuration(data, q)
    ik.set_target(data, "left_hand", position=[0.3, 0.1, 0.6])
    clone = copy.deepcopy(data)
    np.testing.assert_array_equal(clone.target_positions, data.target_positions)
    ik.set_target(data, "left_hand", position=[0.2, 0.1, 0.6])
    assert not np.array_equal(clone.target_positions, data.target_positions)
    a = ik.solve(clone, q)
    b = ik.solve(copy.copy(clone), q)  # the copy is this ik's data
    np.testing.assert_array_equal(a["q"], b["q"])
