"""The IK solve, the QP and the feasibility check release the GIL (issue 11): threads may use one
WholeBodyIk at once, each with its own data, and get exactly the results of sequential solves.
A data object shared by two threads is refused (ValueError) while one of them solves with it."""
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core import ik as dik

UPPER_BODY = ("shoulder", "elbow", "wrist", "torso", "neck")


@pytest.fixture(scope="module")
def setup():
    model = models.load_icub()
    return model, dik.WholeBodyIk(model), models.standing_configuration(model)


def target_sequences(model, q0, count, length, seed):
    rng = np.random.default_rng(seed)
    idx = 7 + np.array([i for i, n in enumerate(model.joint_names) if any(k in n for k in UPPER_BODY)])
    out = []
    for _ in range(count):
        seq = []
        for _ in range(length):
            q = q0.copy()
            q[idx] = 0.5 * q0[idx] + 0.5 * rng.uniform(model.lower_limits[idx - 7], model.upper_limits[idx - 7])
            seq.append(q)
        out.append(seq)
    return out


def solve_sequence(ik, q0, seq):
    """One IkData through the whole sequence (its warm start carries over, as in a control loop)."""
    data = ik.create_data()
    out = []
    for q_target in seq:
        ik.set_targets_from_configuration(data, q_target)
        r = ik.solve(data, q0)
        out.append((r["q"], r["status"], r["iterations"], r["qp_iterations"]))
    return out


def run_in_threads(functions):
    results, errors = [None] * len(functions), []
    barrier = threading.Barrier(len(functions))

    def work(k):
        try:
            barrier.wait()
            results[k] = functions[k]()
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(functions))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert not errors, errors
    return results


def test_two_threads_give_the_sequential_results_bit_for_bit(setup):
    model, ik, q0 = setup
    seqs = target_sequences(model, q0, 2, 15, seed=3)
    sequential = [solve_sequence(ik, q0, s) for s in seqs]
    threaded = run_in_threads([lambda s=s: solve_sequence(ik, q0, s) for s in seqs])
    for seq_results, thread_results in zip(sequential, threaded):
        for (q_a, status_a, it_a, qp_a), (q_b, status_b, it_b, qp_b) in zip(seq_results, thread_results):
            np.testing.assert_array_equal(q_b, q_a)
            assert (status_b, it_b, qp_b) == (status_a, it_a, qp_a)
    assert all(r[1] == "converged" for s in sequential for r in s)


def test_two_threads_give_the_sequential_qp_and_feasibility_results(setup):
    model, ik, q0 = setup
    rng = np.random.default_rng(5)
    qps = []
    for _ in range(2):
        M = rng.normal(size=(20, 20))
        qps.append((M @ M.T + 0.1 * np.eye(20), rng.normal(size=20), rng.normal(size=(3, 20)), rng.normal(size=3),
                    -np.ones(20), np.ones(20)))
    sequential = [dik.solve_qp(*qp)["x"] for qp in qps]
    threaded = run_in_threads([lambda qp=qp: [dik.solve_qp(*qp)["x"] for _ in range(200)] for qp in qps])
    for ref, xs in zip(sequential, threaded):
        for x in xs:
            np.testing.assert_array_equal(x, ref)

    checker = dik.FeasibilityChecker(ik, models.foot_patches(model))
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    hands = [dsh.frame_placement(model, d, f) for f in ("l_hand", "r_hand")]
    offsets = [np.array([0.08, 0.0, 0.04]), np.array([0.5, 0.0, 0.0])]  # a feasible and an unreachable grasp

    def check(offset):
        data = checker.create_data(q0)
        (L, R) = hands
        args = (L[:3, 3] + offset, dsh.quat_from_matrix(L[:3, :3]), R[:3, 3] + offset, dsh.quat_from_matrix(R[:3, :3]))
        return [(r["feasible"], r["q"]) for r in (checker.check(data, q0, *args) for _ in range(5))]

    sequential = [check(o) for o in offsets]
    threaded = run_in_threads([lambda o=o: check(o) for o in offsets])
    for ref, got in zip(sequential, threaded):
        for (f_a, q_a), (f_b, q_b) in zip(ref, got):
            assert f_a == f_b
            np.testing.assert_array_equal(q_b, q_a)
    assert [r[0][0] for r in sequential] == [True, False]


SHARED_DATA_CHILD = textwrap.dedent("""
    import threading
    import numpy as np
    from dshumanoid import models
    from dshumanoid._core import ik as dik

    model = models.load_icub()
    q0 = models.standing_configuration(model)
    ik = dik.WholeBodyIk(model)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, q0)
    reference = ik.solve(data, q0)["q"]
    outcomes, bad = [], []
    barrier = threading.Barrier(2)

    def work():
        barrier.wait()
        for _ in range(300):
            try:
                r = ik.solve(data, q0)
                outcomes.append("solved")
                if np.abs(r["q"] - reference).max() > 1e-9:
                    bad.append(f"wrong result: {np.abs(r['q'] - reference).max()}")
            except ValueError as e:
                outcomes.append("refused")
                if "IkData is in use by a call running in another thread" not in str(e):
                    bad.append(str(e))
            try:
                ik.set_weight(data, "posture", 1e-4)
            except ValueError as e:
                if "IkData is in use by a call running in another thread" not in str(e):
                    bad.append(str(e))

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not bad, bad[:5]
    assert len(outcomes) == 600 and outcomes.count("solved") > 0, outcomes.count("solved")
    print("ok", outcomes.count("solved"), outcomes.count("refused"))
""")


def test_one_ikdata_shared_by_two_threads_is_refused_not_raced():
    """Whatever the interleaving: every solve either gives the sequential answer or raises the
    in-use ValueError; never a crash or a corrupted result (subprocess: a crash fails the test)."""
    proc = subprocess.run([sys.executable, "-c", SHARED_DATA_CHILD], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"rc {proc.returncode}: {proc.stderr[-3000:]}"
    assert proc.stdout.startswith("ok"), proc.stdout
