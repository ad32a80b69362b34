"""The tick without a sensor dict (SensorLayout, GraspController.step_flat, RobotPort.step_controller,
the run loop's fast path) against the dict path on the same physics, and its bad input."""
import numpy as np
import pytest

from dshumanoid import models
from dshumanoid.control import SensorLayout
from dshumanoid.scenarios import grasp
from dshumanoid.sim import loop
from dshumanoid.sim.backend import MujocoBackend


@pytest.fixture(scope="module")
def icub():
    model = models.load_icub()
    return model, models.standing_configuration(model)


def _controller(icub, backend):
    model, q0 = icub
    return grasp.make_controller(model, q0, dt=backend.dt * 5)


def test_flat_tick_equals_the_dict_tick_through_approach_and_grasp(icub):
    backend = MujocoBackend(grasp.make_scene())
    a, b = _controller(icub, backend), _controller(icub, backend)
    port, d = backend.port, backend.data
    layout = port.sensor_layout(a.model, a.description)
    act = port.actuator_ids
    phases, worst = set(), 0.0
    for _ in range(700):                                  # 3.5 s: idle, approach, grasp with hand contacts
        sensors = port.read_sensors()
        read = layout.read(d.sensordata, backend.world.sample_time)
        for key, value in (("q", read.q), ("dq", read.dq), ("imu_quat", read.imu_quat), ("base_pos", read.base_pos),
                           ("object_pos", read.object_pos), ("object_ang_vel", read.object_ang_vel)):
            np.testing.assert_array_equal(value, sensors[key], err_msg=key)
        np.testing.assert_array_equal(read.hand_force, np.array([sensors["l_wrist_wrench"][:3],
                                                                  sensors["r_wrist_wrench"][:3]]))
        np.testing.assert_array_equal(read.foot_torque, np.array([sensors["l_ankle_wrench"][3:],
                                                                   sensors["r_ankle_wrench"][3:]]))
        command = a.step(sensors)
        scratch = d.ctrl.copy()
        status = b.step_flat(d.sensordata, backend.world.sample_time, layout, scratch)
        assert status == command.status
        backend.write_joint_targets(command.position)
        worst = max(worst, float(np.abs(scratch[act] - d.ctrl[act]).max()))
        phases.add(a.phase)
        backend.step(5)
    assert worst == 0.0
    assert {"approach", "grasp"} <= phases, phases
    assert np.abs(np.array(read.hand_force)).max() > 1.0       # the hands touched the box meanwhile


def test_the_run_loop_ticks_a_grasp_controller_flat_with_the_same_trajectory(icub):
    finals = []
    for fast in (True, False):
        backend = MujocoBackend(grasp.make_scene())
        model, q0 = icub
        c = grasp.make_controller(model, q0, dt=backend.world.control_dt)
        stats = loop.run(backend.world, {backend.port: c if fast else (lambda s, c=c: c.step(s))}, duration=1.0)
        assert stats.ticks == round(1.0 / backend.world.control_dt)
        assert (stats.io_s == 0.0) == fast                    # the flat tick reads and writes inside the tick
        finals.append(backend.data.qpos.copy())
    np.testing.assert_array_equal(finals[0], finals[1])


def test_port_step_controller_is_the_dict_tick_written_to_ctrl(icub):
    # the one-call convenience, with its own per-call layout and with one built once: both equal to
    # write_joint_targets(controller.step(read_sensors())) on a twin world
    worlds = [MujocoBackend(grasp.make_scene()) for _ in range(3)]
    ctrls = [_controller(icub, w) for w in worlds]
    layout = worlds[2].port.sensor_layout(ctrls[2].model, ctrls[2].description)
    for _ in range(300):                                  # 1.5 s: idle, approach, into the grasp
        command = ctrls[0].step(worlds[0].port.read_sensors())
        worlds[0].write_joint_targets(command.position)
        assert worlds[1].port.step_controller(ctrls[1]) == command.status
        assert worlds[2].port.step_controller(ctrls[2], layout) == command.status
        for w in worlds:
            w.step(5)
    assert ctrls[0].phase in ("approach", "grasp")        # the hands moved
    for w in worlds[1:]:
        np.testing.assert_array_equal(w.data.qpos, worlds[0].data.qpos)


