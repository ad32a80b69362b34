"""MujocoBackend: standing under PD position control, sensors, pushes, bad input."""
import math
import time

import mujoco
import numpy as np
import pytest

from dshumanoid import sim as mujoco_sim
from dshumanoid.sim import SENSOR_KEYS, STANDING_JOINTS, MujocoBackend, RobotBackend, run

ROBOT_WEIGHT = 33.06 * 9.81


def quat_matrix(q):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


def feet_polygon_contains(backend, xy, margin=0.0):
    """xy inside the bounding box of both sole boxes (a conservative support region for a stance)."""
    m, d = backend.model, backend.data
    pts = []
    for name in ("l_sole_collision", "r_sole_collision"):
        g = m.geom(name).id
        R = d.geom_xmat[g].reshape(3, 3)
        for sx in (-1, 1):
            for sy in (-1, 1):
                pts.append((d.geom_xpos[g] + R @ (m.geom_size[g] * [sx, sy, 0]))[:2])
    pts = np.array(pts)
    return bool(np.all(xy >= pts.min(0) + margin) and np.all(xy <= pts.max(0) - margin))


def test_is_a_robot_backend(backend):
    assert isinstance(backend, RobotBackend)
    assert backend.dt == pytest.approx(0.001)
    assert len(backend.joint_names) == 32
    backend.reset()
    assert backend.time == 0.0
    s = backend.read_sensors()
    assert set(s) == set(SENSOR_KEYS)
    for k, v in s.items():
        assert isinstance(v, np.ndarray) and v.dtype == np.float64, k
    assert s["q"].shape == s["dq"].shape == s["tau"].shape == s["q_des"].shape == (32,)
    assert s["object_poses"].shape == (len(backend.object_names), 7)
    for ft in ("l_wrist", "r_wrist", "l_ankle", "r_ankle"):
        assert s[f"{ft}_wrench"].shape == (6,)


def test_stands_10_seconds_and_measures_real_time_factor(backend):
    """Knees bent, PD kp 300 kd 10, 1 kHz: stays up 10 s (reference facts)."""
    backend.reset()
    z0 = backend.read_sensors()["base_pos"][2]
    heights, tilts, com_inside = [], [], []
    t0 = time.perf_counter()
    for _ in range(100):
        backend.step(100)
        s = backend.read_sensors()
        heights.append(s["base_pos"][2])
        tilts.append(math.degrees(backend.base_tilt()))
        com_inside.append(feet_polygon_contains(backend, backend.robot_com()[:2]))
    wall = time.perf_counter() - t0
    print(f"standing: real-time factor {10.0 / wall:.1f}, final height {heights[-1]:.4f} m (start {z0:.4f}), "
          f"max tilt {max(tilts):.2f} deg")
    assert backend.time == pytest.approx(10.0)
    assert max(abs(h - z0) for h in heights) < 0.02
    assert max(tilts) < 6.0
    assert all(com_inside)
    assert backend.self_contacts() == []
    # still balanced at the end: base barely moving
    s = backend.read_sensors()
    assert np.linalg.norm(s["base_lin_vel"]) < 0.01 and np.linalg.norm(s["base_ang_vel"]) < 0.02
    assert 10.0 / wall > 2.0   # measured ~20x on one core; loose bound against regressions


def test_sensors_at_rest(backend):
    backend.reset()
    backend.step(3000)          # the initial sway settles in about 3 s
    s = backend.read_sensors()
    # joints near their targets (PD steady-state error tau/kp under gravity), at rest
    assert np.max(np.abs(s["q"] - s["q_des"])) < 0.05
    assert np.max(np.abs(s["dq"])) < 0.01
    for name, value in STANDING_JOINTS.items():
        assert s["q_des"][backend.joint_names.index(name)] == pytest.approx(value)
    # ankle F/T: the two vertical forces carry the robot minus its feet (0.77 kg)
    fz = s["l_ankle_wrench_world"][2] + s["r_ankle_wrench_world"][2]
    assert fz == pytest.approx(ROBOT_WEIGHT, rel=0.10)
    assert s["l_ankle_wrench_world"][2] > 0.4 * fz and s["r_ankle_wrench_world"][2] > 0.4 * fz
    # same wrench in the sensor frame (l_foot z points down: force along -z of the sensor)
    np.testing.assert_allclose(np.linalg.norm(s["l_ankle_wrench"][:3]), np.linalg.norm(s["l_ankle_wrench_world"][:3]))
    assert s["l_ankle_wrench"][2] < 0
    # ground truth: floor contact on each foot = ankle F/T + the foot's weight
    for side in "lr":
        contact = backend.contact_wrench(f"{side}_foot")
        foot_weight = backend.model.body(f"{side}_foot").mass[0] * 9.81
        assert contact[2] == pytest.approx(s[f"{side}_ankle_wrench_world"][2] + foot_weight, abs=0.5)
    # wrists: only the hand's weight (0.25 kg), pulling down
    for side in "lr":
        f = s[f"{side}_wrist_wrench_world"][:3]
        assert np.linalg.norm(f) == pytest.approx(0.248 * 9.81, rel=0.1)
        assert f[2] < -2.0
    # IMU on the base: orientation = base, gyro ~ 0, accelerometer = -gravity in the IMU frame
    np.testing.assert_allclose(s["imu_quat"], s["base_quat"], atol=1e-9)
    assert np.linalg.norm(s["imu_gyro"]) < 0.02
    assert np.linalg.norm(s["imu_acc"]) == pytest.approx(9.81, rel=0.02)
    np.testing.assert_allclose(quat_matrix(s["imu_quat"]) @ s["imu_acc"], [0, 0, 9.81], atol=0.3)
    # objects at rest on the table
    assert s["object_pos"] == pytest.approx(backend.object_pose("box")[0])
    assert np.linalg.norm(s["object_lin_vel"]) < 1e-3


