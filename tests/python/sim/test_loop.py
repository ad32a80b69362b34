"""The run loop (dshumanoid.sim.loop.run): controllers keyed by robot, control period, actors every
physics step, callbacks, per-controller timing."""
import math

import numpy as np
import pytest

from dshumanoid.sim import STANDING_JOINTS, Push, RobotPlacement, RobotPort, World, WorldSettings, run


@pytest.fixture(scope="module")
def world():
    robots = (RobotPlacement("a", "a/", xy=(-0.6, 0.0)), RobotPlacement("b", "b/", xy=(0.6, 0.0), yaw=math.pi))
    return World(WorldSettings(robots=robots, tables=(), boxes=(), control_substeps=5))


def test_each_controller_gets_its_robots_sensors_every_control_period(world):
    world.reset()
    assert world.control_dt == pytest.approx(0.005)
    seen = {"a": [], "b": []}

    def recorder(name, target=None):
        def controller(sensors):
            seen[name].append((float(sensors["time"]), sensors["base_pos"][0]))
            return target
        return controller

    class Stepper:                       # an object with .step(sensors), as the C++ controllers
        def step(self, sensors):
            return recorder("b", {"r_elbow": 1.0})(sensors)

    ticks = []
    stats = run(world, {"a": recorder("a"), "b": Stepper()}, duration=0.1, callbacks=[lambda w: ticks.append(w.time)])
    assert stats.ticks == 20 and len(ticks) == 20
    np.testing.assert_allclose(ticks, 0.005 * np.arange(1, 21))
    for name, x in (("a", -0.6), ("b", 0.6)):
        t, bx = np.array(seen[name]).T
        assert len(t) == 20
        # sampled at the start of the last physics step of the previous period (t = 0 at first)
        np.testing.assert_allclose(t[1:], 0.005 * np.arange(1, 20) - 0.001, atol=1e-12)
        np.testing.assert_allclose(bx, x, atol=0.01)
    b = world.robot("b")
    assert b.read_sensors()["q_des"][b.joint_names.index("r_elbow")] == pytest.approx(1.0)
    a = world.robot("a")
    assert a.read_sensors()["q_des"][a.joint_names.index("r_elbow")] == pytest.approx(STANDING_JOINTS["r_elbow"])
    assert stats.controller_s["a"].shape == stats.controller_s["b"].shape == (20,)
    assert stats.sim_time == pytest.approx(0.1)
    s = stats.summary()
    assert set(s) >= {"controller_a", "controller_b", "physics_s", "real_time_factor"}
    assert s["controller_a"]["max_ms"] >= s["controller_a"]["p95_ms"] >= 0


def test_uncontrolled_robot_and_a_port_with_a_joint_subset(world):
    world.reset()
    calls = []
    port = RobotPort(world, "a", joint_names=["l_elbow"])

    def controller(sensors):
        calls.append(sensors["q"].shape)
        return [0.9]

    stats = run(world, {port: controller, "b": None}, duration=0.5)
    assert set(stats.controller_s) == {"a"} and calls[0] == (1,)
    q = world.robot("a").read_sensors()["q"]
    assert q[world.robot("a").joint_names.index("l_elbow")] == pytest.approx(0.9, abs=0.03)
    qb = world.robot("b").read_sensors()["q"]
    assert qb[world.robot("b").joint_names.index("l_elbow")] == pytest.approx(STANDING_JOINTS["l_elbow"], abs=0.02)


def test_actors_act_every_physics_step_and_a_live_list_takes_new_ones(world):
    world.reset()
    root_b = world.body_id("root_link", robot="b")
    applied = []
    actors = []

    def watch(w):
        applied.append(w.data.xfrc_applied[root_b, 0])
        if len(applied) == 2:            # a callback adds a push during the run
            actors.append(Push("root_link", (40.0, 0.0, 0.0), 0.012, robot="b"))

    v0 = world.robot("b").read_sensors()["base_lin_vel"][0]
    run(world, {}, actors, duration=0.04, callbacks=[watch])
    # pushed from t = 0.010 (the callback's time) to 0.022: the data show it at the ends of periods 3 and 4
    assert applied == [0.0, 0.0, 40.0, 40.0, 0.0, 0.0, 0.0, 0.0]
    assert actors == []                  # done, dropped from the live list
    # 12 physics steps of 40 N on the 33 kg robot: about 0.48 N.s (some taken by the feet)
    assert world.robot("b").read_sensors()["base_lin_vel"][0] - v0 > 0.003


def test_bad_arguments(world):
    with pytest.raises(ValueError, match="unknown robot 'c' in controllers; robots: a, b"):
        run(world, {"c": None}, duration=0.1)
    with pytest.raises(ValueError, match="duration must be"):
        run(world, {}, duration=-1.0)
    with pytest.raises(ValueError, match="controller for 'a' must be callable"):
        run(world, {"a": 3}, duration=0.1)
    with pytest.raises(ValueError, match="more than one controller"):
        run(world, {"a": lambda s: None, world.robot("a"): lambda s: None}, duration=0.1)
