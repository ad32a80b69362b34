"""The simulated world (dshumanoid.sim.world): several robots under name prefixes, their ports,
per-robot ground truth, robot-robot and foot-vs-other-leg collisions."""
import math
import time

import mujoco
import numpy as np
import pytest
from scipy.spatial import Delaunay

from dshumanoid.sim import (
    STANDING_JOINTS, BoxSpec, IcubSimSettings, RobotBackend, RobotPlacement, RobotPort, TableSpec, World,
    WorldSettings, build_icub_spec, run,
)
from dshumanoid.sim import icub_mujoco as im

A_XY, B_XY = (-0.6, 0.0), (0.6, 0.0)


def two_robot_settings(**kw):
    """Robots A and B 1.2 m apart facing each other, a box on the floor beside each."""
    boxes = (BoxSpec("box_a", (0.1, 0.1, 0.1), 0.3, (-0.6, 0.9, 0.05)),
             BoxSpec("box_b", (0.1, 0.1, 0.1), 0.3, (0.6, -0.9, 0.05)))
    robots = (RobotPlacement("a", "a/", xy=A_XY, yaw=0.0, target_object="box_a"),
              RobotPlacement("b", "b/", xy=B_XY, yaw=math.pi, target_object="box_b"))
    return WorldSettings(robots=robots, tables=(), boxes=boxes, **kw)


@pytest.fixture(scope="module")
def world():
    return World(two_robot_settings())


def quat_matrix(q):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


def robot_elements(m, root_id):
    """Ids of the bodies, joints, geoms, sites, actuators and sensors of the robot whose root body
    is root_id, found from the model's tree (not from names)."""
    bodies = {b for b in range(m.nbody) if m.body_rootid[b] == root_id}
    joints = {j for j in range(m.njnt) if m.jnt_bodyid[j] in bodies}
    geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies}
    sites = {s for s in range(m.nsite) if m.site_bodyid[s] in bodies}
    acts = {a for a in range(m.nu) if m.actuator_trnid[a, 0] in joints}
    owner = {mujoco.mjtObj.mjOBJ_JOINT: joints, mujoco.mjtObj.mjOBJ_SITE: sites,
             mujoco.mjtObj.mjOBJ_ACTUATOR: acts, mujoco.mjtObj.mjOBJ_XBODY: bodies, mujoco.mjtObj.mjOBJ_BODY: bodies}
    sensors = {s for s in range(m.nsensor) if m.sensor_objid[s] in owner.get(m.sensor_objtype[s], ())}
    return {"body": bodies, "joint": joints, "geom": geoms, "site": sites, "actuator": acts, "sensor": sensors}


def test_names_of_two_robots_have_their_prefix_and_do_not_clash(world):
    m = world.model
    alone = build_icub_spec()[0].compile()
    ref = robot_elements(alone, alone.body("root_link").id)
    names = {}
    for robot, prefix in (("a", "a/"), ("b", "b/")):
        els = robot_elements(m, m.body(f"{prefix}root_link").id)
        names[robot] = set()
        for kind, ids in els.items():
            got = [getattr(m, kind)(i).name for i in ids]
            assert all(n.startswith(prefix) for n in got), (kind, [n for n in got if not n.startswith(prefix)])
            # the same elements as a lone iCub, under the prefix
            want = {getattr(alone, kind)(i).name for i in ref[kind]}
            assert {n[len(prefix):] for n in got} == want, kind
            names[robot] |= {(kind, n) for n in got}
    assert names["a"] and names["b"] and not names["a"] & names["b"]
    assert len(names["a"]) == len(names["b"])
    # the world's own elements carry no prefix
    for n in ("floor", "box_a_geom", "box_b_geom"):
        assert m.geom(n).bodyid[0] not in robot_elements(m, m.body("a/root_link").id)["body"]
    assert world.robot_names == ("a", "b") and world.object_names == ("box_a", "box_b")