def test_object_angular_velocity_is_read_in_the_world_frame(backend):
    """object_ang_vel: the box's angular velocity in world axes (the controller's omega_o of eq. 13),
    here of a box tilted 90 deg about x and spinning about its own z at 0.5 rad/s: world (0, -0.5, 0)."""
    backend.reset()
    m, d = backend.model, backend.data
    j = m.joint("box_free")
    qa, va = j.qposadr[0], j.dofadr[0]
    d.qpos[qa + 2] += 0.10                                     # clear of the table for the step
    d.qpos[qa + 3: qa + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]
    d.qvel[va: va + 6] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]        # a free joint's angular velocity: body axes
    mujoco.mj_forward(m, d)
    backend.step(1)
    s = backend.read_sensors()
    np.testing.assert_allclose(s["object_ang_vel"], [0.0, -0.5, 0.0], atol=1e-6)
    np.testing.assert_allclose(s["object_lin_vel"][:2], 0.0, atol=1e-6)


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)],
                         ids=["forwards", "backwards", "sideways"])
def test_push_of_3_Ns_at_the_pelvis_does_not_topple(backend, direction):
    backend.reset()
    backend.step(300)
    z0 = backend.read_sensors()["base_pos"][2]
    # 30 N for 0.1 s at the pelvis (root_link): 3 N.s
    backend.push("root_link", 30.0 * np.array(direction), 0.1)
    root = backend.model.body("root_link").id
    v0 = backend.read_sensors()["base_lin_vel"]
    assert backend.data.xfrc_applied[root, :3] == pytest.approx(30.0 * np.array(direction))
    backend.step(100)
    assert not backend.data.xfrc_applied.any()          # the push ended after 0.1 s
    dv = backend.read_sensors()["base_lin_vel"] - v0
    assert float(np.dot(dv, direction)) > 0.01          # it did push
    max_tilt = 0.0
    for _ in range(25):
        backend.step(100)
        max_tilt = max(max_tilt, math.degrees(backend.base_tilt()))
    s = backend.read_sensors()
    assert abs(s["base_pos"][2] - z0) < 0.03
    assert max_tilt < 15.0
    assert np.linalg.norm(s["base_lin_vel"]) < 0.05


def test_targets_move_joints(backend):
    backend.reset()
    backend.write_joint_targets({"l_elbow": 1.2, "r_shoulder_pitch": -0.5})
    backend.step(800)
    s = backend.read_sensors()
    assert s["q"][backend.joint_names.index("l_elbow")] == pytest.approx(1.2, abs=0.03)
    assert s["q"][backend.joint_names.index("r_shoulder_pitch")] == pytest.approx(-0.5, abs=0.05)
    # an array in joint order works too, and targets beyond a joint's range are clamped to it
    q = s["q_des"].copy()
    q[backend.joint_names.index("l_knee")] = 1.0          # range [-2.16, 0.07]
    backend.write_joint_targets(q)
    assert backend.read_sensors()["q_des"][backend.joint_names.index("l_knee")] == pytest.approx(0.06981317007977318)


