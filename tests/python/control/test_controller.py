"""GraspController (issue 5): validation, never NaN, standing posture when the object is unreachable."""
import re

import numpy as np
import pytest

from dshumanoid import models
from dshumanoid._core.collision import CollisionModel
from dshumanoid._core.control import GraspController, GraspControllerSettings, JointCommand, RobotSensors


@pytest.fixture(scope="module")
def setup(icub, tmp_path_factory):
    q0 = models.standing_configuration(icub)
    cm = CollisionModel.from_robot(icub, cache_dir=str(tmp_path_factory.mktemp("collision_cache")))
    return icub, q0, cm


def make(setup, **kw):
    model, q0, cm = setup
    s = GraspControllerSettings()
    s.box_size = np.array([0.12, 0.20, 0.12])
    for k, v in kw.items():
        setattr(s, k, v)
    return GraspController(model, q0, models.foot_patches(model), cm, s)


def sensors(model, q0, t=0.0, obj=(2.0, 0.0, 0.5)):
    return {
        "time": np.array(t), "q": q0[7:].copy(), "dq": np.zeros(len(q0) - 7), "imu_quat": q0[3:7].copy(),
        "imu_gyro": np.zeros(3), "l_ankle_wrench": np.array([0, 0, 160.0, 0, 0, 0]),
        "r_ankle_wrench": np.array([0, 0, 160.0, 0, 0, 0]), "l_wrist_wrench": np.zeros(6), "r_wrist_wrench": np.zeros(6), "base_pos": q0[:3].copy(), "base_quat": q0[3:7].copy(),
        "object_pos": np.array(obj, float), "object_quat": np.array([1.0, 0, 0, 0]), "object_lin_vel": np.zeros(3),
    }


def test_unreachable_object_gives_standing_command(setup):
    model, q0, _ = setup
    c = make(setup)
    for k in range(100):
        out = c.step(sensors(model, q0, 0.005 * k)).position
        assert np.all(np.isfinite(out))
    assert c.phase == "idle"
    assert not c.info()["reachable"]
    np.testing.assert_allclose(out, q0[7:], atol=1e-4)


def test_reachable_object_starts_approach_and_moves_hands(setup):
    model, q0, _ = setup
    c = make(setup)
    # the sensor world differs from the controller world by a shift: the object is given in it
    shift = np.array([1.0, -0.5, 0.0])
    phases = set()
    for k in range(400):
        s = sensors(model, q0, 0.005 * k, obj=np.array([0.31, 0.0, 0.55]) + shift)
        s["base_pos"] = s["base_pos"] + shift
        out = c.step(s).position
        phases.add(c.phase)
    assert "approach" in phases
    assert c.info()["tau_x"] > 0.5
    assert np.max(np.abs(out - q0[7:])) > 0.05  # the arms moved
    np.testing.assert_allclose(c.info()["object"]["pos"], [0.31, 0.0, 0.55], atol=1e-9)


def test_never_nan_under_random_inputs(setup, rng):
    model, q0, _ = setup
    c = make(setup)
    for k in range(300):
        s = sensors(model, q0, 0.005 * k, obj=rng.uniform([-0.5, -0.6, 0.0], [1.0, 0.6, 1.2]))
        s["q"] = q0[7:] + rng.normal(scale=0.1, size=model.njoints)
        s["l_wrist_wrench_world"] = rng.normal(scale=50.0, size=6)
        s["r_wrist_wrench_world"] = rng.normal(scale=50.0, size=6)
        s["object_lin_vel"] = rng.normal(scale=1.0, size=3)
        quat = rng.normal(size=4)
        s["object_quat"] = quat / np.linalg.norm(quat)
        out = c.step(s).position
        assert out.shape == (model.njoints,) and np.all(np.isfinite(out))
        assert not c.info()["collision"] or np.all(np.isfinite(c.command))