def test_placement_and_sensors_match_each_robots_ground_truth(world):
    posture = {"a": dict(STANDING_JOINTS, l_elbow=1.0), "b": dict(STANDING_JOINTS, l_elbow=0.3)}
    world.reset(posture)
    m, d = world.model, world.data
    a, b = world.robot("a"), world.robot("b")
    assert isinstance(a, RobotBackend) and a is world.robot("a") and a.dt == pytest.approx(0.001)
    sa, sb = a.read_sensors(), b.read_sensors()
    for name, s, xy, facing in (("a", sa, A_XY, [1, 0, 0]), ("b", sb, B_XY, [-1, 0, 0])):
        p = world.prefix(name)
        root = m.body(f"{p}root_link").id
        np.testing.assert_allclose(s["base_pos"], d.xpos[root], atol=1e-12)
        np.testing.assert_allclose(s["base_pos"][:2], xy, atol=1e-12)
        np.testing.assert_allclose(s["base_quat"], d.xquat[root], atol=1e-12)
        np.testing.assert_allclose(world.facing(name), facing, atol=1e-12)
        # root_link's x axis points backwards: the reading's x axis is minus the facing direction
        np.testing.assert_allclose(-quat_matrix(s["base_quat"])[:, 0], facing, atol=1e-12)
        qadr = [m.joint(f"{p}{j}").qposadr[0] for j in world.robot(name).joint_names]
        np.testing.assert_allclose(s["q"], d.qpos[qadr], atol=1e-12)
        pos, quat = world.base_pose(name)
        np.testing.assert_allclose(pos, s["base_pos"], atol=1e-12)
    assert np.linalg.norm(sa["base_pos"] - sb["base_pos"]) == pytest.approx(1.2, abs=1e-9)
    assert sa["q"][a.joint_names.index("l_elbow")] == pytest.approx(1.0)
    assert sb["q"][b.joint_names.index("l_elbow")] == pytest.approx(0.3)
    # each port reports its own target object
    np.testing.assert_allclose(sa["object_pos"], world.object_pose("box_a")[0])
    np.testing.assert_allclose(sb["object_pos"], world.object_pose("box_b")[0])
    assert sa["object_poses"].shape == (2, 7)
    # the CoM of each robot's own bodies (summed here, not MuJoCo's subtree)
    for name in ("a", "b"):
        ids = world.robot_body_ids(name)
        mass = m.body_mass[ids]
        com = (mass[:, None] * d.xipos[ids]).sum(0) / mass.sum()
        np.testing.assert_allclose(world.robot_com(name), com, atol=1e-12)
        assert world.robot_mass(name) == pytest.approx(33.06, abs=0.01)
    assert world.robot_com("a")[0] < -0.5 and world.robot_com("b")[0] > 0.5
    world.reset()


def test_two_robots_facing_each_other_stand_2_s(world):
    world.reset()
    lone = World(WorldSettings(tables=(), boxes=()))      # the same iCub alone, for comparison
    z0 = {n: world.base_pose(n)[0][2] for n in world.robot_names}
    seen = {"a": [], "b": []}

    def standing(name):
        def controller(sensors):
            seen[name].append(sensors["base_pos"].copy())
            return dict(STANDING_JOINTS)
        return controller

    trace = {"a": [], "b": [], "icub": []}

    def watch(w):
        for n in w.robot_names:
            trace[n].append((w.base_pose(n)[0][2] - z0[n], w.base_tilt(n)))

    stats = run(world, {"a": standing("a"), "b": standing("b")}, duration=2.0, callbacks=[watch])
    lone_z0 = lone.base_pose("icub")[0][2]
    z0["icub"] = lone_z0
    run(lone, {"icub": lambda s: dict(STANDING_JOINTS)}, duration=2.0, callbacks=[watch])
    tr = {n: np.array(v) for n, v in trace.items()}
    print(f"two robots standing 2 s: worst height change {np.abs(tr['a'][:, 0]).max() * 1000:.1f} mm, worst tilt "
          f"{tr['a'][:, 1].max():.4f} rad (at {np.argmax(tr['a'][:, 1]) / 1000:.2f} s), final tilt "
          f"{tr['a'][-1, 1]:.4f} rad; loop real-time factor {stats.real_time_factor:.1f}, controllers "
          f"{1e6 * stats.controller_s['a'].mean():.1f} / {1e6 * stats.controller_s['b'].mean():.1f} us per tick")
    assert world.time == pytest.approx(2.0)
    for n in ("a", "b"):
        assert np.abs(tr[n][:, 0]).max() < 0.02
        # PD standing sways (as the lone robot does): below 0.1 rad, back under 0.05 rad at the end
        assert tr[n][:, 1].max() < 0.1 and tr[n][-1, 1] < 0.05
        # each robot moves exactly as it would alone: the other robot does not disturb it
        np.testing.assert_allclose(tr[n], tr["icub"], atol=1e-9)
    assert stats.ticks == 2000 and set(stats.controller_s) == {"a", "b"}
    assert all(len(stats.controller_s[n]) == 2000 and (stats.controller_s[n] > 0).all() for n in "ab")
    assert stats.physics_s > 0 and stats.wall_s >= stats.physics_s + stats.controller_s["a"].sum()
    # each controller saw its own robot, at its own place
    assert len(seen["a"]) == len(seen["b"]) == 2000
    assert np.allclose(np.array(seen["a"])[:, 0], A_XY[0], atol=0.05)
    assert np.allclose(np.array(seen["b"])[:, 0], B_XY[0], atol=0.05)
    # the feet carry each robot: contacts with the floor only, none between the robots
    assert world.contacts("a", "b") == [] and world.self_contacts("a") == [] and world.self_contacts("b") == []
    for n, p in (("a", "a/"), ("b", "b/")):
        assert {rb for rb, other in world.contacts(n)} == {f"{p}l_foot", f"{p}r_foot"}
        assert {other for rb, other in world.contacts(n)} == {"world"}      # the floor is a world geom
        fz = sum(world.contact_wrench(f"{p}{foot}")[2] for foot in ("l_foot", "r_foot"))
        assert fz == pytest.approx(world.robot_mass(n) * 9.81, rel=0.05)


