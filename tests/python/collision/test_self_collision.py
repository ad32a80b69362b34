"""Self-collision (dshumanoid._core.collision) against an independent library on the same geometry.

python-fcl (test-only dependency, pip `python-fcl`) gets the exposed hull vertices/faces in the body
frames and the sole boxes, placed with frame_placement of each body:
- the boolean result: its fcl.Convex shapes (libccd, FCL's own Convex support) over our checked
  pairs give the same set of colliding body pairs on every one of 1000 random configurations;
- distances: its BVH triangle-mesh distance on the same hull triangles (exact triangle-triangle
  distances; for separated convex bodies the closest points lie on the surfaces) matches ours to
  1e-6 m. (python-fcl's Convex distance is libccd's GJK with a fixed tolerance and is off by up to
  1.5e-4 m, always above ours: it is not used for the 1e-6 comparison.)
"""
from __future__ import annotations

import math

import fcl
import numpy as np
import pytest

from dshumanoid import models
from dshumanoid._core import collision as C
from dshumanoid._core.model import RobotModel, forward_kinematics, frame_placement


@pytest.fixture(scope="module")
def cmodel(icub):
    return C.CollisionModel.from_robot(icub)


def posture(model, **joints):
    j = dict(models.ICUB_STANDING_JOINTS)
    j.update(joints)
    return models.standing_configuration(model, j)


def forearm_into_chest(side, elbow=1.8):
    # Shoulder roll at its lower limit (0), yaw inward, elbow bent: the forearm enters the chest.
    return {f"{side}_shoulder_roll": 0.0, f"{side}_shoulder_yaw": 1.1, f"{side}_elbow": elbow}


def hands_together(yaw=1.15):
    j = {}
    for s in "lr":
        j.update({f"{s}_shoulder_pitch": -0.6, f"{s}_shoulder_roll": 0.25, f"{s}_shoulder_yaw": yaw, f"{s}_elbow": 0.7})
    return j


class PythonFcl:
    """The collision model's geometry and pairs rebuilt in python-fcl."""

    def __init__(self, cmodel, model):
        self.model = model
        self.objects = cmodel.objects
        self.convex, self.mesh = [], []
        for o in self.objects:
            if o["type"] == "convex":
                V, F = o["vertices"], o["faces"]
            elif o["type"] == "box":
                h = np.asarray(o["size"]) / 2
                V, F = C.convex_hull(np.array([[x, y, z] for x in (-h[0], h[0]) for y in (-h[1], h[1])
                                               for z in (-h[2], h[2])]))
            else:
                raise AssertionError(f"unexpected shape {o['type']}")
            flat = np.hstack([np.full((len(F), 1), 3), F]).ravel()
            self.convex.append(fcl.CollisionObject(fcl.Convex(V, len(F), flat), fcl.Transform()))
            bvh = fcl.BVHModel()
            bvh.beginModel(len(V), len(F))
            bvh.addSubModel(V, F)
            bvh.endModel()
            self.mesh.append(fcl.CollisionObject(bvh, fcl.Transform()))
        self.body_objects = {}
        for i, o in enumerate(self.objects):
            self.body_objects.setdefault(o["body"], []).append(i)
        self.pairs = [tuple(p) for p in cmodel.pairs]
        self.object_pairs = [(p, i, j) for p in self.pairs for i in self.body_objects[p[0]]
                             for j in self.body_objects[p[1]]]

    def place(self, data):
        for i, o in enumerate(self.objects):
            T = frame_placement(self.model, data, o["body"]) @ o["origin"]
            tf = fcl.Transform(T[:3, :3], T[:3, 3])
            self.convex[i].setTransform(tf)
            self.mesh[i].setTransform(tf)

    def colliding_pairs(self):
        hits = set()
        request = fcl.CollisionRequest()
        for p, i, j in self.object_pairs:
            if p not in hits and fcl.collide(self.convex[i], self.convex[j], request, fcl.CollisionResult()):
                hits.add(p)
        return hits

    def mesh_distance(self, a, b):
        request = fcl.DistanceRequest(enable_nearest_points=True)
        return min(fcl.distance(self.mesh[i], self.mesh[j], request, fcl.DistanceResult())
                   for i in self.body_objects[a] for j in self.body_objects[b])


