"""`dshumanoid bench kinematics`: forward kinematics, frame Jacobians and CoM Jacobian of the iCub,
ours against Pinocchio (the `pin` wheel) on the same random configurations, in one process.

Cases: (1) FK alone; (2) FK + world-aligned Jacobians of both hands, both feet, chest and head
+ the CoM Jacobian. Each configuration is timed as the mean of `repeats` back-to-back calls;
median and p95 are over configurations. Ours and Pinocchio alternate configuration by
configuration so that machine noise hits both alike."""
from __future__ import annotations

import json
import platform

import numpy as np

from . import stats_us, time_call
from .pinocchio_cpp import time_pinocchio_cpp
from .. import models
from .._core import bench as core_bench
from .._core.model import com_jacobian, forward_kinematics, frame_jacobian, frame_jacobians

FRAMES = ("l_hand", "r_hand", "l_sole", "r_sole", "chest", "head")


def _pin_setup(urdf):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    ids = [model.getFrameId(f) for f in FRAMES]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def fk(q):
        pin.forwardKinematics(model, data, q)

    def fk_jac(q):
        # computeJointJacobians runs FK too; getFrameJacobian places the frame itself.
        pin.computeJointJacobians(model, data, q)
        for i in ids:
            pin.getFrameJacobian(model, data, i, lwa)
        pin.jacobianCenterOfMass(model, data, False)

    return pin.__version__, fk, fk_jac


def run(samples: int = 1000, seed: int = 0, repeats: int = 20) -> dict:
    model = models.load_icub()
    data = model.create_data()
    rng = np.random.default_rng(seed)
    Q = np.array([models.random_configuration(model, rng) for _ in range(samples)])
    Q_pin = Q.copy()
    Q_pin[:, 3:7] = Q[:, [4, 5, 6, 3]]  # Pinocchio stores quaternions (x, y, z, w)
    pin_version, pin_fk, pin_fk_jac = _pin_setup(models.icub_urdf())

    def ours_fk(q):
        forward_kinematics(model, data, q)

    def ours_fk_jac(q):
        forward_kinematics(model, data, q)
        for f in FRAMES:
            frame_jacobian(model, data, f)
        com_jacobian(model, data)

    frame_ids = [model.frame_id(f) for f in FRAMES]

    def ours_fk_jac_batched(q):
        forward_kinematics(model, data, q)
        frame_jacobians(model, data, frame_ids)
        com_jacobian(model, data)

    times = {k: [] for k in ("ours_py_fk", "pin_py_fk", "ours_py_fk_jac", "ours_py_fk_jac_batched",
                             "pin_py_fk_jac")}
    for q, qp in zip(Q, Q_pin):
        times["ours_py_fk"].append(time_call(lambda: ours_fk(q), repeats))
        times["pin_py_fk"].append(time_call(lambda: pin_fk(qp), repeats))
        times["ours_py_fk_jac"].append(time_call(lambda: ours_fk_jac(q), repeats))
        times["ours_py_fk_jac_batched"].append(time_call(lambda: ours_fk_jac_batched(q), repeats))
        times["pin_py_fk_jac"].append(time_call(lambda: pin_fk_jac(qp), repeats))
    cpp = core_bench.time_kinematics(model, Q, list(FRAMES), repeats)
    pin_cpp = time_pinocchio_cpp(str(models.icub_urdf()), Q_pin, list(FRAMES), repeats)
    result = {
        "benchmark": "kinematics", "robot": model.name, "nv": model.nv, "samples": samples,
        "repeats": repeats, "seed": seed, "frames": list(FRAMES), "pinocchio": pin_version,
        "machine": platform.machine(), "python": platform.python_version(),
        "ours_cpp_fk": stats_us(cpp["fk_us"]), "ours_cpp_fk_jac": stats_us(cpp["fk_jac_us"]),
    }
    result.update({k: stats_us(v) for k, v in times.items()})
    for case in ("fk", "fk_jac"):
        pin_median = result[f"pin_py_{case}"]["median_us"]
        result[f"ratio_py_{case}"] = result[f"ours_py_{case}"]["median_us"] / pin_median
        result[f"ratio_cpp_vs_pin_py_{case}"] = result[f"ours_cpp_{case}"]["median_us"] / pin_median
    if "unavailable" in pin_cpp:
        result["pin_cpp"] = {"unavailable": pin_cpp["unavailable"]}
    else:
        for case in ("fk", "fk_jac"):
            result[f"pin_cpp_{case}"] = stats_us(pin_cpp[f"{case}_us"])
            result[f"ratio_cpp_{case}"] = result[f"ours_cpp_{case}"]["median_us"] / result[f"pin_cpp_{case}"]["median_us"]
    result["ratio_py_fk_jac_batched"] = (result["ours_py_fk_jac_batched"]["median_us"]
                                         / result["pin_py_fk_jac"]["median_us"])
    return result


def format_table(r: dict) -> str:
    lines = [f"kinematics benchmark: {r['robot']} (nv={r['nv']}), {r['samples']} random configurations x "
             f"{r['repeats']} calls, Pinocchio {r['pinocchio']}",
             f"{'case':<44}{'median us':>10}{'p95 us':>10}"]
    names = {"fk": "FK", "fk_jac": "FK + 6 frame Jacobians + CoM Jacobian"}
    for case, label in names.items():
        lines.append(label)
        for key, tag in (("ours_py", "ours, Python"), ("ours_py_batched", "ours, Python, frame_jacobians()"),
                         ("pin_py", "Pinocchio, Python"), ("ours_cpp", "ours, C++"), ("pin_cpp", "Pinocchio, C++")):
            s = r.get(f"{key}_{case}") if key != "ours_py_batched" else r.get(f"ours_py_{case}_batched")
            if s:
                lines.append(f"  {tag:<42}{s['median_us']:10.2f}{s['p95_us']:10.2f}")
        lines.append(f"  {'ratio ours/Pinocchio, Python (median)':<42}{r[f'ratio_py_{case}']:10.3f}")
        if f"ratio_cpp_{case}" in r:
            lines.append(f"  {'ratio ours/Pinocchio, C++ (median)':<42}{r[f'ratio_cpp_{case}']:10.3f}")
    lines.append(f"  {'ratio ours batched/Pinocchio, Python':<42}{r['ratio_py_fk_jac_batched']:10.3f}")
    lines.append(f"  {'ratio ours C++/Pinocchio Python':<42}{r['ratio_cpp_vs_pin_py_fk_jac']:10.3f}")
    if "pin_cpp" in r:
        lines.append(f"Pinocchio C++ unavailable: {r['pin_cpp']['unavailable']}")
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 1000, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0
