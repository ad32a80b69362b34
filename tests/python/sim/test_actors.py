"""Scripted actors (dshumanoid.sim.actors): a person gripping (a force-limited spring-damper),
moving, turning, letting go of and pulling an object; pushes on a robot. Run on the default scene's world (conftest's backend)."""
import math

import numpy as np
import pytest

from dshumanoid.sim import FollowPath, Grip, MinJerkPath, MoveObject, Push, SpringPull


@pytest.fixture
def world(backend):
    backend.reset()
    yield backend.world
    backend.reset()


def test_move_object_lets_go_at_the_end_and_the_box_falls(world):
    p0, q0 = world.object_pose("box")
    bid = world.body_id("box")
    target = p0 + [0.0, 0.0, 0.15]
    mover = MoveObject("box", target, duration=0.5)
    actors = [mover]
    world.step(250, actors)
    assert world.object_held("box") and world.object_attached("box") and not mover.done
    mid = world.object_pose("box")[0]
    assert p0[2] + 0.03 < mid[2] < target[2] - 0.03            # on its way up (min-jerk: halfway at 0.25 s)
    assert mover.path(0.25)[0] == pytest.approx(p0 + 0.5 * (target - p0))
    np.testing.assert_allclose(world.data.xfrc_applied[bid, :3], mover.force)   # the grip is a force, nothing else
    world.step(252, actors)                                     # past the end of the path
    assert mover.done and not world.object_held("box") and actors == []
    assert not mover.force.any() and not world.data.xfrc_applied.any()         # let go: no force left
    assert not world.object_attached("box")
    p_release = world.object_pose("box")[0]
    assert np.linalg.norm(p_release - target) < 0.005
    world.step(100)
    p = world.object_pose("box")[0]
    # released 15 cm above the table: it falls freely (0.1 s of free fall is 4.9 cm; it still settles a little)
    assert 0.047 < p_release[2] - p[2] < 0.06
    world.step(600)
    p, q = world.object_pose("box")
    assert p[2] == pytest.approx(p0[2], abs=0.003) and abs(np.dot(q, q0)) > 0.99    # back on the table


def test_a_person_told_keep_if_free_keeps_a_box_nothing_else_holds(world):
    # lifted into the air nothing touches the box at the path's end: the person keeps it there
    p0, _ = world.object_pose("box")
    target = p0 + [0.0, 0.0, 0.15]
    mover = MoveObject("box", target, duration=0.5, keep_if_free=True)
    actors = [mover]
    world.step(600, actors)                                     # let go at 0.5 s, it falls, caught
    assert mover.kept and mover.holding and not mover.done and world.object_held("box")
    world.step(500, actors)
    assert np.linalg.norm(world.object_pose("box")[0] - target) < 0.01     # still held up there, 0.5 s on


def test_a_person_told_keep_if_free_lets_go_of_a_box_on_the_table(world):
    # pressed onto the table (the path ends 3 cm below its rest) the box rests on it at the end: the
    # person lets go as usual
    p0, _ = world.object_pose("box")
    mover = MoveObject("box", p0 + [0.0, 0.0, -0.03], duration=0.5, keep_if_free=True)
    actors = [mover]
    world.step(502, actors)
    assert not mover.done and not world.object_held("box")      # let go, watching
    world.step(502, actors)
    assert mover.done and not mover.kept and not world.object_held("box") and actors == []


# the default table's top spans x 0.25-0.65 m; the 12 cm box centred 3 cm beyond its far edge rests on
# a 3 cm strip: contacts with vertical normals, yet it tips off once let go
OVERHANG = np.array([0.65 + 0.03 - 0.36, 0.0, 0.0])