def test_agrees_with_python_fcl_on_1000_random_configurations(icub, cmodel):
    ref = PythonFcl(cmodel, icub)
    cdata, data = cmodel.create_data(), icub.create_data()
    rng = np.random.default_rng(2024)
    n_free = n_hit = 0
    errors = []
    for _ in range(1000):
        q = models.random_configuration(icub, rng)
        forward_kinematics(icub, data, q)
        ref.place(data)
        ours = set(C.collision_pairs(cmodel, cdata, icub, data))
        assert ours == ref.colliding_pairs()
        assert C.in_collision(cmodel, cdata, icub, data) == bool(ours)
        n_hit += bool(ours)
        n_free += not ours
        for r in C.min_distance(cmodel, cdata, icub, data, 5):
            if r.distance > 0:
                errors.append(ref.mesh_distance(r.body_a, r.body_b) - r.distance)
    assert n_free > 50 and n_hit > 500, (n_free, n_hit)
    errors = np.abs(errors)
    assert errors.size > 1000
    assert errors.max() <= 1e-6, errors.max()


def test_witness_points_and_signs(icub, cmodel):
    cdata, data = cmodel.create_data(), icub.create_data()
    rng = np.random.default_rng(7)
    for _ in range(100):
        forward_kinematics(icub, data, models.random_configuration(icub, rng))
        closest = C.min_distance(cmodel, cdata, icub, data, 4)
        assert [r.distance for r in closest] == sorted(r.distance for r in closest)
        for r in closest:
            assert np.linalg.norm(r.point_a - r.point_b) == pytest.approx(abs(r.distance), abs=1e-9)
        assert (closest[0].distance < 0) == C.in_collision(cmodel, cdata, icub, data)
    everything = C.min_distance(cmodel, cdata, icub, data, 0)
    assert len(everything) == cmodel.num_pairs
    assert everything[0].distance == closest[0].distance


def test_penetration_depth_against_a_direction_search(icub, cmodel):
    """In collision the distance is minus MPR's depth along its contact normal. Against the smallest
    overlap of the two hulls over 100k directions (an upper bound of the minimal translation, tight
    for this many): close for a shallow contact (forearm in the chest: 1.07x), an over-estimate for a deep
    one (hands overlapping by centimetres: 2.2x). Never below it by more than 1%."""
    n = 100_000
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    U = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    cdata, data = cmodel.create_data(), icub.create_data()
    objects = cmodel.objects
    for joints, pair, rel in ((forearm_into_chest("l"), ("chest", "l_forearm"), 0.1),
                              (hands_together(), ("l_hand", "r_hand"), 1.5)):
        forward_kinematics(icub, data, posture(icub, **joints))
        r = next(r for r in C.min_distance(cmodel, cdata, icub, data, 0) if (r.body_a, r.body_b) == pair)
        world = []
        for body in pair:
            (o,) = [o for o in objects if o["body"] == body]
            T = frame_placement(icub, data, body)
            world.append(o["vertices"] @ T[:3, :3].T + T[:3, 3])
        overlap = ((world[0] @ U.T).max(0) - (world[1] @ U.T).min(0)).min()
        assert r.distance < 0
        assert 0.99 * overlap <= -r.distance <= (1 + rel) * overlap, (pair, r.distance, overlap)


def test_known_postures(icub, cmodel):
    cdata, data = cmodel.create_data(), icub.create_data()

    def hits(q):
        forward_kinematics(icub, data, q)
        return set(C.collision_pairs(cmodel, cdata, icub, data))

    assert hits(posture(icub)) == set()
    assert hits(icub.neutral()) == set()
    for side in "lr":
        assert hits(posture(icub, **forearm_into_chest(side))) == {("chest", f"{side}_forearm")}
        assert hits(posture(icub, **forearm_into_chest(side, elbow=0.8))) == set()
    assert hits(posture(icub, **hands_together())) == {("l_hand", "r_hand")}
    assert hits(posture(icub, **hands_together(yaw=0.2))) == set()
    forward_kinematics(icub, data, posture(icub))
    assert C.min_distance(cmodel, cdata, icub, data)[0].distance > 0.005