@pytest.mark.parametrize("key,value", [
    ("q", np.zeros(5)),
    ("q", np.full(32, np.nan)),
    ("base_quat", np.array([1.0, 1.0, 0.0, 0.0])),
    ("object_pos", np.array([np.inf, 0.0, 0.0])),
    ("object_quat", np.array([np.nan, 0, 0, 1.0])),
    ("time", np.array(np.nan)),
    ("l_wrist_wrench", np.array([1.0, 2.0])),
    ("dq", np.zeros(3)),
    ("imu_quat", np.array([0.5, 0.0, 0.0, 0.0])),
    ("imu_gyro", np.array([np.nan, 0.0, 0.0])),
    ("r_ankle_wrench", np.array([0.0, np.inf, 0.0, 0.0, 0.0, 0.0])),
    ("object_ang_vel", np.array([0.0, np.nan, 0.0])),
    ("object_ang_vel", np.zeros(2)),
])
def test_bad_sensor_input_raises_value_error(setup, key, value):
    model, q0, _ = setup
    c = make(setup)
    good = c.step(sensors(model, q0, 0.0)).position
    s = sensors(model, q0, 0.005)
    s[key] = value
    with pytest.raises(ValueError):
        c.step(s)
    np.testing.assert_allclose(c.step(sensors(model, q0, 0.01)).position, good, atol=1e-6)  # nothing broke


def test_step_returns_a_typed_command(setup):
    """The tick's JointCommand: the joint targets, the time of the sensors it answers, why (status);
    NumPy takes it as its position array."""
    model, q0, _ = setup
    c = make(setup)
    cmd = c.step(sensors(model, q0, 0.0))
    assert isinstance(cmd, JointCommand)
    assert (cmd.status, cmd.held, cmd.time, len(cmd)) == ("tracking", False, 0.0, model.njoints)
    np.testing.assert_array_equal(np.asarray(cmd), cmd.position)
    np.testing.assert_array_equal(cmd.position, c.command[7:])
    assert np.asarray(cmd, dtype=np.float32).dtype == np.float32
    cmd2 = c.step(sensors(model, q0, 0.005))
    assert cmd2.time == 0.005 and cmd.time == 0.0, "a command is a copy, not a view of the controller"
    assert c.joint_command.time == 0.005


def test_typed_sensors_give_the_commands_of_the_dict(setup):
    """RobotSensors.from_dict picks the F/T readings by the description's names; a controller fed the
    typed sensors gives the same commands as one fed the dicts."""
    model, q0, _ = setup
    a, b = make(setup), make(setup)
    for k in range(140):  # the approach starts after 0.5 s
        d = sensors(model, q0, 0.005 * k, obj=(0.31, 0.0, 0.55))
        d["l_wrist_wrench"] = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
        typed = RobotSensors.from_dict(d)
        np.testing.assert_array_equal(typed.hand_force[0], [1.0, 2.0, 3.0])
        np.testing.assert_array_equal(typed.hand_torque[0], [0.1, 0.2, 0.3])
        np.testing.assert_array_equal(typed.foot_force, [[0, 0, 160.0], [0, 0, 160.0]])
        np.testing.assert_array_equal(a.step(d).position, b.step(typed).position)
    assert a.phase == b.phase == "approach"
    s = RobotSensors.from_dict(sensors(model, q0))
    with pytest.raises(ValueError, match=r"hand_force must have shape \(2, 3\)"):
        s.hand_force = np.zeros(3)
    with pytest.raises(ValueError, match="r_ankle_wrench"):
        bad = sensors(model, q0)
        del bad["r_ankle_wrench"]
        RobotSensors.from_dict(bad)
    with pytest.raises(ValueError, match="must be a dict .* or a RobotSensors, got list"):
        a.step([1.0])


def refused_command_run(controller, model, q0):
    """Squeeze with no force measured (the hands end in each other), from 6 s the box taken away at 0.5 m/s: the
    number of refused ticks, the largest distance from the kept command to the next tick's hand target,
    and the largest one-tick move of the commanded hands within 1 s after a refused tick [m]."""
    box = np.array([0.31, 0.0, 0.56])
    refused, gaps, jumps = 0, [0.0], [0.0]
    last_cmd, last_refused_at = None, -1.0
    for k in range(int(9.0 / 0.005)):
        t = 0.005 * k
        cmd = controller.step(sensors(model, q0, t, obj=box + [0.5 * max(0.0, t - 6.0), 0.0, 0.0]))
        i = controller.info()
        # the typed command says why it was kept
        assert cmd.held == (i["collision"] or i["ik_failed"])
        assert cmd.status == ("collision" if i["collision"] else "ik_failed" if i["ik_failed"] else "tracking")
        if last_cmd is not None and t - last_refused_at <= 1.0:
            jumps.append(np.linalg.norm(i["commanded_hand_pos"] - last_cmd, axis=1).max())
            if t - last_refused_at < 0.0051:
                gaps.append(np.linalg.norm(i["hand_target"] - last_cmd, axis=1).max())
        if i["collision"] or i["ik_failed"]:
            refused += 1
            last_refused_at = t
        last_cmd = i["commanded_hand_pos"].copy()
    return refused, max(gaps), max(jumps)