def test_writing_targets_to_one_robot_moves_only_its_actuators(world):
    world.reset()
    a, b = world.robot("a"), world.robot("b")
    m, d = world.model, world.data
    before = d.ctrl.copy()
    a.write_joint_targets({"l_elbow": 1.2})
    changed = np.flatnonzero(d.ctrl != before)
    assert [m.actuator(i).name for i in changed] == ["a/l_elbow"]
    q = a.read_sensors()["q_des"].copy()
    q[a.joint_names.index("r_shoulder_pitch")] = -0.5
    a.write_joint_targets(q)
    changed = {m.actuator(i).name for i in np.flatnonzero(d.ctrl != before)}
    assert changed == {"a/l_elbow", "a/r_shoulder_pitch"}
    qb0 = b.read_sensors()["q"]
    world.step(600)
    sa, sb = a.read_sensors(), b.read_sensors()
    assert sa["q"][a.joint_names.index("l_elbow")] == pytest.approx(1.2, abs=0.03)
    assert sb["q"][b.joint_names.index("l_elbow")] == pytest.approx(qb0[b.joint_names.index("l_elbow")], abs=0.01)
    np.testing.assert_array_equal(sb["q_des"], before[b.actuator_ids])
    # a port does not advance a world of two robots
    with pytest.raises(RuntimeError, match="step the World"):
        a.step()
    # a port with a joint subset
    sub = RobotPort(world, "b", joint_names=["l_elbow", "r_elbow"])
    assert sub.read_sensors()["q"].shape == (2,)
    with pytest.raises(ValueError, match="not in this backend's joint_names"):
        sub.write_joint_targets({"l_knee": 0.0})
    world.reset()