def test_geometry_is_exposed_in_body_frames(icub, cmodel):
    assert cmodel.num_objects == len(cmodel.objects) == 39
    types = [o["type"] for o in cmodel.objects]
    assert types.count("convex") == 37 and types.count("box") == 2
    (chest,) = cmodel.geometry("chest")
    V, F = chest["vertices"], chest["faces"]
    assert V.shape[1] == 3 and F.shape[1] == 3 and V.dtype == np.float64 and F.min() == 0 and F.max() == len(V) - 1
    np.testing.assert_array_equal(chest["origin"], np.eye(4))
    # Convex with outward faces: every vertex behind every face plane.
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert ((V @ n.T) - np.einsum("ij,ij->i", n, a)).max() <= 1e-9
    # The exact hull of the chest mesh, as read from its STL.
    mesh = icub.collision_geometry()
    (spec,) = [g for g in mesh if g["link"] == "chest"]
    Vm, _ = C.read_stl(spec["mesh_path"], spec["scale"])
    Vm = Vm @ spec["origin"][:3, :3].T + spec["origin"][:3, 3]  # chest is the root link of its body
    assert ((Vm @ n.T) - np.einsum("ij,ij->i", n, a)).max() <= 1e-9
    foot = cmodel.geometry("l_ankle_2")
    assert sorted(o["type"] for o in foot) == ["box", "convex"]
    (box,) = [o for o in foot if o["type"] == "box"]
    np.testing.assert_allclose(box["size"], [0.16, 0.072, 0.001])


def test_pairs_and_exclusions(icub, cmodel):
    pairs = cmodel.pairs
    assert len(pairs) == cmodel.num_pairs > 150
    excluded = cmodel.excluded
    reasons = {e[2] for e in excluded}
    assert reasons <= {"adjacent", "neutral", "often", "never"} and {"adjacent", "neutral", "never"} <= reasons
    parents = icub.body_parents
    names = icub.body_names
    adjacent = {(names[parents[b]], names[b]) for b in range(1, icub.nbodies)}
    assert {(a, b) for a, b, r, _ in excluded if r == "adjacent"} == adjacent
    assert not adjacent & set(pairs)
    assert len(pairs) + len(excluded) == icub.nbodies * (icub.nbodies - 1) // 2
    for a, b, r, v in excluded:
        if r == "neutral":
            assert v <= 0
        elif r == "never":
            assert v > 0.05
        elif r == "often":
            assert 0.5 < v <= 1
        else:
            assert math.isnan(v)
    for p in [("chest", "l_forearm"), ("chest", "r_forearm"), ("l_hand", "r_hand"), ("root_link", "l_upper_leg")]:
        assert p in pairs


def test_cache_dir(icub, tmp_path):
    first = C.CollisionModel.from_robot(icub, samples=200, cache_dir=tmp_path)
    assert not first.cache_hit and first.cache_file.startswith(str(tmp_path))
    second = C.CollisionModel.from_robot(icub, samples=200, cache_dir=tmp_path)
    assert second.cache_hit and second.pairs == first.pairs and second.hash == first.hash
    assert not C.CollisionModel.from_robot(icub, samples=200, seed=3, cache_dir=tmp_path).cache_hit


