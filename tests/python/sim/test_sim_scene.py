"""The scene (dshumanoid.sim.scene): table, boxes, friction, scripted object motion, pushes."""
import mujoco
import numpy as np
import pytest

from dshumanoid.sim import BoxSpec, IcubSimSettings, MujocoBackend, SceneSettings, TableSpec, build_scene


def test_scene_contents(backend):
    m = backend.model
    for name in ("floor", "table_top", "box_geom", "box_small_geom", "box_large_geom"):
        m.geom(name)
    for cam in ("front", "side", "top"):
        m.camera(cam)
    assert backend.object_names == ("box", "box_small", "box_large")
    masses = sorted(m.body(n).mass[0] for n in backend.object_names)
    assert masses == pytest.approx([0.2, 0.5, 1.0])
    table = backend.info.table
    assert table.front_edge_x > 0.2          # the table is in front of the robot's toes
    for n in backend.object_names:
        assert m.jnt_type[m.joint(f"{n}_free").id] == mujoco.mjtJoint.mjJNT_FREE
        assert m.body(f"{n}_handle").mocapid[0] >= 0          # the person's hand marker ...
    assert m.neq == 0                                          # ... welded to nothing: no constraint on any box


def test_boxes_placed_on_the_table_stay_there(backend):
    backend.reset()
    start = {n: backend.object_pose(n) for n in backend.object_names}
    backend.step(3000)
    top = backend.info.table.height
    for box in backend.info.boxes:
        p, q = backend.object_pose(box.name)
        assert np.linalg.norm(p - start[box.name][0]) < 0.002, box.name
        assert p[2] == pytest.approx(top + box.size[2] / 2, abs=0.001), box.name
        assert abs(np.dot(q, start[box.name][1])) == pytest.approx(1.0, abs=1e-5)
    s = backend.read_sensors()
    np.testing.assert_allclose(s["object_poses"][0, :3], backend.object_pose("box")[0], atol=1e-4)