def test_a_person_told_keep_if_free_keeps_a_box_that_would_tip_off_the_table_edge(world):
    # moved to overhang the far edge (its bottom on a 3 cm strip of the table) the box rests on contacts with
    # vertical normals but tips off once let go: the person catches it and keeps it
    p0, _ = world.object_pose("box")
    target = p0 + OVERHANG + [0.0, 0.0, 0.002]
    mover = MoveObject("box", target, duration=0.5, keep_if_free=True)
    actors = [mover]
    world.step(502, actors)
    assert not mover.kept and not world.object_held("box") and not mover.done    # let go, watching
    world.step(500, actors)
    assert mover.kept and mover.holding and world.object_held("box")
    world.step(500, actors)
    assert np.linalg.norm(world.object_pose("box")[0] - target) < 0.01    # back up there, not tipped off


def test_grip_moves_a_free_box_along_the_path_and_carries_its_weight(world):
    # the 1 kg box (clear of the robot's hands): 15 cm up and 10 cm aside in 1 s, then held there
    p0, _ = world.object_pose("box_large")
    target = p0 + [0.0, -0.10, 0.15]
    mover = MoveObject("box_large", target, duration=1.0, hold=True)
    actors = [mover]
    err = []
    for _ in range(1000):
        world.step(1, actors)
        err.append(np.linalg.norm(world.object_pose("box_large")[0] - mover.path(world.time)[0]))
    assert max(err) < 0.005, max(err)                                      # along the path, within 5 mm
    world.step(1000, actors)
    assert np.linalg.norm(world.object_pose("box_large")[0] - target) < 0.002   # no sag under its 9.8 N
    assert mover.force[2] == pytest.approx(9.81, abs=0.2)                   # the hand carries the weight
    mover.release(world)
    # without the weight's feed-forward the spring sags by m g / stiffness = 9.8 N / 400 N/m = 2.5 cm
    world.reset()
    sag = MoveObject("box_large", target, duration=1.0, hold=True, grip=Grip(carry_weight=False))
    world.step(2000, [sag])
    assert target[2] - world.object_pose("box_large")[0][2] == pytest.approx(0.0245, abs=0.002)


def test_move_object_turns_the_box_to_the_given_orientation_then_lets_go(world):
    p0, q0 = world.object_pose("box_large")
    quarter_turn_z = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))    # 90 deg about z
    mover = MoveObject("box_large", p0 + [0, 0, 0.12], duration=0.6, quat=quarter_turn_z)
    actors = [mover]
    world.step(300, actors)
    q_mid = world.object_pose("box_large")[1]
    assert 0.3 < 2 * math.acos(min(1.0, abs(np.dot(q_mid, q0)))) < 1.3       # turning (half-way: 0.79 rad)
    world.step(300, actors)
    assert mover.done and not world.object_held("box_large")
    q = world.object_pose("box_large")[1]
    assert 2 * math.acos(min(1.0, abs(np.dot(q, quarter_turn_z)))) < 0.03    # turned within 0.03 rad


@pytest.mark.parametrize("max_force, slides", [(3.0, False), (6.5, True)], ids=["below-friction", "beyond-friction"])
def test_grip_force_is_limited(world, max_force, slides):
    """Without carrying its weight the hand pulls the 0.5 kg box along the table: it slides only
    beyond mu m g = 4.9 N, so a 3 N hand cannot move it however far the path goes."""
    p0, _ = world.object_pose("box")
    bid = world.body_id("box")
    far = FollowPath("box", lambda t: (p0 + [0.30, 0.0, 0.0], None), until=0.5,
                     grip=Grip(max_force=max_force, carry_weight=False))
    actors = [far]
    forces = []
    for _ in range(499):
        world.step(1, actors)
        forces.append(np.linalg.norm(far.force))
        np.testing.assert_allclose(world.data.xfrc_applied[bid, :3], far.force)
    assert max(forces) <= max_force + 1e-9 and forces[0] == pytest.approx(max_force)   # saturated, never beyond
    moved = world.object_pose("box")[0] - p0
    if slides:
        assert 0.03 < moved[0] < 0.3
    else:
        assert np.linalg.norm(moved) < 0.002
        assert far.force[0] == pytest.approx(max_force, rel=1e-3)          # 30 cm short: still pulling at the limit