def test_robot_at_2_1_yawed_90_degrees_faces_plus_y():
    w = World(WorldSettings(robots=(RobotPlacement("c", "c/", xy=(2.0, 1.0), yaw=math.pi / 2),), tables=(), boxes=()))
    s = w.robot("c").read_sensors()
    assert s["base_pos"][:2] == pytest.approx([2.0, 1.0], abs=1e-12)
    assert 0.5 < s["base_pos"][2] < 0.7
    forward = -quat_matrix(s["base_quat"])[:, 0]           # root_link x points backwards
    np.testing.assert_allclose(forward, [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(w.facing("c"), [0.0, 1.0, 0.0], atol=1e-12)
    # a point 1 m in front of it and 0.5 m to its left
    np.testing.assert_allclose(w.placement("c").world_point([1.0, 0.5]), [1.5, 2.0, 0.0], atol=1e-12)
    # it stands there (the sole boxes rest on the floor) and its feet are beside each other along x
    w.step(500)
    assert w.base_tilt("c") < 0.05
    lf, rf = w.site_pose("l_sole", robot="c")[0], w.site_pose("r_sole", robot="c")[0]
    assert lf[0] < rf[0] and abs(lf[1] - rf[1]) < 0.01           # left foot towards -x when facing +y


def test_two_robots_collide_with_each_other():
    """Overlapping robots are in contact; without the per-robot collision bits they would not be."""
    w = World(WorldSettings(robots=(RobotPlacement("a", "a/"), RobotPlacement("b", "b/", xy=(0.15, 0.0), yaw=math.pi)),
                            tables=(), boxes=()))
    pairs = w.contacts("a", "b")
    assert pairs and all(p.startswith("a/") and q.startswith("b/") for p, q in pairs)
    assert ("a/chest", "b/chest") in pairs
    m = w.model
    mask = ~(sum(im.robot_collision_bit(k) for k in range(2)))
    m.geom_contype[:] &= mask
    m.geom_conaffinity[:] &= mask
    mujoco.mj_forward(m, w.data)
    # left: only what one robot's foot-vs-other-leg rule lets through, nothing of the upper bodies
    leg = ("lower_leg", "ankle_1", "ankle_2", "foot")
    rest = w.contacts("a", "b")
    assert ("a/chest", "b/chest") not in rest and len(rest) < len(pairs)
    assert all(any(p.endswith(k) for k in leg) and any(q.endswith(k) for k in leg) for p, q in rest)


# A posture that puts the left sole inside the right shank (found by a grid search over the left
# hip and knee angles).
CROSSED_LEG = dict(STANDING_JOINTS, l_hip_pitch=0.78, l_hip_roll=0.14, l_hip_yaw=0.93, l_knee=-1.79)


def _hull_contains(model, data, geom, point):
    g = model.geom(geom).id
    mesh = model.geom_dataid[g]
    a, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    pts = data.geom_xpos[g] + model.mesh_vert[a:a + n] @ data.geom_xmat[g].reshape(3, 3).T
    return Delaunay(pts).find_simplex(point) >= 0


def test_a_foot_collides_with_the_other_leg(backend):
    backend.reset()
    assert backend.self_contacts() == []                      # standing: no robot-robot contact
    backend.reset(CROSSED_LEG)
    m, d = backend.model, backend.data
    sole = d.geom_xpos[m.geom("l_sole_collision").id]
    assert _hull_contains(m, d, "r_lower_leg_collision", sole)   # the sole's centre is in the shank
    contacts = backend.self_contacts()
    assert ("l_foot", "r_lower_leg") in contacts
    # with the old rule (a foot collides with the environment only) MuJoCo would let it through
    feet = [m.geom(n).id for n in ("l_sole_collision", "l_ankle_2_collision", "r_sole_collision",
                                   "r_ankle_2_collision")]
    saved = m.geom_conaffinity[feet].copy()
    try:
        m.geom_conaffinity[feet] = 0
        mujoco.mj_forward(m, d)
        assert not any("foot" in a or "foot" in b for a, b in backend.self_contacts())
    finally:
        m.geom_conaffinity[feet] = saved
    backend.reset()


def test_building_two_robots_costs_about_one():
    """Reported, not asserted on the clock: the two-robot model shares one copy of each mesh,
    which is what keeps its compile time near the one-robot scene's."""
    World(WorldSettings(tables=(), boxes=()))         # warm MuJoCo's mesh cache for both timings
    t0 = time.perf_counter()
    one = World(WorldSettings())
    t1 = time.perf_counter()
    two = World(two_robot_settings())
    t2 = time.perf_counter()
    print(f"world build: one robot (default scene) {t1 - t0:.2f} s, two robots {t2 - t1:.2f} s "
          f"(ratio {(t2 - t1) / (t1 - t0):.2f})")
    assert two.model.nmesh == one.model.nmesh > 0
    robot_bodies = len(one.robot_info("icub").body_names)
    assert two.model.nbody == 1 + 2 * robot_bodies + 2 * 2        # world body, two robots, boxes and handles


def test_world_settings_validation():
    a = RobotPlacement("a", "a/")
    with pytest.raises(ValueError, match=r"repeated robot prefix\(s\) \['a/'\]"):
        WorldSettings(robots=(a, RobotPlacement("b", "a/"))).validated()
    with pytest.raises(ValueError, match=r"repeated robot name\(s\) \['a'\]"):
        WorldSettings(robots=(a, RobotPlacement("a", "b/"))).validated()
    with pytest.raises(ValueError, match="robots is empty"):
        WorldSettings(robots=()).validated()
    with pytest.raises(ValueError, match="place it with RobotPlacement.xy/yaw"):
        RobotPlacement(settings=IcubSimSettings(base_xy=(1.0, 0.0))).validated()
    with pytest.raises(ValueError, match="robot 'a': yaw must be finite"):
        RobotPlacement("a", yaw=math.nan).validated()
    with pytest.raises(ValueError, match="robot 'b': settings.timestep 0.002 differs"):
        WorldSettings(robots=(a, RobotPlacement("b", "b/", settings=IcubSimSettings(timestep=0.002)))).validated()
    with pytest.raises(ValueError, match="robot 'a': target_object 'cup' is not a box"):
        WorldSettings(robots=(RobotPlacement("a", target_object="cup"),)).validated()
    with pytest.raises(ValueError, match=r"repeated table name\(s\) \['table'\]"):
        WorldSettings(tables=(TableSpec(), TableSpec(center_xy=(2.0, 0.0)))).validated()
    with pytest.raises(ValueError, match="table 'table': height"):
        WorldSettings(tables=(TableSpec(height=-1.0),)).validated()
    with pytest.raises(ValueError, match="control_substeps"):
        WorldSettings(control_substeps=0).validated()
    with pytest.raises(ValueError, match="unknown WorldSettings field"):
        WorldSettings.from_dict({"robot": []})
    s = WorldSettings.from_dict({"robots": [{"name": "x", "prefix": "x/", "xy": (1.0, 2.0), "settings": {"kp": 200.0}}],
                                 "tables": [], "boxes": []})
    assert s.robots[0].settings.kp == 200.0 and s.robots[0].xy == (1.0, 2.0)


def test_world_lookups_name_the_bad_value(world):
    with pytest.raises(ValueError, match="unknown robot 'c'; robots: a, b"):
        world.robot("c")
    with pytest.raises(ValueError, match=r"unknown robot\(s\) \['c'\] in postures"):
        world.reset({"c": {}})
    with pytest.raises(ValueError, match="unknown body 'a/pelvis'"):
        world.body_id("pelvis", robot="a")
    with pytest.raises(ValueError, match="unknown site 'b/l_palm'"):
        world.site_pose("l_palm", robot="b")
    with pytest.raises(ValueError, match="unknown object 'cup'"):
        world.object_pose("cup")
    with pytest.raises(ValueError, match="target_object 'cup' is not an object"):
        RobotPort(world, "a", target_object="cup")
    assert world.body_id("root_link", robot="b") == world.model.body("b/root_link").id


def test_an_active_weld_on_a_box_counts_as_attached(backend):
    # the world welds nothing; a model with a weld (site or body) on the box shows the check sees one
    from dshumanoid.sim import build_world_spec

    w = backend.world
    spec, _ = build_world_spec(w.settings)
    spec.add_equality(name="test_weld", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                      name1="box", name2="world")
    spec.body("box").add_site(name="box_test_site")
    spec.add_equality(name="test_connect", type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                      name1="box_test_site", name2="l_hand_dh_frame")
    model, data = w.model, w.data
    try:
        w.model = spec.compile()          # same bodies and ids: the equalities come last
        w.data = mujoco.MjData(w.model)
        for active, attached in (((0, 0), False), ((1, 0), True), ((0, 1), True)):
            w.data.eq_active[:] = active
            assert w.object_attached("box") is attached, active
        w.data.eq_active[:] = (1, 1)
        assert w.object_attached("box_large") is False             # the welds bind the other box
    finally:
        w.model, w.data = model, data


def test_object_tilt_is_the_angle_of_its_z_axis_from_the_vertical(world):
    # set turned 0.3 rad about x and 0.5 rad about z: the tilt is the 0.3 rad (a turn about the vertical is none)
    qx = np.array([math.cos(0.15), math.sin(0.15), 0.0, 0.0])
    qz = np.array([math.cos(0.25), 0.0, 0.0, math.sin(0.25)])
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, qz, qx)
    pos0, quat0 = world.object_pose("box_a")
    try:
        world.set_object_pose("box_a", pos0, q)
        assert world.object_tilt("box_a") == pytest.approx(0.3, abs=1e-12)
        assert quat_matrix(world.object_pose("box_a")[1])[2, 2] == pytest.approx(math.cos(0.3), abs=1e-12)
        world.set_object_pose("box_a", pos0, qz)
        assert world.object_tilt("box_a") == pytest.approx(0.0, abs=1e-7)
    finally:
        world.set_object_pose("box_a", pos0, quat0)
