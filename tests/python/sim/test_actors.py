"""Scripted actors (dshumanoid.sim.actors): a person moving, holding, letting go of and pulling an
object; pushes on a robot. Run on the default scene's world (conftest's backend)."""
import math

import numpy as np
import pytest

from dshumanoid.sim import FollowPath, MinJerkPath, MoveObject, Push, SpringPull


@pytest.fixture
def world(backend):
    backend.reset()
    yield backend.world
    backend.reset()


def test_move_object_lets_go_at_the_end_and_the_box_falls(world):
    p0, q0 = world.object_pose("box")
    target = p0 + [0.0, 0.0, 0.15]
    mover = MoveObject("box", target, duration=0.5)
    actors = [mover]
    world.step(250, actors)
    assert world.object_held("box") and not mover.done
    mid = world.object_pose("box")[0]
    assert p0[2] + 0.03 < mid[2] < target[2] - 0.03            # on its way up (min-jerk: halfway at 0.25 s)
    assert mover.path(0.25)[0] == pytest.approx(p0 + 0.5 * (target - p0))
    world.step(252, actors)                                     # past the end of the path
    assert mover.done and not world.object_held("box") and actors == []
    p_release = world.object_pose("box")[0]
    assert np.linalg.norm(p_release - target) < 0.015
    world.step(100)
    p = world.object_pose("box")[0]
    # released 15 cm above the table: it falls (0.1 s of free fall is 4.9 cm)
    assert p[2] < p_release[2] - 0.03
    world.step(600)
    p, q = world.object_pose("box")
    assert p[2] == pytest.approx(p0[2], abs=0.003) and abs(np.dot(q, q0)) > 0.99    # back on the table


def test_move_object_told_to_hold_keeps_it_until_released(world):
    p0, _ = world.object_pose("box")
    target = p0 + [0.0, 0.05, 0.10]
    mover = MoveObject("box", target, duration=0.3, start=0.1, hold=True)
    actors = [mover]
    world.step(90, actors)
    assert not world.object_held("box") and mover.path is None         # not started yet
    assert np.linalg.norm(world.object_pose("box")[0] - p0) < 1e-3
    world.step(800, actors)
    assert world.object_held("box") and not mover.done and actors == [mover]
    assert np.linalg.norm(world.object_pose("box")[0] - target) < 0.01   # held there after the path
    mover.release(world)
    assert mover.done and not world.object_held("box")
    world.step(150, actors)
    assert world.object_pose("box")[0][2] < target[2] - 0.05


def test_move_object_turns_the_box_to_the_given_orientation(world):
    p0, q0 = world.object_pose("box")
    quarter_turn_z = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))    # 90 deg about z
    mover = MoveObject("box", p0 + [0, 0, 0.12], duration=0.6, quat=quarter_turn_z, hold=True)
    world.step(900, [mover])
    q = world.object_pose("box")[1]
    assert abs(np.dot(q, quarter_turn_z)) > 0.999
    world.release_object("box")


def test_follow_path_ends_at_until(world):
    p0, _ = world.object_pose("box")
    path = FollowPath("box", lambda t: (p0 + [0.0, 0.0, 0.2 * min(t, 0.4)], None), until=0.4)
    actors = [path]
    world.step(300, actors)
    assert world.object_held("box")
    world.step(110, actors)
    assert path.done and not world.object_held("box")
    with pytest.raises(ValueError, match="callable"):
        FollowPath("box", [0, 0, 0])


def test_push_acts_from_start_for_duration_and_pushes_add_up(world):
    root = world.body_id("root_link", robot="icub")
    f1, f2 = np.array([20.0, 0.0, 0.0]), np.array([10.0, 5.0, 0.0])
    p1 = Push("root_link", f1, 0.1, start=0.05, robot="icub")
    p2 = Push("root_link", f2, 0.05, start=0.1, robot="icub")
    actors = [p1, p2]
    world.step(40, actors)
    assert not world.data.xfrc_applied.any()                    # before the start
    v0 = world.robot("icub").read_sensors()["base_lin_vel"]
    world.step(20, actors)                                      # t = 0.06
    np.testing.assert_allclose(world.data.xfrc_applied[root, :3], f1)
    world.step(50, actors)                                      # t = 0.11: both
    np.testing.assert_allclose(world.data.xfrc_applied[root, :3], f1 + f2)
    world.step(50, actors)                                      # t = 0.16: both ended
    assert p1.done and p2.done and actors == [] and not world.data.xfrc_applied.any()
    dv = world.robot("icub").read_sensors()["base_lin_vel"] - v0
    assert dv[0] > 0.01                                         # it did push forwards
    with pytest.raises(ValueError, match="duration must be > 0"):
        Push("root_link", f1, 0.0)
    with pytest.raises(ValueError, match="force must be 3 finite numbers"):
        Push("root_link", [1.0, math.nan, 0.0], 0.1)
    with pytest.raises(ValueError, match="unknown body 'icub_pelvis'"):
        world.step(1, [Push("icub_pelvis", f1, 0.1)])


@pytest.mark.parametrize("max_force, slides", [(3.0, False), (6.5, True)], ids=["below-friction", "beyond-friction"])
def test_spring_pull_is_force_limited(world, max_force, slides):
    """The 0.5 kg box on the table slides beyond mu m g = 4.9 N (it tips only beyond 8.2 N along y)."""
    p0, _ = world.object_pose("box")
    anchor = p0 + [0.0, 0.3, 0.0]
    pull = SpringPull("box", anchor, stiffness=200.0, damping=5.0, max_force=max_force, duration=0.5)
    actors = [pull]
    world.step(100, actors)
    bid = world.body_id("box")
    assert np.linalg.norm(pull.force) == pytest.approx(max_force)           # 200 N/m x 0.3 m, limited
    assert pull.force[1] > 0.99 * max_force                                 # towards the anchor
    np.testing.assert_allclose(world.data.xfrc_applied[bid, :3], pull.force)
    world.step(450, actors)
    assert pull.done and not world.data.xfrc_applied.any()
    moved = world.object_pose("box")[0] - p0
    if slides:
        assert 0.03 < moved[1] < 0.3
    else:
        assert np.linalg.norm(moved) < 0.002
    with pytest.raises(ValueError, match="max_force must be finite and >= 0"):
        SpringPull("box", anchor, stiffness=1.0, max_force=-1.0)


def test_min_jerk_path():
    path = MinJerkPath([0, 0, 0], [1, 2, 3], t0=1.0, duration=2.0)
    assert path(0.0)[0] == pytest.approx([0, 0, 0]) and path(5.0)[0] == pytest.approx([1, 2, 3])
    assert path(2.0)[0] == pytest.approx([0.5, 1.0, 1.5])                  # symmetric profile
    eps = 1e-4
    v_start = (path(1.0 + eps)[0] - path(1.0)[0]) / eps
    assert np.linalg.norm(v_start) < 1e-6                                  # starts at rest
    q = MinJerkPath([0, 0, 0], [1, 0, 0], 0.0, 1.0, quat=(1, 0, 0, 0), end_quat=(0, 0, 0, 1))(0.5)[1]
    assert q == pytest.approx([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])   # half of a half turn
    with pytest.raises(ValueError, match="duration must be > 0"):
        MinJerkPath([0, 0, 0], [1, 0, 0], 0.0, 0.0)