def test_refused_commands_leave_no_hand_target_jump(setup):
    """The collision gate refuses the squeezing hands tick after tick; the grasp-DS goes on from the
    kept command (re-synced), so the next target is within a centimetre of it and the command does
    not jump when it moves again (before, open loop: 8.7 cm and 5.9 cm)."""
    model, q0, _ = setup
    c = make(setup, ik_collision_distance=0.0)  # the IK's own collision rows off: the gate is their fallback
    refused, gap, jump = refused_command_run(c, model, q0)
    assert refused > 50, refused        # the gate did refuse (the test can tell)
    assert gap < 0.01, gap              # [m] kept command -> next hand target
    assert jump < 0.01, jump            # [m] one tick of the commanded hands after a refusal
    assert c.phase in ("release", "idle") and c.info()["tau_x"] < 0.5


def test_with_collision_rows_in_the_ik_the_squeezing_hands_are_never_refused(setup):
    """The same squeeze with the IK's collision rows (the default ik_collision_distance): the hands stop at the
    margin instead of going into each other, so the gate has nothing to refuse (the test above: > 50 ticks)."""
    model, q0, _ = setup
    c = make(setup)
    assert c.settings.ik_collision_distance > 0.0
    refused, _, jump = refused_command_run(c, model, q0)
    assert refused == 0, refused
    assert jump < 0.01, jump


def test_object_angular_velocity_is_optional(setup):
    model, q0, _ = setup
    a, b = make(setup), make(setup)
    for k in range(5):
        s = sensors(model, q0, 0.005 * k, obj=(0.31, 0.0, 0.55))
        np.testing.assert_array_equal(a.step(s).position, b.step({**s, "object_ang_vel": np.zeros(3)}).position)


def test_missing_key_raises_value_error(setup):
    model, q0, _ = setup
    c = make(setup)
    s = sensors(model, q0)
    del s["object_pos"]
    with pytest.raises(ValueError, match="object_pos"):
        c.step(s)


def test_bad_settings_rejected(setup):
    with pytest.raises(ValueError):
        make(setup, dt=0.0)
    with pytest.raises(ValueError):
        make(setup, ik_iterations=0)


def test_tick_time_breakdown(setup):
    """Each stage is timed on its own clock: estimation, behaviours, IK and gate every tick, the
    reachability check every check_period on two ticks (the warm-started IK iterations, then the
    evaluation of the posture they reached); the stages fit in the tick."""
    model, q0, _ = setup
    c = make(setup)
    checks = 0
    for k in range(40):
        c.step(sensors(model, q0, 0.005 * k, obj=(0.31, 0.0, 0.55)))
        info = c.info()
        st = info["stage_seconds"]
        assert set(st) == {"validate", "estimate", "feasibility", "supervise", "behaviours", "ik", "gate", "command"}
        for stage in ("estimate", "behaviours", "ik", "gate"):
            assert st[stage] > 0, stage
        assert sum(st.values()) <= info["seconds"]
        checks += st["feasibility"] > 1e-6  # an IK or a collision test: microseconds, not the clock's nanoseconds
    assert checks == pytest.approx(2 * 40 * c.settings.dt / c.settings.check_period, abs=2)


def test_supervisor_transitions_are_data(setup):
    """The manipulation region's table: every state is left by some row, and each row names its guard."""
    c = make(setup)
    rows = c.transitions
    manip = [r for r in rows if r[0] == "manipulation"]
    assert {r[1] for r in manip} == {"idle", "approach", "grasp", "lift", "hold", "place", "release"}
    assert all(r[2] for r in manip)
    assert ("manipulation", "idle", "object reachable", "approach") in manip


def test_shipped_robot_description_is_the_controllers_default(setup):
    """dshumanoid/data/robots/icub.yaml loads, passes the model check and equals the C++ defaults."""
    from dshumanoid._core.control import RobotDescription

    model, q0, _ = setup
    shipped, default = RobotDescription.from_yaml(str(models.ICUB_DESCRIPTION)), RobotDescription()
    shipped.check(model)
    for key in ("name", "base_frame", "imu_frame", "pelvis_frame", "torso_frame", "head_frame"):
        assert getattr(shipped, key) == getattr(default, key), key
    np.testing.assert_array_equal(shipped.base_forward, default.base_forward)
    for limbs in ("feet", "hands"):
        for a, b in zip(getattr(shipped, limbs), getattr(default, limbs)):
            assert (a.frame, a.ft_sensor, a.ft_frame) == (b.frame, b.ft_sensor, b.ft_frame)
    c = make(setup)
    assert c.description.hands[0].frame == "l_hand_dh_frame"
    with pytest.raises(ValueError, match="hands.left.frame"):
        RobotDescription.from_yaml_string("hands:\n  left: {frame: nope}\n").check(model)