def test_bad_targets_raise_and_write_nothing(backend):
    backend.reset()
    before = backend.data.ctrl.copy()
    with pytest.raises(ValueError, match="unknown joint 'l_elbw'"):
        backend.write_joint_targets({"l_elbow": 0.5, "l_elbw": 0.5})
    with pytest.raises(ValueError, match=r"shape \(31,\), expected \(32,\)"):
        backend.write_joint_targets(np.zeros(31))
    with pytest.raises(ValueError, match=r"shape \(2, 32\)"):
        backend.write_joint_targets(np.zeros((2, 32)))
    q = backend.read_sensors()["q_des"]
    q[backend.joint_names.index("r_knee")] = np.nan
    with pytest.raises(ValueError, match="non-finite joint target.*r_knee"):
        backend.write_joint_targets(q)
    with pytest.raises(ValueError, match="joint target for 'neck_yaw' is not finite"):
        backend.write_joint_targets({"neck_yaw": float("inf")})
    np.testing.assert_array_equal(backend.data.ctrl, before)
    with pytest.raises(ValueError, match="unknown body 'pelvis'"):
        backend.push("pelvis", [1, 0, 0], 0.1)
    with pytest.raises(ValueError, match="duration must be > 0"):
        backend.push("root_link", [1, 0, 0], 0.0)
    with pytest.raises(ValueError, match="unknown object 'cup'"):
        backend.object_pose("cup")
    with pytest.raises(ValueError, match="unknown site"):
        backend.site_pose("l_palm")


def test_joint_subset_and_bad_joint_names():
    b = MujocoBackend(joint_names=["l_elbow", "r_elbow"], control_substeps=2)
    assert b.joint_names == ("l_elbow", "r_elbow")
    assert b.dt == pytest.approx(0.002)
    b.write_joint_targets([1.0, 1.0])
    with pytest.raises(ValueError, match="not in this backend's joint_names"):
        b.write_joint_targets({"l_knee": 0.0})
    b.step(250)
    s = b.read_sensors()
    assert s["q"] == pytest.approx([1.0, 1.0], abs=0.03)
    assert b.time == pytest.approx(0.5)
    assert s["time"] == pytest.approx(0.499)      # sensors are sampled at the start of the last physics step
    assert b.data.qpos[b.model.joint("l_knee").qposadr[0]] == pytest.approx(-0.7, abs=0.05)   # held
    with pytest.raises(ValueError, match="unknown joint name"):
        MujocoBackend(joint_names=["l_elbow", "elbow"])
    with pytest.raises(ValueError, match="control_substeps"):
        MujocoBackend(control_substeps=0)


def test_run_loop_and_reset(backend):
    backend.reset()
    seen = []

    def controller(sensors):
        seen.append(float(sensors["time"]))
        return None if len(seen) < 5 else {"neck_pitch": -0.2}

    run(backend, 0.05, controller, callbacks=[lambda b: None])
    assert len(seen) == 50 and seen[0] == 0.0
    assert backend.read_sensors()["q_des"][backend.joint_names.index("neck_pitch")] == pytest.approx(-0.2)
    backend.push("root_link", [50, 0, 0], 0.5)
    backend.reset()
    assert backend.time == 0.0 and not backend.data.xfrc_applied.any()
    assert backend.read_sensors()["q_des"][backend.joint_names.index("neck_pitch")] == 0.0


# --- bad input (issue 11) --------------------------------------------------------------------

@pytest.mark.parametrize("n,message", [(-5, r"integer >= 0, got -5"), (2.7, r"integer >= 0, got 2.7 \(float\)"),
                                       (True, r"integer >= 0, got True \(bool\)")])
def test_step_counts_must_be_whole_and_non_negative(backend, n, message):
    backend.reset()
    t = backend.time
    with pytest.raises(ValueError, match=message):
        backend.step(n)
    with pytest.raises(ValueError, match=message):
        backend.port.step(n)
    assert backend.time == t
    backend.step(np.int64(2))  # NumPy integers are integers
    assert backend.time == pytest.approx(t + 2 * backend.dt)


def test_bad_object_poses_and_paths_are_named(backend):
    backend.reset()
    name = backend.object_names[0]
    p, _ = backend.object_pose(name)
    with pytest.raises(ValueError, match=rf"object '{name}': pose must be finite \(and the quaternion non-zero\)"):
        backend.set_object_pose(name, p, np.zeros(4))
    bad_after = backend.time + 0.01  # a path that turns NaN while the world runs
    backend.set_object_path(name, lambda t: (np.array([np.nan if t > bad_after else p[0], p[1], p[2]]), None))
    with pytest.raises(ValueError, match=rf"path of object '{name}' at t = 0.01.* position must be 3 finite numbers"):
        backend.step(10)
    backend.reset()
    backend.actors.clear()


def test_a_diverging_simulation_is_reported_not_reset_silently(backend, tmp_path, monkeypatch):
    """A push far too large: MuJoCo flags the accelerations and resets its state by itself."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to MUJOCO_LOG.TXT in the working directory
    backend.reset()
    backend.push("root_link", (1e30, 0.0, 0.0), 0.05)
    with pytest.raises(mujoco_sim.SimulationError, match=r"diverged between t = .* MuJoCo warned BADQACC"):
        backend.step(20)
    backend.actors.clear()
    backend.reset()
    backend.step(2)  # a reset world runs again
