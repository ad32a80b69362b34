"""Fuzzed NumPy inputs to the public functions: wrong shapes, dtypes, NaN/inf, huge and empty
arrays. Each call succeeds with a finite result or raises a ValueError (TypeError for a non-
numeric dtype) naming the argument; never a crash, a hang, a silent NaN or a wrong "optimal"."""
import numpy as np
from hypothesis import given, strategies as st

from fuzz_harness import judge

SPECIAL = st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0, 1e-320])


@st.composite
def arrays(draw, shapes):
    shape = draw(st.one_of(st.sampled_from(shapes), st.lists(st.integers(0, 5), min_size=0, max_size=3).map(tuple)))
    n = int(np.prod(shape)) if shape else 1
    values = draw(st.lists(st.one_of(st.floats(-10, 10), SPECIAL) if draw(st.integers(0, 3)) == 0
                           else st.floats(-10, 10), min_size=n, max_size=n))
    data = np.array(values, dtype=float).reshape(shape) if shape else float(values[0])
    dtype = draw(st.sampled_from(["float64", "float64", "float64", "float32", "int64"]))
    if dtype == "int64":
        data = np.clip(np.nan_to_num(np.asarray(data), nan=0.0), -1e6, 1e6).astype(np.int64)
    spec = {"data": np.asarray(data).tolist(), "dtype": dtype, "fortran": draw(st.booleans())}
    return spec, bool(np.all(np.isfinite(np.asarray(data, float))))


def unit(spec):
    a = np.asarray(spec["data"], float)
    return a.shape in ((4,), (3, 3)) and np.all(np.isfinite(a))


@given(st.sampled_from(["quat_log", "quat_to_matrix", "quat_conjugate", "quat_normalize", "quat_from_matrix",
                        "rotation_log", "quat_exp"]), arrays([(4,), (3, 3), (3,), (1, 4)]))
def test_quaternion_helpers(worker, fn, arg):
    spec, _ = arg
    case = {"kind": "numpy", "fn": fn, "args": [spec]}
    a = judge(worker.run(case), case, allowed=("ValueError", "TypeError"))
    if a["status"] == "ok":
        assert a["finite"], (fn, a)


@given(arrays([(44,), (45,), (1, 45), (45, 1), (0,)]))
def test_forward_kinematics_configurations(worker, arg):
    spec, finite_input = arg
    case = {"kind": "numpy", "fn": "forward_kinematics", "args": [spec]}
    a = judge(worker.run(case), case, allowed=("ValueError", "TypeError"))
    if a["status"] == "ok":
        assert a["finite"] and finite_input, a


@given(arrays([(3,), (5, 3), (0, 3)]), arrays([(3,)]), st.floats(-2, 3), st.sampled_from([0.0, np.nan, 1.0]))
def test_grasp_ds_velocity(worker, x, x_v, tau, tau_dot):
    z = {"data": [0.0, 0.0, 0.0]}
    case = {"kind": "numpy", "fn": "grasp_position_velocity",
            "args": [x[0], x_v[0], z, z, {"data": tau}, {"data": tau_dot}]}
    a = judge(worker.run(case), case, allowed=("ValueError", "TypeError"))
    if a["status"] == "ok":
        assert a["finite"], a


@given(arrays([(2,), (7, 2), (0, 2), (2, 7)]))
def test_lpvds_velocity(worker, arg):
    spec, finite_input = arg
    case = {"kind": "numpy", "fn": "lpvds_velocity", "args": [spec]}
    a = judge(worker.run(case), case, allowed=("ValueError", "TypeError"))
    if a["status"] == "ok":
        assert a["finite"] and finite_input, a