def test_robot_description_file_errors(tmp_path):
    from dshumanoid._core.control import RobotDescription
    with pytest.raises(ValueError, match=r"robot description: key 'imu_frame' appears twice \(lines 1 and 2\)"):
        RobotDescription.from_yaml_string("imu_frame: a\nimu_frame: b\n")
    with pytest.raises(ValueError, match=r"robot description: key 'frame' appears twice \(lines 3 and 4\)"):
        RobotDescription.from_yaml_string("feet:\n  left:\n    frame: l_sole\n    frame: r_sole\n")
    with pytest.raises(ValueError, match="is a directory"):
        RobotDescription.from_yaml(str(tmp_path))
    with pytest.raises(FileNotFoundError, match="no such file"):
        RobotDescription.from_yaml(str(tmp_path / "none.yaml"))


def test_walk_requests_drive_the_locomotion_region(setup):
    """request_walk starts the walk from stand (idle hands), request_stop ends it; the rows are data."""
    model, q0, _ = setup
    c = make(setup, auto_grasp=False)
    loco = [r for r in c.transitions if r[0] == "locomotion"]
    assert ("locomotion", "stand", "walk requested", "walk") in loco
    assert ("locomotion", "walk", "walk stopped", "stand") in loco
    c.step(sensors(model, q0, 0.0))
    assert c.locomotion == "stand" and c.walk_state == "idle"
    c.request_walk(0.5, 0.0, 0.0)  # saturated at walk_speed_limits
    c.step(sensors(model, q0, 0.005))
    info = c.info()
    assert c.locomotion == "walk" and info["walk_state"] == "start"
    assert np.allclose(info["walk_requested_velocity"], [0.3, 0.0, 0.0])
    assert info["stance"] == "right" and 0.0 <= info["walk_phase"] < 1.0
    c.request_stop()
    c.step(sensors(model, q0, 0.01))
    assert np.allclose(c.info()["walk_requested_velocity"], 0.0)


@pytest.mark.parametrize("args", [(float("nan"), 0.0, 0.0), (0.0, float("inf"), 0.0), (0.0, 0.0, float("nan"))])
def test_bad_walk_request_raises_value_error_and_changes_nothing(setup, args):
    model, q0, _ = setup
    c = make(setup, auto_grasp=False)
    c.step(sensors(model, q0, 0.0))
    with pytest.raises(ValueError, match=r"WalkBehaviour.request: the velocity \(vx, vy, yaw rate\) must be finite"):
        c.request_walk(*args)
    c.step(sensors(model, q0, 0.005))
    assert c.locomotion == "stand"


@pytest.mark.parametrize("at", [(float("nan"), 0.0), (0.0, float("inf"))])
def test_bad_place_point_raises_value_error_and_changes_nothing(setup, at):
    model, q0, _ = setup
    c = make(setup, auto_grasp=False)
    c.step(sensors(model, q0, 0.0))
    with pytest.raises(ValueError, match=r"request_place: at\[[01]\] = (nan|inf) is not finite"):
        c.request_place(np.array(at))
    c.step(sensors(model, q0, 0.005))
    assert c.info()["place_requested"] is False
    c.request_place(np.array([0.3, 0.0]))
    c.step(sensors(model, q0, 0.01))
    assert c.info()["place_requested"] is True, "a good point is taken (nothing held: it waits for Hold)"


def test_bad_walk_settings_rejected(setup):
    for name, value, text in [("step_time", 0.0, "GraspControllerSettings.step_time must be in [0.05, 5] [s], got 0"),
                              ("swing_height", -0.01, "GraspControllerSettings.swing_height must be in [0, 0.2] [m]"),
                              ("walk_stop_steps", 0, "GraspControllerSettings.walk_stop_steps must be in [1, 100]"),
                              ("walk_compliance", -0.1, "GraspControllerSettings.walk_compliance must be in [0, 1]"),
                              ("walk_landing_correction_rate", 2.0,
                               "GraspControllerSettings.walk_landing_correction_rate must be in [0, 1]")]:
        with pytest.raises(ValueError, match=re.escape(text)):
            make(setup, **{name: value})


