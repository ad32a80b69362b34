"""State estimation (stance-leg kinematics + IMU) against MuJoCo's ground truth: standing, under a
push, and while the robot shifts its weight and lifts one foot, then the other (joint targets
from the IK's runtime task set: the stance foot hard, the swing foot a soft task)."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core import control, ik as dik

from dshumanoid.sim import MujocoBackend  # noqa: E402  (first: it picks the GL back-end before mujoco loads)
import mujoco  # noqa: E402

# Goals of the controller-architecture issue.
TILT_ERROR = 0.01       # [rad]
COM_VEL_RMS = 0.03      # [m/s]
DRIFT_PER_SWITCH = 0.005  # [m]
SHIFT = 0.55  # CoM shifted this fraction of the way to the stance sole's centre (lateral only)


def rotation_angle(qa, qb):
    """Angle [rad] of the rotation between two unit quaternions (w, x, y, z)."""
    return 2.0 * np.arccos(min(1.0, abs(float(np.dot(qa, qb)))))


@pytest.fixture(scope="module")
def robot():
    model = models.load_icub()
    return model, models.standing_configuration(model)


def run_with_estimator(model, q0, duration, targets=None, pushes=()):
    """PD-standing (or following targets(t) -> joints) simulation with the estimator ticked at
    200 Hz; returns arrays of estimated and true base position, orientation error, CoM velocity
    and contact flags."""
    backend = MujocoBackend()
    for t, body, force, dur in pushes:
        backend.push(body, force, dur, start=t)
    est = control.StateEstimator(model)
    pos, quat = backend.base_pose()
    q_fix = q0.copy()
    q_fix[:3], q_fix[3:7] = pos, quat  # the localisation fix at the start
    est.reset(q_fix)
    out = {k: [] for k in ("t", "pos", "true_pos", "ori_err", "com_vel", "true_com_vel", "com", "true_com", "contact")}
    root = backend.model.body("root_link").id
    every = 5
    for k in range(int(round(duration / backend.dt))):
        if targets is not None and k % every == 0:
            backend.write_joint_targets(targets(backend.time))
        backend.step()
        if k % every:
            continue
        s = backend.read_sensors()
        e = est.update(s)
        mujoco.mj_subtreeVel(backend.model, backend.data)
        p, q = backend.base_pose()
        out["t"].append(float(s["time"]))
        out["pos"].append(e["base_pos"])
        out["true_pos"].append(p)
        out["ori_err"].append(rotation_angle(e["base_quat"], q))
        out["com_vel"].append(e["com_velocity"])
        out["true_com_vel"].append(backend.data.subtree_linvel[root].copy())
        out["com"].append(e["com"])
        out["true_com"].append(backend.robot_com())
        out["contact"].append(e["contact"])
    return {k: np.array(v) for k, v in out.items()}


def check_goals(r, skip=0.2):
    """Orientation error and CoM velocity RMS after the first `skip` seconds (settling)."""
    m = r["t"] > skip
    assert r["ori_err"][m].max() <= TILT_ERROR, r["ori_err"].max()
    rms = np.sqrt(np.mean(np.sum((r["com_vel"][m] - r["true_com_vel"][m]) ** 2, axis=1)))
    assert rms <= COM_VEL_RMS, rms
    return rms


def test_standing_estimate_matches_ground_truth(robot):
    model, q0 = robot
    r = run_with_estimator(model, q0, 3.0)
    check_goals(r)
    assert np.all(r["contact"][r["t"] > 0.2]), "both feet in contact while standing (after touching down)"
    assert np.abs(r["pos"] - r["true_pos"]).max() < 0.005
    assert np.abs(r["com"] - r["true_com"]).max() < 0.01  # model vs MuJoCo mass distribution


def test_estimate_under_a_push(robot):
    """A 60 N push on the chest for 0.2 s: the robot sways (CoM speed well above the error goal)."""
    model, q0 = robot
    r = run_with_estimator(model, q0, 3.0, pushes=[(1.0, "chest", (60.0, 0.0, 0.0), 0.2)])
    peak = np.linalg.norm(r["true_com_vel"], axis=1).max()
    assert peak > 3 * COM_VEL_RMS, f"the push hardly moved the robot ({peak:.3f} m/s)"
    check_goals(r)


def single_support_targets(model, q0, stance, lift):
    """Joint targets (njoints,) with the CoM over the `stance` sole and the other foot raised by
    `lift` [m], from the IK's runtime task set (stance foot hard, swing foot soft)."""
    ik = dik.WholeBodyIk(model)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, q0)
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    feet = {"left_foot": "l_sole", "right_foot": "r_sole"}
    swing = "right_foot" if stance == "left_foot" else "left_foot"
    ik.set_hard(data, swing, False)
    ik.set_weight(data, swing, 10.0)
    T_swing = dsh.frame_placement(model, d, feet[swing])
    ik.set_target(data, swing, position=T_swing[:3, 3] + [0.0, 0.0, lift])
    T_stance = dsh.frame_placement(model, d, feet[stance])
    patch = dict(models.foot_patches(model))[feet[stance]]
    centre = T_stance[:3, :3] @ patch.mean(axis=0) + T_stance[:3, 3]  # of the stance sole's patch
    c = dsh.center_of_mass(model, d)
    ik.set_target(data, "com", position=[c[0], c[1] + SHIFT * (centre[1] - c[1]), c[2]])
    q = q0
    for _ in range(5):
        r = ik.solve(data, q)
        q = r["q"]
    assert r["hard_met"], r
    assert ik.task_names[ik.base_elimination_task(data)] == stance
    return q[7:]