def _squeeze_model(box: BoxSpec, robot: IcubSimSettings, squeeze: float) -> mujoco.MjModel:
    """Two pads with the robot hands' contact parameters squeezing `box` along y with `squeeze` N
    each, under the scene's solver options."""
    spec = mujoco.MjSpec()
    spec.option.timestep = robot.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    half = np.asarray(box.size) / 2
    b = spec.worldbody.add_body(name="box", pos=[0, 0, 1.0])
    b.add_freejoint()
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=half, condim=4,
               friction=[box.friction, box.torsional_friction, 1e-4])
    b.mass, b.ipos, b.iquat, b.inertia, b.explicitinertial = box.mass, [0, 0, 0], [1, 0, 0, 0], [1e-3] * 3, True
    for side, sign in (("l", 1), ("r", -1)):
        pad = spec.worldbody.add_body(name=f"{side}_pad", pos=[0, sign * (half[1] + 0.01), 1.0])
        pad.add_joint(name=f"{side}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0], damping=5.0)
        pad.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.01, 0.04], condim=robot.hand_condim,
                     friction=[robot.hand_friction, robot.torsional_friction, 1e-4])
        pad.mass, pad.ipos, pad.iquat, pad.inertia, pad.explicitinertial = 0.3, [0, 0, 0], [1, 0, 0, 0], [1e-4] * 3, True
        a = spec.add_actuator(name=f"{side}_squeeze", target=f"{side}_slide", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_motor()
        a.gear = [-sign, 0, 0, 0, 0, 0]
    m = spec.compile()
    m.opt.gravity[:] = [0, 0, -9.81]
    return m


@pytest.mark.parametrize("squeeze, holds", [(15.0, True), (2.0, False)])
def test_a_15_N_squeeze_holds_the_heaviest_box(squeeze, holds):
    settings = SceneSettings()
    heaviest = max(settings.resolved_boxes(), key=lambda b: b.mass)
    m = _squeeze_model(heaviest, settings.robot, squeeze)
    d = mujoco.MjData(m)
    d.ctrl[:] = squeeze
    gravity = m.opt.gravity.copy()
    m.opt.gravity[:] = 0               # close the pads first, then let the box hang on friction
    for _ in range(300):
        mujoco.mj_step(m, d)
    m.opt.gravity[:] = gravity
    z0 = d.body("box").xpos[2]
    for _ in range(1000):
        mujoco.mj_step(m, d)
    drop = z0 - d.body("box").xpos[2]
    if holds:
        assert drop < 0.005, f"{heaviest.name} ({heaviest.mass} kg) slipped {drop * 1000:.1f} mm under {squeeze} N"
    else:
        assert drop > 0.05       # friction is finite: 2 N per side cannot hold 9.8 N


def test_person_moves_and_releases_the_box(backend):
    backend.reset()
    p0, q0 = backend.object_pose("box_large")
    target = p0 + [0.0, -0.15, 0.10]
    path = backend.move_object("box_large", target, duration=1.0, hold=True)
    assert path(0.5)[0] == pytest.approx(p0 + 0.5 * (target - p0))     # min-jerk: halfway at half time
    backend.step(600)
    mid, _ = backend.object_pose("box_large")
    assert -0.12 < mid[1] - p0[1] < -0.03
    backend.step(900)
    p, q = backend.object_pose("box_large")
    assert np.linalg.norm(p - target) < 0.01
    assert abs(np.dot(q, q0)) > 0.999
    assert backend.world.object_held("box_large")
    backend.release_object("box_large")
    backend.step(1000)
    p, _ = backend.object_pose("box_large")
    assert p[2] == pytest.approx(backend.info.table.height + 0.075, abs=0.003)   # dropped back on the table
    assert p[1] == pytest.approx(target[1], abs=0.02)
    # without hold the person lets go at the end of the move
    backend.move_object("box_large", p + [0.0, 0.0, 0.08], duration=0.5)
    backend.step(499)
    assert backend.world.object_held("box_large")
    backend.step(2)
    assert not backend.world.object_held("box_large") and backend.actors == [] and not backend.data.xfrc_applied.any()
    # a custom path: any callable t -> (pos, quat or None)
    backend.step(1000)
    p = backend.object_pose("box_large")[0]
    backend.set_object_path("box_large", lambda t: (p + [0.0, 0.0, 0.05], None))
    backend.step(500)
    assert backend.object_pose("box_large")[0][2] == pytest.approx(p[2] + 0.05, abs=0.005)
    with pytest.raises(ValueError, match="callable"):
        backend.set_object_path("box_large", [0, 0, 0])
    backend.reset()
    assert not backend.world.object_held("box_large") and not backend.data.xfrc_applied.any()


def test_push_moves_an_object_only_beyond_friction(backend):
    backend.reset()
    p0, q0 = backend.object_pose("box")
    # along y the 0.5 kg box is 0.20 m wide and 0.12 m high: it slides beyond mu m g = 4.9 N and
    # would tip only beyond m g (0.10 / 0.06) = 8.2 N
    backend.push("box", [0.0, 3.0, 0.0], 0.3)           # below friction: sticks
    backend.step(500)
    assert np.linalg.norm(backend.object_pose("box")[0] - p0) < 0.001
    backend.push("box", [0.0, 6.5, 0.0], 0.2, start=backend.time + 0.1)
    backend.step(50)
    assert np.linalg.norm(backend.object_pose("box")[0] - p0) < 0.001   # not started yet
    backend.step(1000)
    p, q = backend.object_pose("box")
    # impulse 1.3 N.s against 0.98 N.s of friction: about 8 cm (sliding, not tipping)
    assert 0.03 < p[1] - p0[1] < 0.2
    assert p[2] == pytest.approx(p0[2], abs=0.002) and abs(np.dot(q, q0)) > 0.999


def test_custom_scene_without_table_or_boxes():
    scene = SceneSettings(table=None, boxes=(), robot=IcubSimSettings(base_xy=(0.5, -0.2)))
    b = MujocoBackend(scene)
    assert b.object_names == ()
    s = b.read_sensors()
    assert s["object_poses"].shape == (0, 7) and np.isnan(s["object_pos"]).all()
    assert s["base_pos"][:2] == pytest.approx([0.5, -0.2])
    b.step(200)
    assert b.self_contacts() == []


def test_scene_settings_validation():
    box = BoxSpec("a", (0.1, 0.1, 0.1), 0.3, (0.4, 0.0, 0.5))
    with pytest.raises(ValueError, match="repeated box name"):
        SceneSettings(boxes=(box, box)).validated()
    with pytest.raises(ValueError, match="target_object 'b' is not a box"):
        SceneSettings(boxes=(box,), target_object="b").validated()
    with pytest.raises(ValueError, match="box 'a': mass"):
        SceneSettings(boxes=(BoxSpec("a", (0.1, 0.1, 0.1), -1.0, (0, 0, 0)),)).validated()
    with pytest.raises(ValueError, match="box 'a': size"):
        BoxSpec("a", (0.1, 0.0, 0.1), 1.0, (0, 0, 0)).validated()
    with pytest.raises(ValueError, match="unit"):
        BoxSpec("a", (0.1, 0.1, 0.1), 1.0, (0, 0, 0), quat=(1, 1, 0, 0)).validated()
    with pytest.raises(ValueError, match="unknown SceneSettings field"):
        SceneSettings.from_dict({"tables": None})
    s = SceneSettings.from_dict({"robot": {"kp": 250.0}, "table": {"height": 0.5},
                                 "boxes": [{"name": "c", "size": (0.1, 0.15, 0.1), "mass": 0.4, "pos": (0.4, 0, 0.55)}]})
    assert s.robot.kp == 250.0 and s.table == TableSpec(height=0.5) and s.resolved_boxes()[0].name == "c"
    model, info = build_scene(s)
    assert info.target_object == "c" and model.geom("table_top").size[2] == pytest.approx(0.015)


def test_a_box_contact_time_constant_reaches_mujoco_and_is_checked():
    box = BoxSpec("a", (0.1, 0.1, 0.1), 0.3, (0.4, 0.0, 0.5), contact_time_constant=0.005)
    model, _ = build_scene(SceneSettings(boxes=(box, BoxSpec("b", (0.1, 0.1, 0.1), 0.3, (0.4, 0.3, 0.5)))))
    assert model.geom("a_geom").solref == pytest.approx([0.005, 1.0])
    assert model.geom("b_geom").solref == pytest.approx([0.02, 1.0])  # None: MuJoCo's default
    for bad in (0.0, -0.01, float("nan"), "stiff"):
        with pytest.raises(ValueError, match="box 'a': contact_time_constant"):
            BoxSpec("a", (0.1, 0.1, 0.1), 0.3, (0.4, 0.0, 0.5), contact_time_constant=bad).validated()