@pytest.mark.parametrize("max_torque, turns", [(0.1, False), (2.0, True)], ids=["below-friction", "beyond-friction"])
def test_grip_torque_is_limited(world, max_torque, turns):
    """Turning the 0.5 kg box on the table about z takes ~mu m g times its corners' lever arm
    (~0.4 N.m): a 0.1 N.m wrist cannot, a 2 N.m one can."""
    p0, q0 = world.object_pose("box")
    quarter_turn_z = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    turn = FollowPath("box", lambda t: (p0, quarter_turn_z), until=0.5,
                      grip=Grip(max_torque=max_torque, carry_weight=False))
    actors = [turn]
    torques = []
    for _ in range(499):
        world.step(1, actors)
        torques.append(np.linalg.norm(turn.torque))
    assert max(torques) <= max_torque + 1e-9 and torques[0] == pytest.approx(max_torque)
    angle = 2 * math.acos(min(1.0, abs(np.dot(world.object_pose("box")[1], q0))))
    if turns:
        assert angle > 0.5
    else:
        assert angle < 0.01


def test_move_object_told_to_hold_keeps_it_until_released(world):
    p0, _ = world.object_pose("box_large")
    target = p0 + [0.0, -0.05, 0.10]
    mover = MoveObject("box_large", target, duration=0.3, start=0.1, hold=True)
    actors = [mover]
    world.step(90, actors)
    assert not world.object_held("box_large") and mover.path is None         # not started yet
    assert np.linalg.norm(world.object_pose("box_large")[0] - p0) < 1e-3
    world.step(800, actors)
    assert world.object_held("box_large") and not mover.done and actors == [mover]
    assert np.linalg.norm(world.object_pose("box_large")[0] - target) < 0.003   # held there after the path
    mover.release(world)
    assert mover.done and not world.object_held("box_large") and not mover.force.any()
    world.step(150, actors)
    assert world.object_pose("box_large")[0][2] < target[2] - 0.05
    assert not world.data.xfrc_applied.any()


def test_a_grip_stopped_between_steps_leaves_no_force(world):
    p0, _ = world.object_pose("box_large")
    grip = FollowPath("box_large", lambda t: (p0 + [0.0, 0.0, 0.05], None), hold=True)
    world.step(10, [grip])
    assert world.data.xfrc_applied[world.body_id("box_large")].any()
    grip.stop(world)
    assert not world.object_held("box_large")
    world.step(1)                         # no actor left: the last actors' forces are cleared once
    assert not world.data.xfrc_applied.any() and not world.object_attached("box_large")


def test_object_attached_sees_any_force_on_the_box(world):
    assert not world.object_attached("box")
    world.step(1, [Push("box", (0.0, 0.0, 0.1), 0.01)])
    assert world.object_attached("box") and not world.object_held("box")   # a force, no person
    world.step(20)
    assert not world.object_attached("box")


def test_follow_path_ends_at_until(world):
    p0, _ = world.object_pose("box_large")
    path = FollowPath("box_large", lambda t: (p0 + [0.0, 0.0, 0.2 * min(t, 0.4)], None), until=0.4)
    actors = [path]
    world.step(300, actors)
    assert world.object_held("box_large")
    world.step(110, actors)
    assert path.done and not world.object_held("box_large")
    with pytest.raises(ValueError, match="callable"):
        FollowPath("box", [0, 0, 0])
    with pytest.raises(ValueError, match=r"path for 'box': grip max_force must be finite and >= 0, got -1.0"):
        FollowPath("box", path.path, grip=Grip(max_force=-1.0))
    with pytest.raises(ValueError, match=r"path for 'box': grip rot_damping must be finite and >= 0, got nan"):
        MoveObject("box", p0, 1.0, grip=Grip(rot_damping=math.nan))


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