def test_bad_layouts_and_command_arrays_are_named(icub):
    backend = MujocoBackend(grasp.make_scene())
    c = _controller(icub, backend)
    port, d = backend.port, backend.data
    n = d.sensordata.size
    good = port.sensor_layout(c.model, c.description)

    def layout(**change):
        lay = port.sensor_layout(c.model, c.description)
        for k, v in change.items():
            setattr(lay, k, v)
        return lay

    q = list(good.q)
    q[3] = n + 5
    with pytest.raises(ValueError, match=rf"SensorLayout.q\[3\] = {n + 5} is outside the {n} readings"):
        c.step_flat(d.sensordata, 0.0, layout(q=q), d.ctrl.copy())
    with pytest.raises(ValueError, match=r"SensorLayout.dq has 2 entries, the model has \d+ joints"):
        c.step_flat(d.sensordata, 0.0, layout(dq=[0, 1]), d.ctrl.copy())
    ft = [list(good.hand_ft[0]), list(good.hand_ft[1])]
    ft[1][4] = -2
    with pytest.raises(ValueError, match=r"SensorLayout.hand_ft\[1\] \(right\)\[4\] = -2 is outside"):
        c.step_flat(d.sensordata, 0.0, layout(hand_ft=ft), d.ctrl.copy())
    with pytest.raises(ValueError, match=r"object_pos: either every index is -1 \(no object\) or none"):
        c.step_flat(d.sensordata, 0.0, layout(object_pos=[-1, 0, 1]), d.ctrl.copy())
    with pytest.raises(ValueError, match="wrench_sign must be 1 or -1, got 0.5"):
        c.step_flat(d.sensordata, 0.0, layout(wrench_sign=0.5), d.ctrl.copy())
    ci = list(good.command_index)
    ci[0] = d.ctrl.size
    with pytest.raises(ValueError, match=rf"command_index\[0\] = {d.ctrl.size} is outside the {d.ctrl.size} commands"):
        c.step_flat(d.sensordata, 0.0, layout(command_index=ci), d.ctrl.copy())
    # the commands are written in place: a copy made for a wrong dtype would lose them silently
    with pytest.raises(ValueError, match="writable, contiguous float64 array .* got dtype float32"):
        c.step_flat(d.sensordata, 0.0, good, d.ctrl.astype(np.float32))
    frozen = d.ctrl.copy()
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        c.step_flat(d.sensordata, 0.0, good, frozen)
    with pytest.raises(ValueError, match="1-D float64 arrays, got 2-D"):
        c.step_flat(d.sensordata.reshape(1, -1), 0.0, good, d.ctrl.copy())
    # nothing was ticked by the refused calls
    assert c.joint_command.time == 0.0 and c.phase == "idle"


def test_a_port_without_the_models_joints_or_sensors_is_named(icub):
    model, _ = icub
    backend = MujocoBackend(grasp.make_scene(), joint_names=list(model.joint_names)[:5])
    with pytest.raises(ValueError, match=r"does not read model joint\(s\) \['"):
        backend.port.sensor_layout(model)
    full = MujocoBackend(grasp.make_scene())
    from dshumanoid.control import RobotDescription
    desc = RobotDescription.from_yaml_string(
        "hands:\n  left: {frame: l_hand_dh_frame, ft_sensor: l_wristt, ft_frame: l_hand}\n"
        "  right: {frame: r_hand_dh_frame, ft_sensor: r_wrist, ft_frame: r_hand}\n")
    with pytest.raises(ValueError, match="has no F/T sensor 'l_wristt'; it has: "):
        full.port.sensor_layout(model, desc)


def test_an_empty_layout_is_refused_not_read():
    with pytest.raises(ValueError, match="SensorLayout.q has 0 entries, the model has 3 joints"):
        SensorLayout().validate(3, 10, 10)
