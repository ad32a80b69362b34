"""IkData and FeasibilityData belong to the IK / checker that created them (issue 11): another one
refuses them with ValueError naming the mismatch, instead of writing out of bounds (a later glibc
abort). Run in subprocesses, so that a heap corruption fails the test instead of killing pytest."""
import json
import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent("""
    import json, sys
    import numpy as np
    from dshumanoid import models
    from dshumanoid._core import ik as dik

    model = models.load_icub()
    q0 = models.standing_configuration(model)
    ik_a = dik.WholeBodyIk(model)
    same_tasks = sys.argv[1] == "same"
    tasks_b = dik.default_humanoid_tasks() if same_tasks else [t for t in dik.default_humanoid_tasks()
                                                                if t.name in ("com", "left_foot", "right_foot")]
    ik_b = dik.WholeBodyIk(model, tasks_b)
    data_a = ik_a.create_data()
    v = np.zeros(3)
    calls = {
        "set_target": lambda: ik_b.set_target(data_a, "com", position=[0.0, 0.0, 0.5]),
        "set_target (no target given)": lambda: ik_b.set_target(data_a, "com"),
        "set_targets_from_configuration": lambda: ik_b.set_targets_from_configuration(data_a, q0),
        "set_weight": lambda: ik_b.set_weight(data_a, "com", 2.0),
        "set_hard": lambda: ik_b.set_hard(data_a, "com", True),
        "set_hard (rows)": lambda: ik_b.set_hard(data_a, "com", [True, True, False]),
        "set_active": lambda: ik_b.set_active(data_a, "com", False),
        "set_velocity_target": lambda: ik_b.set_velocity_target(data_a, "com", v),
        "base_elimination_task": lambda: ik_b.base_elimination_task(data_a),
        "task_error_jacobian": lambda: ik_b.task_error_jacobian(data_a, "com", q0),
        "start": lambda: ik_b.start(data_a, q0),
        "solve": lambda: ik_b.solve(data_a, q0),
        "build_qp": lambda: ik_b.build_qp(data_a, q0),
    }
    out = {}
    for name, call in calls.items():
        try:
            call()
            out[name] = "no error"
        except Exception as e:  # noqa: BLE001 - the type is part of what is reported
            out[name] = f"{type(e).__name__}: {e}"
    # still alive, and the right pairings work
    data_b = ik_b.create_data()
    ik_b.set_targets_from_configuration(data_b, q0)
    ik_a.set_targets_from_configuration(data_a, q0)
    out["after: b"] = ik_b.solve(data_b, q0)["status"]
    out["after: a"] = ik_a.solve(data_a, q0)["status"]

    checker_a = dik.FeasibilityChecker(ik_a, models.foot_patches(model))
    checker_b = dik.FeasibilityChecker(ik_a, models.foot_patches(model))
    fdata_a = checker_a.create_data(q0)
    hand = (np.array([0.2, 0.1, 0.5]), np.array([1.0, 0.0, 0.0, 0.0]))
    for name, call in {"checker.check": lambda: checker_b.check(fdata_a, q0, *hand, *hand),
                       "checker.com_margin": lambda: checker_b.com_margin(fdata_a, q0)}.items():
        try:
            call()
            out[name] = "no error"
        except Exception as e:  # noqa: BLE001
            out[name] = f"{type(e).__name__}: {e}"
    out["after: checker a"] = bool(np.isfinite(checker_a.com_margin(fdata_a, q0)))
    print(json.dumps(out))
""")

IK_METHODS = ["set_target", "set_target (no target given)", "set_targets_from_configuration", "set_weight", "set_hard",
              "set_hard (rows)", "set_active", "set_velocity_target", "base_elimination_task", "task_error_jacobian",
              "start", "solve", "build_qp"]


@pytest.mark.parametrize("tasks", ["fewer", "same"])
def test_data_of_another_ik_or_checker_is_refused(tasks):
    """IK B with fewer tasks (the case that wrote out of bounds) and with the same tasks (same sizes,
    still another IK): each method raises ValueError naming both IKs; the process lives on."""
    proc = subprocess.run([sys.executable, "-c", CHILD, tasks], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"child died (rc {proc.returncode}): {proc.stderr[-3000:]}"
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for name in IK_METHODS:
        assert out[name].startswith("ValueError: IkData was created by another WholeBodyIk (IK #"), (name, out[name])
        assert ", this is IK #" in out[name] and "use this ik's create_data()" in out[name], (name, out[name])
    for name in ("checker.check", "checker.com_margin"):
        assert out[name].startswith("ValueError: FeasibilityData was created by another FeasibilityChecker (checker #"), \
            (name, out[name])
    assert out["after: a"] == "converged" and out["after: b"] == "converged"
    assert out["after: checker a"] is True
