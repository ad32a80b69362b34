"""`dshumanoid bench collision`: the iCub self-collision check (boolean) and the minimum distance,
ours against FCL on the same geometry (the exposed convex hulls and sole boxes, the same checked
pairs) and the same random configurations, in one process.

Cases, each timed per configuration (median / p95 / mean over configurations):
- ours, C++: `time_self_collision` inside C++ (mean of `repeats` calls per configuration):
  in_collision (placement update included, no warm start from the previous configuration) and
  min_distance (closest pair with witness points);
- FCL, C++: plain FCL (Debian libfcl) on the same shapes and pairs, as usually driven: dynamic AABB
  tree broad phase + fcl::collide with its default request, stopping at the first hit;
- ours, Python: the same calls through the bindings (forward kinematics done beforehand; the
  warm start `last_hit` reset before each in_collision, as in C++);
- python-fcl, Python: fcl.Convex objects, their transforms set from Python, fcl.collide over the
  checked object pairs until the first hit, and fcl.distance over all of them for the minimum
  (python-fcl has no broad phase that can skip excluded pairs without a Python callback).
Joints are uniform within limits, so most configurations collide (83% for the iCub); the
collision-free ones, where every pair must be checked, are also reported on their own.
"""
from __future__ import annotations

import json
import platform

import numpy as np

from . import stats_us, time_call
from .. import models
from .._core import collision as C
from .._core.model import forward_kinematics

GOAL_MEAN_US = 100.0  # issue 4: self-collision <= 0.1 ms mean (FCL anchor 0.22 ms, paper < 0.2 ms)


class _PythonFcl:
    def __init__(self, cmodel):
        import fcl

        self.fcl = fcl
        self.objects = []
        for o in cmodel.objects:
            if o["type"] == "convex":
                V, F = o["vertices"], o["faces"]
                geom = fcl.Convex(V, len(F), np.hstack([np.full((len(F), 1), 3), F]).ravel())
            elif o["type"] == "box":
                geom = fcl.Box(*o["size"])
            elif o["type"] == "capsule":
                geom = fcl.Capsule(o["radius"], o["length"])
            elif o["type"] == "sphere":
                geom = fcl.Sphere(o["radius"])
            else:
                geom = fcl.Cylinder(o["radius"], o["length"])
            self.objects.append(fcl.CollisionObject(geom, fcl.Transform()))
        body_objects = {}
        for i, o in enumerate(cmodel.objects):
            body_objects.setdefault(o["body"], []).append(i)
        self.pairs = [(self.objects[i], self.objects[j]) for a, b in cmodel.pairs
                      for i in body_objects[a] for j in body_objects[b]]
        self.request = fcl.CollisionRequest()
        self.distance_request = fcl.DistanceRequest()

    def place(self, placements):
        Transform = self.fcl.Transform
        for obj, T in zip(self.objects, placements):
            obj.setTransform(Transform(T[:3, :3], T[:3, 3]))

    def in_collision(self, placements):
        self.place(placements)
        collide, request, Result = self.fcl.collide, self.request, self.fcl.CollisionResult
        for a, b in self.pairs:
            if collide(a, b, request, Result()):
                return True
        return False

    def min_distance(self, placements):
        self.place(placements)
        distance, request, Result = self.fcl.distance, self.distance_request, self.fcl.DistanceResult
        return min(distance(a, b, request, Result()) for a, b in self.pairs)


def _cold_in_collision(cmodel, cdata, model, data):
    cdata.last_hit = 0  # as in C++: no warm start from the previous call on the same configuration
    return C.in_collision(cmodel, cdata, model, data)