def test_every_accessor_works_before_the_first_tick_and_after_a_reset():
    # info() read the estimated base from an empty vector before the first tick: a segfault (a subprocess
    # here, so a crash fails this test instead of killing pytest)
    import subprocess
    import sys
    code = """
import numpy as np
from dshumanoid import models
from dshumanoid._core.control import GraspController
m = models.load_icub(); q0 = models.standing_configuration(m)
c = GraspController(m, q0, models.foot_patches(m))
for when in ("before the first tick", "after reset"):
    i = c.info()
    assert np.allclose(i["estimated_base_pos"], q0[:3]) and np.allclose(i["estimated_base_quat"], q0[3:7]), when
    assert i["phase"] == "idle" and i["locomotion"] == "stand", when
    assert np.allclose(c.command, q0) and np.allclose(c.joint_command.position, q0[7:]), when
    assert c.tick_seconds.shape == (9,) and c.world_transform.shape == (4, 4), when
    assert c.walk_state == "idle" and c.model.njoints == len(q0) - 7, when
    c.reset()
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", (proc.returncode, proc.stderr[-2000:])


def test_guided_walking_arms_yield_to_the_wrist_force_and_settle_back(setup):
    """The arm admittance of guided walking: the idle hands' targets move with the wrist force (bounded by
    max_arm_offset), not without guidance, and settle back to standing when the guidance ends."""
    model, q0, _ = setup
    c = make(setup, auto_grasp=False, collision_check=False)
    pulled = dict(sensors(model, q0), l_wrist_wrench=np.array([0.0, 60.0, 60.0, 0, 0, 0]),
                  r_wrist_wrench=np.array([0.0, 60.0, 60.0, 0, 0, 0]))
    t = 0.0
    c.step(sensors(model, q0, t))                   # the bias: no force
    for _ in range(200):                            # a pull without guidance: the arms stay stiff
        t += 0.005
        c.step({**pulled, "time": np.array(t)})
    assert np.abs(c.info()["arm_offset"]).max() == 0.0
    for _ in range(400):                            # let go: the bias (which took the pull) back to no force
        t += 0.005
        c.step(sensors(model, q0, t))
    c.request_guided_walk(max_arm_offset=0.05)      # the bias is held from now on
    for _ in range(600):                            # 3 s = 10 time constants
        t += 0.005
        c.step({**pulled, "time": np.array(t)})
    off = c.info()["arm_offset"]
    assert off.shape == (2, 3) and np.all(off[:, 2] == 0.0)            # horizontal only
    assert np.linalg.norm(off, axis=1) == pytest.approx([0.05, 0.05], abs=1e-4)   # the bound, reached
    c.request_stop()
    for _ in range(600):
        t += 0.005
        c.step({**sensors(model, q0, t)})
    assert np.linalg.norm(c.info()["arm_offset"], axis=1).max() < 1e-5


@pytest.mark.parametrize("how, reason", [("request_release", "requested"), ("box_out_of_reach", "unreachable")])
def test_release_reason_names_the_guard_that_let_go(setup, how, reason):
    """info()["release_reason"]: '' until the hands let go, then the guard that moved Grasp to Release; a new
    Approach clears it. The robot follows its command exactly (no simulator)."""
    model, q0, _ = setup
    c = make(setup)
    q, obj = q0.copy(), np.array([0.31, 0.0, 0.55])
    phases = []
    for k in range(1500):
        c.step(sensors(model, q, 0.005 * k, obj=obj))
        q[7:] = np.asarray(c.command)[7:]
        if not phases or phases[-1] != c.phase:
            phases.append(c.phase)
            if c.phase in ("approach", "grasp"):
                assert c.info()["release_reason"] == "", (c.phase, c.info()["release_reason"])
        if c.phase == "grasp" and "release" not in phases:
            if how == "request_release":
                c.request_release()
            else:
                obj = np.array([1.5, 0.0, 0.55])   # taken out of reach
        if c.phase == "release":
            break
    assert phases[-3:] == ["approach", "grasp", "release"], phases
    assert c.info()["release_reason"] == reason
    if how == "request_release":   # the box still in reach: auto_grasp reaches again, and Approach clears the reason
        for k in range(k + 1, k + 400):
            c.step(sensors(model, q, 0.005 * k, obj=obj))
            q[7:] = np.asarray(c.command)[7:]
            if c.phase == "approach":
                break
        assert c.phase == "approach" and c.info()["release_reason"] == "", (c.phase, c.info()["release_reason"])
