"""Fuzz worker: runs one case per JSON line from stdin, answers one JSON line on stdout.

Runs in its own process (tests/python/fuzz/conftest.py starts it), so a crash or a hang of the
library is seen by the test as a dead or silent worker, not as a dead pytest. Each answer is
{"status": "ok", ...facts about the result} or {"status": "error", "type", "message"}.
"""
import json
import math
import os
import sys
import tempfile

import numpy as np

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core import control as _control
from dshumanoid._core import ik as _ik
from dshumanoid._core import model as _model
from dshumanoid.ds import GraspDs, LpvDS

_cache: dict = {}


def icub():
    if "icub" not in _cache:
        m = models.load_icub()
        _cache["icub"] = (m, m.create_data(), models.standing_configuration(m))
    return _cache["icub"]


def array(spec):
    """A NumPy array from {"data": nested lists, "dtype": str, "fortran": bool} (NaN/inf in JSON)."""
    if not isinstance(spec, dict):
        return spec
    a = np.array(spec["data"], dtype=spec.get("dtype", "float64"))
    return np.asfortranarray(a) if spec.get("fortran") else a


def finite(x) -> bool:
    return bool(np.all(np.isfinite(np.asarray(x, dtype=float))))


def write_temp(text: str | bytes, suffix: str) -> str:
    fd, path = tempfile.mkstemp(suffix=suffix, dir=os.environ.get("DSH_FUZZ_TMP"))
    with os.fdopen(fd, "wb") as f:
        f.write(text.encode("utf-8", "surrogateescape") if isinstance(text, str) else text)
    return path


def case_urdf(c):
    path = write_temp(c["text"], ".urdf")
    try:
        m = dsh.RobotModel.from_urdf(path)
        tree = _model.read_urdf_tree(path)
        d = m.create_data()
        q = np.zeros(m.nq)
        q[3] = 1.0
        _model.forward_kinematics(m, d, q)
        com = _model.center_of_mass(m, d)
        return {"mass": float(m.total_mass), "njoints": int(m.njoints), "links_in_tree": len(tree["links"]),
                "finite": finite(com)}
    finally:
        os.unlink(path)


def case_settings_yaml(c):
    s = _control.GraspControllerSettings.from_yaml_string(c["text"])
    again = _control.GraspControllerSettings.from_yaml_string(s.to_yaml())
    return {"round_trip": again.to_yaml() == s.to_yaml()}


def case_description_yaml(c):
    d = _control.RobotDescription.from_yaml_string(c["text"])
    return {"name": d.name}


def case_lpvds_yaml(c):
    path = write_temp(c["text"], ".yml")
    try:
        ds = LpvDS.load(path)
        x = np.asarray(ds.attractor) + 1.0
        return {"finite": finite(ds.velocity(x)), "K": int(ds.K)}
    finally:
        os.unlink(path)


def case_numpy(c):
    fn, args = c["fn"], [array(a) for a in c["args"]]
    if fn == "forward_kinematics":
        m, d, _ = icub()
        _model.forward_kinematics(m, d, args[0])
        return {"finite": finite(_model.frame_placement(m, d, "l_sole"))}
    if fn in ("quat_log", "quat_to_matrix", "quat_conjugate", "quat_from_matrix", "rotation_log", "quat_exp",
              "quat_normalize", "quat_multiply"):
        return {"finite": finite(getattr(dsh, fn)(*args))}
    if fn == "orientation_error":
        return {"finite": finite(dsh.ds.orientation_error(*args))}
    if fn == "grasp_position_velocity":
        return {"finite": finite(GraspDs().position_velocity(*args))}
    if fn == "lpvds_velocity":
        ds = LpvDS(np.array([0.5, 0.5]), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([np.eye(2), np.eye(2)]),
                   np.array([-np.eye(2), -2 * np.eye(2)]), np.zeros(2))
        return {"finite": finite(ds.velocity(args[0]))}
    if fn == "solve_qp":
        names = ("H", "g", "A", "b", "lower", "upper")
        kw = {k: v for k, v in zip(names, args) if v is not None}
        r = _ik.solve_qp(**kw)
        out = {"qp_status": r["status"], "finite": finite(r["x"]) if r["status"] == "optimal" else True}
        if r["status"] == "optimal":  # a solution must satisfy what it was asked
            x = np.asarray(r["x"])
            viol = 0.0
            if kw.get("A") is not None and np.size(kw["A"]):
                viol = max(viol, float(np.max(np.abs(np.asarray(kw["A"], float) @ x - np.asarray(kw["b"], float)))))
            if kw.get("lower") is not None:
                viol = max(viol, float(np.max(np.asarray(kw["lower"], float) - x, initial=0.0)))
            if kw.get("upper") is not None:
                viol = max(viol, float(np.max(x - np.asarray(kw["upper"], float), initial=0.0)))
            # relative to the problem's scale and the solution's: an ill-conditioned A with |x| ~ 1e14
            # satisfies A x = b only to |A| |x| eps
            finite_entries = [np.abs(a[np.isfinite(a)]) for a in (np.asarray(v, float) for v in kw.values()
                                                                   if v is not None and np.size(v))]
            scale = (1.0 + max((float(np.max(a, initial=0.0)) for a in finite_entries), default=0.0)) * \
                (1.0 + float(np.max(np.abs(x), initial=0.0)))
            out["violation"] = viol / scale
        return out
    if fn == "ik_set_target":
        m, _, q0 = icub()
        if "ik" not in _cache:
            _cache["ik"] = _ik.WholeBodyIk(m)
        ik = _cache["ik"]
        data = ik.create_data()
        ik.set_targets_from_configuration(data, q0)
        task, kw = c["task"], {k: v for k, v in zip(("position", "orientation"), args) if v is not None}
        ik.set_target(data, task, **kw)
        return {"finite": finite(ik.solve(data, q0)["q"])}
    raise KeyError(f"unknown numpy case {fn!r}")


CASES = {"urdf": case_urdf, "settings_yaml": case_settings_yaml, "description_yaml": case_description_yaml,
         "lpvds_yaml": case_lpvds_yaml, "numpy": case_numpy}


def main():
    sys.stdout.write("ready\n")  # imports done: the harness times cases from here on
    sys.stdout.flush()
    for line in sys.stdin:
        c = json.loads(line)
        try:
            out = {"status": "ok", **CASES[c["kind"]](c)}
        except KeyError as e:
            if c["kind"] not in CASES or str(e).startswith("'unknown numpy case"):
                raise
            out = {"status": "error", "type": type(e).__name__, "message": str(e)}
        except Exception as e:  # noqa: BLE001 -- the test judges which errors are acceptable
            out = {"status": "error", "type": type(e).__name__, "message": str(e)[:4000]}
        sys.stdout.write(json.dumps(out, allow_nan=True) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