def test_estimate_while_shifting_weight_and_lifting_each_foot(robot):
    model, q0 = robot
    stand = q0[7:]
    keys = [(0.0, stand), (1.0, stand)]
    t = 1.0
    for stance in ("left_foot", "right_foot"):
        shift = single_support_targets(model, q0, stance, 0.0)
        lifted = single_support_targets(model, q0, stance, 0.02)
        for dt, q in ((2.0, shift), (1.0, lifted), (0.8, lifted), (1.0, shift), (2.0, stand)):
            t += dt
            keys.append((t, q))

    def targets(time):
        for (t0, a), (t1, b) in zip(keys, keys[1:]):
            if time < t1:
                s = np.clip((time - t0) / (t1 - t0), 0.0, 1.0)
                s = s * s * (3 - 2 * s)
                return (1 - s) * a + s * b
        return keys[-1][1]

    r = run_with_estimator(model, q0, t + 0.5, targets)
    settled = r["t"] > 0.2  # the first tick precedes the touch-down
    contact = r["contact"][settled]
    # Open-loop PD on the weight shifts rocks the robot: a foot leaves the ground at least once
    # (closed-loop balance is the walking controller's job).
    assert (~contact).any(), "no foot left the ground"
    switches = np.flatnonzero(np.any(contact[1:] != contact[:-1], axis=1)) + 1 + np.argmax(settled)
    assert len(switches) >= 2, "a lift-off and a touch-down"
    check_goals(r)
    err = r["pos"] - r["true_pos"]
    for i in switches:  # the position error changes little across each touch-down / lift-off
        before, after = err[max(0, i - 10)], err[min(len(err) - 1, i + 10)]
        assert np.linalg.norm(after - before) <= DRIFT_PER_SWITCH, (r["t"][i], before, after)
    assert np.linalg.norm(err[-1]) <= DRIFT_PER_SWITCH * len(switches)


def test_bad_input_is_rejected_naming_the_field(robot):
    model, q0 = robot
    est = control.StateEstimator(model)
    est.reset(q0)
    n = model.njoints
    good = {"time": 0.0, "q": q0[7:], "dq": np.zeros(n), "imu_quat": [1.0, 0, 0, 0], "imu_gyro": np.zeros(3),
            "l_ankle_wrench": np.zeros(6), "r_ankle_wrench": np.zeros(6)}
    est.update(good)
    for key, value, words in (("q", np.full(n, np.nan), "not finite"), ("imu_quat", [2.0, 0, 0, 0], "unit quaternion"),
                              ("dq", np.zeros(3), "entries"), ("l_ankle_wrench", [np.inf, 0, 0], "left foot")):
        with pytest.raises(ValueError, match=words):
            est.update({**good, key: value})
    # another robot's feet sensors by name; a missing one is named
    renamed = {k: v for k, v in good.items() if not k.endswith("_wrench")}
    renamed.update(left_foot_ft_wrench=np.zeros(6), right_foot_ft_wrench=np.zeros(6))
    est.update(renamed, foot_ft_sensors=("left_foot_ft", "right_foot_ft"))
    with pytest.raises(ValueError, match="right_foot_ft_wrench"):
        est.update({k: v for k, v in renamed.items() if k != "right_foot_ft_wrench"},
                   foot_ft_sensors=("left_foot_ft", "right_foot_ft"))
    with pytest.raises(ValueError, match="contact_on"):
        s = control.EstimatorSettings()
        s.contact_off = 50.0
        control.StateEstimator(model, s)