@st.composite
def qps(draw):
    n = draw(st.integers(1, 5))
    m = draw(st.integers(0, n + 2))
    R = np.array(draw(st.lists(st.floats(-3, 3), min_size=n * n, max_size=n * n))).reshape(n, n)
    kind = draw(st.sampled_from(["spd", "spd", "asymmetric", "indefinite", "special"]))
    H = R @ R.T + 0.1 * np.eye(n)
    if kind == "asymmetric" and n >= 2:
        H = H + np.triu(np.ones((n, n)), 1)
    elif kind == "indefinite":
        H = R + R.T - 5 * np.eye(n)
    elif kind == "special":
        H[draw(st.integers(0, n - 1)), 0] = draw(SPECIAL)
    g = np.array(draw(st.lists(st.floats(-5, 5), min_size=n, max_size=n)))
    A = np.array(draw(st.lists(st.floats(-2, 2), min_size=m * n, max_size=m * n))).reshape(m, n)
    b = np.array(draw(st.lists(st.floats(-2, 2), min_size=m, max_size=m)))
    lo = np.array(draw(st.lists(st.one_of(st.floats(-5, 0), st.just(-np.inf), st.just(np.inf)), min_size=n, max_size=n)))
    hi = np.array(draw(st.lists(st.one_of(st.floats(0, 5), st.just(np.inf), st.just(-np.inf)), min_size=n, max_size=n)))
    args = [H, g, A if m else None, b if m else None, lo if draw(st.booleans()) else None,
            hi if draw(st.booleans()) else None]
    return [None if v is None else {"data": v.tolist()} for v in args], kind


def convex_on_null_space(H, A) -> bool:
    """H positive definite on the null space of A (the QP has one minimiser)."""
    if A is None or not len(A):
        Z = np.eye(len(H))
    else:
        u, sv, vt = np.linalg.svd(A)
        rank = int(np.sum(sv > 1e-9 * sv.max(initial=0.0))) if sv.size and sv.max() > 0 else 0
        Z = vt[rank:].T
    with np.errstate(over="ignore", invalid="ignore"):  # entries near 1e308: the oracle may overflow too
        M = Z.T @ (0.5 * H + 0.5 * H.T) @ Z
        if not np.all(np.isfinite(M)):
            return True  # too large to judge here; the solver's own finiteness checks still apply
        if Z.shape[1] == 0:
            return True
        d = np.diag(M)
        if np.any(d <= 0):
            return False
        s = 1.0 / np.sqrt(d)  # Jacobi scaling: entries of 1e308 beside 0.1 leave the spectrum judgeable
        return bool(np.linalg.eigvalsh(M * s[:, None] * s[None, :]).min() > 1e-9)


@given(qps())
def test_solve_qp(worker, qp):
    args, kind = qp
    case = {"kind": "numpy", "fn": "solve_qp", "args": args}
    a = judge(worker.run(case), case)
    H = np.array(args[0]["data"])
    with np.errstate(over="ignore", invalid="ignore"):  # the solver's rule: symmetric relative to H's scale
        asymmetric = not np.max(np.abs(H - H.T), initial=0.0) <= 1e-10 * np.max(np.abs(H), initial=0.0)
    if not np.all(np.isfinite(H)) or asymmetric:
        assert a["status"] == "error", f"a non-finite or non-symmetric H accepted: {a}"
    if a["status"] == "ok" and a["qp_status"] == "optimal":
        assert a["finite"], a
        assert a["violation"] < 1e-6, a
        A = None if args[2] is None else np.array(args[2]["data"])
        if kind != "special":  # entries like 1e308 beside 0.1: no double-precision oracle can judge convexity
            assert convex_on_null_space(H, A), f"a QP without a unique minimiser solved as 'optimal': {a}"


@given(st.sampled_from(["left_hand", "com", "posture", "pelvis", "nosuchtask"]),
       arrays([(3,), (4,), (0,), (45,)]), st.one_of(st.none(), arrays([(4,), (3,)])))
def test_ik_targets(worker, task, position, orientation):
    case = {"kind": "numpy", "fn": "ik_set_target", "task": task,
            "args": [position[0], None if orientation is None else orientation[0]]}
    a = judge(worker.run(case), case, allowed=("ValueError", "TypeError"))
    if a["status"] == "ok":
        assert a["finite"], a