def run(samples: int = 1000, seed: int = 0, repeats: int = 20) -> dict:
    import fcl

    model = models.load_icub()
    data = model.create_data()
    cmodel = C.CollisionModel.from_robot(model)
    cdata = cmodel.create_data()
    rng = np.random.default_rng(seed)
    Q = np.array([models.random_configuration(model, rng) for _ in range(samples)])

    cpp = C.time_self_collision(cmodel, model, Q, repeats, 1)
    colliding = np.array(cpp["colliding"], dtype=bool)
    ref = _PythonFcl(cmodel)
    times = {k: [] for k in ("ours_py_in_collision", "fcl_py_in_collision", "ours_py_min_distance",
                             "fcl_py_min_distance")}
    py_hits, fcl_hits = [], []
    py_repeats = max(1, repeats // 4)
    for q in Q:
        forward_kinematics(model, data, q)
        py_hits.append(C.in_collision(cmodel, cdata, model, data))
        placements = cdata.shape_placements
        fcl_hits.append(ref.in_collision(placements))
        times["ours_py_in_collision"].append(time_call(lambda: _cold_in_collision(cmodel, cdata, model, data), repeats))
        times["fcl_py_in_collision"].append(time_call(lambda: ref.in_collision(placements), py_repeats))
        times["ours_py_min_distance"].append(time_call(lambda: C.min_distance(cmodel, cdata, model, data, 1), repeats))
        times["fcl_py_min_distance"].append(time_call(lambda: ref.min_distance(placements), 1))
    py_hits, fcl_hits = np.array(py_hits), np.array(fcl_hits)

    result = {
        "benchmark": "collision", "robot": model.name, "samples": samples, "repeats": repeats, "seed": seed,
        "objects": cmodel.num_objects, "pairs": cmodel.num_pairs, "colliding_fraction": float(colliding.mean()),
        "python_fcl": fcl.__version__ if hasattr(fcl, "__version__") else "unknown",
        "machine": platform.machine(), "python": platform.python_version(),
        "ours_cpp_fk": stats_us(cpp["fk_us"]),
        "ours_cpp_in_collision": stats_us(cpp["in_collision_us"]),
        "ours_cpp_min_distance": stats_us(cpp["min_distance_us"]),
        "fcl_cpp_in_collision": stats_us(cpp["fcl_in_collision_us"]),
        "agreement_in_collision": float(np.mean((colliding == np.array(cpp["fcl_colliding"], dtype=bool))
                                                & (colliding == fcl_hits) & (colliding == py_hits))),
        "goal_in_collision_mean_us": GOAL_MEAN_US,
    }
    result.update({k: stats_us(v) for k, v in times.items()})
    free = ~colliding
    if free.any():
        for key, values in (("ours_cpp_in_collision", cpp["in_collision_us"]),
                            ("fcl_cpp_in_collision", cpp["fcl_in_collision_us"]),
                            ("ours_cpp_min_distance", cpp["min_distance_us"]),
                            ("ours_py_in_collision", times["ours_py_in_collision"]),
                            ("fcl_py_in_collision", times["fcl_py_in_collision"])):
            result[f"{key}_free"] = stats_us(np.asarray(values)[free])
    median = lambda k: result[k]["median_us"]  # noqa: E731
    mean = lambda k: result[k]["mean_us"]  # noqa: E731
    result["ratio_cpp_in_collision_vs_fcl_cpp"] = median("ours_cpp_in_collision") / median("fcl_cpp_in_collision")
    result["ratio_cpp_in_collision_vs_fcl_cpp_mean"] = mean("ours_cpp_in_collision") / mean("fcl_cpp_in_collision")
    result["ratio_py_in_collision_vs_fcl_py"] = median("ours_py_in_collision") / median("fcl_py_in_collision")
    result["ratio_py_min_distance_vs_fcl_py"] = median("ours_py_min_distance") / median("fcl_py_min_distance")
    result["meets_goal"] = bool(mean("ours_cpp_in_collision") <= GOAL_MEAN_US
                                and result.get("ours_cpp_in_collision_free", result["ours_cpp_in_collision"])["mean_us"]
                                <= GOAL_MEAN_US)
    return result


def format_table(r: dict) -> str:
    lines = [f"collision benchmark: {r['robot']} self-collision, {r['objects']} objects, {r['pairs']} body pairs, "
             f"{r['samples']} random configurations ({100 * r['colliding_fraction']:.0f}% colliding) x "
             f"{r['repeats']} calls, python-fcl {r['python_fcl']}",
             f"{'case':<48}{'median us':>10}{'p95 us':>10}{'mean us':>10}"]

    def row(label, key):
        s = r.get(key)
        if s:
            lines.append(f"  {label:<46}{s['median_us']:10.2f}{s['p95_us']:10.2f}{s['mean_us']:10.2f}")

    lines.append("in_collision (boolean, first hit)")
    row("ours, C++", "ours_cpp_in_collision")
    row("ours, C++, collision-free configurations", "ours_cpp_in_collision_free")
    row("FCL C++ (AABB tree + fcl::collide)", "fcl_cpp_in_collision")
    row("FCL C++, collision-free configurations", "fcl_cpp_in_collision_free")
    row("ours, Python", "ours_py_in_collision")
    row("python-fcl, Python", "fcl_py_in_collision")
    row("python-fcl, Python, collision-free", "fcl_py_in_collision_free")
    lines.append("min_distance (closest pair, witness points)")
    row("ours, C++", "ours_cpp_min_distance")
    row("ours, C++, collision-free configurations", "ours_cpp_min_distance_free")
    row("ours, Python", "ours_py_min_distance")
    row("python-fcl, Python (all pairs)", "fcl_py_min_distance")
    lines.append("ratios")
    for key, label in (("ratio_cpp_in_collision_vs_fcl_cpp", "ours/FCL, C++, in_collision (median)"),
                       ("ratio_cpp_in_collision_vs_fcl_cpp_mean", "ours/FCL, C++, in_collision (mean)"),
                       ("ratio_py_in_collision_vs_fcl_py", "ours/python-fcl, Python, in_collision"),
                       ("ratio_py_min_distance_vs_fcl_py", "ours/python-fcl, Python, min_distance")):
        lines.append(f"  {label:<46}{r[key]:10.3f}")
    lines.append(f"same boolean result (ours C++/Python, FCL C++, python-fcl): {100 * r['agreement_in_collision']:.1f}%")
    lines.append(f"goal: in_collision mean <= {r['goal_in_collision_mean_us']:.0f} us (all and collision-free): "
                 f"{'met' if r['meets_goal'] else 'NOT met'}")
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 1000, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0