def test_bad_input(icub, cmodel, tmp_path):
    cdata, data = cmodel.create_data(), icub.create_data()
    with pytest.raises(ValueError, match="forward_kinematics"):
        C.in_collision(cmodel, cdata, icub, data)
    forward_kinematics(icub, data, icub.neutral())
    with pytest.raises(ValueError, match="unknown body 'l_hnad'.*l_hand"):
        cmodel.geometry("l_hnad")
    other = C.CollisionModel.from_robot(icub, samples=0)
    with pytest.raises(ValueError, match="not created by this CollisionModel"):
        C.in_collision(cmodel, other.create_data(), icub, data)
    with pytest.raises(ValueError, match="shape"):
        C.CollisionModel.from_robot(icub, shape="sphere")
    with pytest.raises(ValueError, match="margin"):
        C.CollisionModel.from_robot(icub, margin=-1.0)
    with pytest.raises(ValueError, match="N x nq"):
        C.time_self_collision(cmodel, icub, np.zeros((2, 5)))
    with pytest.raises(TypeError):
        C.in_collision(cmodel, cdata, data, icub)
    # Data of another robot.
    inertial = "<inertial><mass value='1'/><inertia ixx='1' iyy='1' izz='1' ixy='0' ixz='0' iyz='0'/></inertial>"
    xml = (f"<robot name='two'><link name='a'>{inertial}</link><link name='b'>{inertial}</link>"
           "<joint name='j' type='revolute'><parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
           "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>")
    small = RobotModel.from_urdf_string(xml)
    small_data = small.create_data()
    forward_kinematics(small, small_data, small.neutral())
    with pytest.raises(ValueError, match="is not the robot"):
        C.in_collision(cmodel, cdata, small, small_data)
    with pytest.raises(ValueError, match="bodies"):
        C.in_collision(cmodel, cdata, icub, small_data)
    # Meshes that cannot be read name the file.
    (tmp_path / "broken.stl").write_text("not an STL file, but long enough to hold an 84-byte binary header ........")
    (tmp_path / "robot.urdf").write_text(
        f"<robot name='r'><link name='base'>{inertial}<collision><geometry><mesh filename='broken.stl'/>"
        "</geometry></collision></link></robot>")
    with pytest.raises(ValueError, match=r"link 'base'.*broken\.stl"):
        C.CollisionModel.from_robot(RobotModel.from_urdf(tmp_path / "robot.urdf"))
    with pytest.raises(FileNotFoundError, match=r"missing\.stl.*does not exist"):
        C.read_stl(tmp_path / "missing.stl")
    good = bytearray(84 + 50)
    good[80] = 1
    (tmp_path / "one.stl").write_bytes(bytes(good))
    assert C.read_stl(tmp_path / "one.stl")[1].shape == (1, 3)
    (tmp_path / "cut.stl").write_bytes(bytes(good[:-10]))
    with pytest.raises(ValueError, match=r"cut\.stl.*truncated"):
        C.read_stl(tmp_path / "cut.stl")
    with pytest.raises(ValueError, match="coplanar|collinear"):
        C.convex_hull(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]))


def test_bench_collision_runs():
    from dshumanoid.bench import collision as bench

    r = bench.run(samples=20, repeats=2)
    for key in ("ours_cpp_in_collision", "ours_py_in_collision", "fcl_py_in_collision", "fcl_cpp_in_collision",
                "ours_cpp_min_distance", "ours_py_min_distance", "fcl_py_min_distance"):
        assert r[key]["n"] == 20 and 0 < r[key]["median_us"] <= r[key]["p95_us"], key
    assert r["agreement_in_collision"] == 1.0
    assert r["ratio_cpp_in_collision_vs_fcl_cpp"] > 0
    assert "in_collision" in bench.format_table(r)


def test_min_distance_reusing_its_data_along_a_motion_lists_what_fresh_data_lists(icub, cmodel):
    """The data remembers each object pair's last distance and skips pairs that cannot have come
    within the query since (the distance less how far the objects moved): results stay exact."""
    rng = np.random.default_rng(5)
    q = models.standing_configuration(icub)
    reused = cmodel.create_data()
    d = icub.create_data()
    arms = [7 + i for i, n in enumerate(icub.joint_names) if "shoulder" in n or "elbow" in n or "torso" in n]
    velocity = np.zeros(icub.nq)
    for step in range(150):
        velocity[arms] = 0.9 * velocity[arms] + 0.02 * rng.normal(size=len(arms))  # a smooth wander [rad/step]
        q = q + velocity
        q[7:] = np.clip(q[7:], icub.lower_limits, icub.upper_limits)
        forward_kinematics(icub, d, q)
        for n, cap in ((8, 0.03), (3, np.inf)):
            got = C.min_distance(cmodel, reused, icub, d, n, max_distance=cap)
            want = C.min_distance(cmodel, cmodel.create_data(), icub, d, n, max_distance=cap)
            assert [(p.body_a, p.body_b) for p in got] == [(p.body_a, p.body_b) for p in want], step
            np.testing.assert_allclose([p.distance for p in got], [p.distance for p in want], atol=1e-9)
