"""Whole-body IK (eq. 17) on the iCub: accuracy, limits, infeasible requests, the QP against an
independent solver, force tracking (eq. 18) and bad input."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core import ik as dik
from dshumanoid.bench.ik import tasks_without_base_elimination

quadprog = pytest.importorskip("quadprog", reason="quadprog (PyPI) is a test dependency: install .[test]")

UPPER_BODY = ("shoulder", "elbow", "wrist", "torso", "neck")


@pytest.fixture(scope="module")
def setup():
    model = models.load_icub()
    ik = dik.WholeBodyIk(model)
    return model, ik, ik.create_data(), models.standing_configuration(model)


def random_upper_body(model, q0, rng, spread=0.5):
    """q0 with the upper-body joints moved toward random values within limits."""
    q = q0.copy()
    idx = [i for i, n in enumerate(model.joint_names) if any(k in n for k in UPPER_BODY)]
    target = rng.uniform(model.lower_limits[idx], model.upper_limits[idx])
    q[7 + np.array(idx)] = (1 - spread) * q0[7 + np.array(idx)] + spread * target
    return q


def test_reachable_targets_are_met(setup, rng):
    """Targets from the forward kinematics of random postures: hands to 1e-6, hard tasks to 1e-8."""
    model, ik, data, q0 = setup
    for _ in range(100):
        ik.set_targets_from_configuration(data, random_upper_body(model, q0, rng))
        r = ik.solve(data, q0)
        assert r["status"] == "converged", r
        assert r["residuals"]["left_hand"] < 1e-6 and r["residuals"]["right_hand"] < 1e-6
        assert r["hard_met"] and r["residuals"]["left_foot"] < 1e-8 and r["residuals"]["right_foot"] < 1e-8
        assert not r["unmet"]


def test_hand_targets_alone_are_met_while_balancing(setup, rng):
    """Only the hands move; feet, CoM x/y stay at the standing values (hard). The other soft
    tasks keep their standing targets, so the optimum is a compromise that Gauss-Newton approaches
    only linearly (often still moving by > 1e-10 after 300 iterations); the hard tasks hold throughout."""
    model, _, _, q0 = setup
    ik = dik.WholeBodyIk(model, max_iterations=300)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, q0)
    d = model.create_data()
    for _ in range(30):
        dsh.forward_kinematics(model, d, random_upper_body(model, q0, rng, spread=0.3))
        for task, frame in (("left_hand", "l_hand"), ("right_hand", "r_hand")):
            T = dsh.frame_placement(model, d, frame)
            ik.set_target(data, task, position=T[:3, 3], quaternion=dsh.quat_from_matrix(T[:3, :3]))
        r = ik.solve(data, q0)
        assert r["hard_met"], r
        dsh.forward_kinematics(model, d, r["q"])
        com = dsh.center_of_mass(model, d)
        dsh.forward_kinematics(model, d, q0)
        np.testing.assert_allclose(com[:2], dsh.center_of_mass(model, d)[:2], atol=1e-8)


def test_joint_limits_hold_and_nothing_is_nan_over_10000_requests(setup, rng):
    model, ik, data, q0 = setup
    fast = dik.WholeBodyIk(model, max_iterations=3)
    fdata = fast.create_data()
    fast.set_targets_from_configuration(fdata, q0)
    q = q0.copy()
    for i in range(10_000):
        for task in ("left_hand", "right_hand"):
            fast.set_target(fdata, task, position=q0[:3] + rng.uniform([-0.3, -0.6, 0.0], [0.8, 0.6, 1.2]),
                            quaternion=dsh.quat_normalize(rng.normal(size=4)))
        r = fast.solve(fdata, q if i % 10 else q0)
        q = r["q"]
        assert np.all(np.isfinite(q))
        assert np.all(q[7:] >= model.lower_limits) and np.all(q[7:] <= model.upper_limits)


def test_unreachable_target_gives_best_effort_and_names_the_task(setup):
    model, ik, data, q0 = setup
    ik.set_targets_from_configuration(data, q0)
    ik.set_target(data, "left_hand", position=q0[:3] + [2.0, 1.0, 0.5])
    r = ik.solve(data, q0)
    assert np.all(np.isfinite(r["q"]))
    assert "left_hand" in r["unmet"]
    assert np.all(r["q"][7:] >= model.lower_limits) and np.all(r["q"][7:] <= model.upper_limits)
    # best effort: the hand gets closer than it started while the feet stay (nearly) in place
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    start = np.linalg.norm(dsh.frame_placement(model, d, "l_hand")[:3, 3] - (q0[:3] + [2.0, 1.0, 0.5]))
    assert r["residuals"]["left_hand"] < start - 0.1
    assert r["residuals"]["left_foot"] < 1e-3 and r["residuals"]["right_foot"] < 1e-3


def test_conflicting_hard_tasks_are_relaxed_and_reported(setup):
    model, ik, data, q0 = setup
    ik.set_targets_from_configuration(data, q0)
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    T = dsh.frame_placement(model, d, "l_sole")
    ik.set_target(data, "left_foot", position=T[:3, 3] + [0.0, 1.5, 0.0])  # a split no leg can do
    r = ik.solve(data, q0)
    assert r["status"] == "hard_tasks_relaxed" and not r["hard_met"]
    assert "left_foot" in r["unmet"]
    assert np.all(np.isfinite(r["q"]))
    assert np.all(r["q"][7:] >= model.lower_limits) and np.all(r["q"][7:] <= model.upper_limits)


def test_each_ik_qp_equals_quadprogs_solution(setup, rng):
    model, ik, data, q0 = setup
    for _ in range(100):
        ik.set_targets_from_configuration(data, random_upper_body(model, q0, rng))
        qp = ik.build_qp(data, random_upper_body(model, q0, rng, spread=0.2))
        ours = dik.solve_qp(qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"])
        lo, hi = qp["lower"], qp["upper"]
        fl, fh = np.isfinite(lo), np.isfinite(hi)
        n = len(qp["g"])
        C = np.hstack([qp["A"].T, np.eye(n)[:, fl], -np.eye(n)[:, fh]])
        x_ref = quadprog.solve_qp(qp["H"], -qp["g"], C, np.concatenate([qp["b"], lo[fl], -hi[fh]]), len(qp["b"]))[0]
        assert ours["status"] == "optimal"
        np.testing.assert_allclose(ours["x"], x_ref, atol=1e-6)


def quadprog_solution(qp):
    """The QP of build_qp solved by quadprog (independent of our solver)."""
    lo, hi = qp["lower"], qp["upper"]
    fl, fh = np.isfinite(lo), np.isfinite(hi)
    n = len(qp["g"])
    C = np.hstack([qp["A"].T, np.eye(n)[:, fl], -np.eye(n)[:, fh]])
    return quadprog.solve_qp(qp["H"], -qp["g"], C, np.concatenate([qp["b"], lo[fl], -hi[fh]]), len(qp["b"]))[0]


@pytest.mark.parametrize("stance", ["left_foot", "right_foot", "both"])
def test_qps_after_a_contact_switch_equal_quadprogs_solution(setup, rng, stance):
    """Single support on either foot (the other foot a soft task moved 10 cm, CoM over the stance
    foot) and double support: the base comes from the hard foot and the QP matches quadprog."""
    model, _, _, q0 = setup
    ik = dik.WholeBodyIk(model)
    data = ik.create_data()
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    for _ in range(20):
        ik.set_targets_from_configuration(data, random_upper_body(model, q0, rng))
        for foot, frame in (("left_foot", "l_sole"), ("right_foot", "r_sole")):
            hard = stance in (foot, "both")
            ik.set_hard(data, foot, hard)
            if not hard:
                ik.set_weight(data, foot, 10.0 * np.ones(6))
                ik.set_target(data, foot, position=dsh.frame_placement(model, d, frame)[:3, 3] + [0.1, 0.0, 0.05])
            elif stance != "both":
                com = dsh.frame_placement(model, d, frame)[:3, 3]
                ik.set_target(data, "com", position=[com[0], com[1], dsh.center_of_mass(model, d)[2]])
        qp = ik.build_qp(data, random_upper_body(model, q0, rng, spread=0.2))
        expected_base = "left_foot" if stance in ("left_foot", "both") else "right_foot"
        assert ik.task_names[qp["base_task"]] == expected_base
        assert len(qp["b"]) == (8 if stance == "both" else 2)  # the other foot (6) and CoM x/y (2)
        ours = dik.solve_qp(qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"])
        assert ours["status"] == "optimal"
        np.testing.assert_allclose(ours["x"], quadprog_solution(qp), atol=1e-6)


def test_task_jacobians_match_finite_differences(setup, rng):
    """The Python view of every task's (error, Jacobian), at a random posture with random targets."""
    model, _, _, q0 = setup
    tasks = [dik.TaskSpec("pose", "frame_pose", "l_hand_dh_frame"), dik.TaskSpec("ori", "frame_orientation", "head"),
             dik.TaskSpec("cv", "com_velocity"),
             dik.TaskSpec("rel", "relative_pose", "l_hand_dh_frame", reference_frame="r_hand_dh_frame")]
    ik = dik.WholeBodyIk(model, tasks)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, random_upper_body(model, q0, rng))
    ik.set_velocity_target(data, "cv", [0.2, 0.1, 0.0])
    ik.start(data, q0)
    q = random_upper_body(model, q0, rng, spread=0.3)
    for t in ik.task_names:
        e, J = ik.task_error_jacobian(data, t, q)
        assert np.linalg.norm(e) > 1e-3
        h = 1e-6
        fd = np.empty_like(J)
        for c in range(model.nv):
            v = np.zeros(model.nv)
            v[c] = h
            ep = ik.task_error_jacobian(data, t, dsh.integrate(model, q, v, 1.0))[0]
            em = ik.task_error_jacobian(data, t, dsh.integrate(model, q, -v, 1.0))[0]
            fd[:, c] = -(ep - em) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-6, err_msg=t)


def test_base_elimination_gives_the_full_qps_step(setup, rng):
    """The hard feet solved for the base (32 joint variables) against the same tasks with each
    foot split into hard position + orientation tasks (no 6-row pose task: the full nv QP)."""
    model, ik, _, q0 = setup
    data = ik.create_data()  # fresh, as data_full: build_qp uses the damping left by the last solve
    ik_full = dik.WholeBodyIk(model, tasks_without_base_elimination())
    data_full = ik_full.create_data()
    for _ in range(20):
        q_target = random_upper_body(model, q0, rng)
        q = random_upper_body(model, q0, rng, spread=0.2)
        ik.set_targets_from_configuration(data, q_target)
        ik_full.set_targets_from_configuration(data_full, q_target)
        qp, qp_full = ik.build_qp(data, q), ik_full.build_qp(data_full, q)
        assert qp["base_eliminated"] and not qp_full["base_eliminated"]
        assert len(qp["g"]) == model.njoints and len(qp["b"]) == len(qp_full["b"]) - 6
        x = dik.solve_qp(qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"])["x"]
        x_full = dik.solve_qp(qp_full["H"], qp_full["g"], qp_full["A"], qp_full["b"], qp_full["lower"],
                              qp_full["upper"])["x"]
        np.testing.assert_allclose(x, x_full[6:], atol=1e-9)
        r, r_full = ik.solve(data, q), ik_full.solve(data_full, q)
        assert r["status"] == r_full["status"] == "converged"
        np.testing.assert_allclose(r["q"], r_full["q"], atol=1e-9)


def test_velocity_limits_bound_the_motion_per_tick(setup, rng):
    model, _, _, q0 = setup
    ik = dik.WholeBodyIk(model, velocity_limits=True, dt=0.01)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, random_upper_body(model, q0, rng, spread=0.8))
    r = ik.solve(data, q0)
    assert np.all(np.abs(r["q"][7:] - q0[7:]) <= model.velocity_limits * 0.01 + 1e-12)


def test_force_tracking_converges_to_the_desired_squeeze():
    """Closed loop without physics: the hands squeeze a box modelled as a spring between them."""
    ft = dik.ForceTracking(k_F=0.005, F_max=15.0, k_G=2.0)
    state = dik.ForceTrackingState()
    desired = np.array([[0.3, 0.1, 0.6], [0.3, -0.1, 0.6]])  # grasp points on a 0.2 m box
    stiffness, width = 2000.0, 0.2
    hands = desired.copy()
    for _ in range(4000):
        compression = max(0.0, width - np.linalg.norm(hands[0] - hands[1]))
        mid = hands.mean(axis=0)
        inward = (mid - hands) / np.linalg.norm(mid - hands, axis=1, keepdims=True)
        measured = stiffness * compression * inward  # the force each hand applies to the box
        hands = ft.step(state, desired, measured, 0.005)  # the IK tracks the shifted targets
    np.testing.assert_allclose(np.linalg.norm(measured, axis=1), 15.0, rtol=1e-3)
    np.testing.assert_allclose(state.desired_forces, measured, atol=0.02)
    assert state.g < 1e-6


def test_bad_ik_input(setup):
    model, ik, data, q0 = setup
    with pytest.raises(ValueError, match="task 0 'grip'.*unknown frame 'l_hadn'"):
        dik.WholeBodyIk(model, [dik.TaskSpec("grip", "frame_pose", "l_hadn")])
    with pytest.raises(ValueError, match="'grip': weight has 4 entries, expected 1 or 6"):
        dik.WholeBodyIk(model, [dik.TaskSpec("grip", "frame_pose", "l_hand", weight=np.ones(4))])
    with pytest.raises(ValueError, match=r"weight\[1\] = -1"):
        dik.WholeBodyIk(model, [dik.TaskSpec("grip", "frame_position", "l_hand", weight=[1.0, -1.0, 1.0])])
    with pytest.raises(ValueError, match="unknown IK task type 'pose'"):
        dik.TaskSpec("grip", "pose", "l_hand")
    with pytest.raises(ValueError, match="'left_hand': position target is not finite"):
        ik.set_target(data, "left_hand", position=[np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="'left_hand': orientation target must be a finite unit quaternion"):
        ik.set_target(data, "left_hand", quaternion=[1.0, 1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="unknown IK task 'left_hnd'"):
        ik.set_target(data, "left_hnd", position=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="size 38, expected nq = 39"):
        ik.solve(data, q0[:-1])


def test_task_spec_takes_a_scalar_weight_and_hard_flag_as_documented():
    TaskSpec = dik.TaskSpec
    t = TaskSpec("com", "com", weight=1.0, hard=True)
    np.testing.assert_array_equal(t.weight, [1.0])
    assert list(t.hard) == [True]
    t = TaskSpec("com", "com", weight=np.array([1.0, 1.0, 0.01]), hard=[True, True, False])
    np.testing.assert_array_equal(t.weight, [1.0, 1.0, 0.01])
    with pytest.raises(ValueError, match=r"TaskSpec 'com': weight must be a number or one number per row, got 'x'"):
        TaskSpec("com", "com", weight="x")
    with pytest.raises(ValueError, match=r"TaskSpec 'com': hard must be True/False or one per row"):
        TaskSpec("com", "com", hard="maybe")


def test_set_weight_takes_what_task_spec_takes_and_names_a_bad_weight(setup):
    model, ik, _, q0 = setup
    data = ik.create_data()
    ik.set_weight(data, "com", 2.0)                   # one for every row
    ik.set_weight(data, "com", np.array([1.0, 2.0, 3.0]))
    for bad in (True, "x", None):                     # True was a silent 1.0, the others a TypeError
        with pytest.raises(ValueError, match=r"set_weight: weight must be a number or one number per row"):
            ik.set_weight(data, "com", bad)


# --- the IK contract (issue 12) ----------------------------------------------------------------

def test_solve_refuses_tasks_whose_targets_were_never_set(setup):
    """It solved toward zero targets (pelvis error 2.7 rad) before."""
    model, ik, _, q0 = setup
    data = ik.create_data()
    with pytest.raises(ValueError, match=r"IK solve: task 'com' has no position target: set it"):
        ik.solve(data, q0)
    ik.set_target(data, "left_hand", position=np.array([0.3, 0.1, 0.6]))  # orientation still unset
    ik.set_targets_from_configuration(data, q0)
    data2 = ik.create_data()
    for name in ik.task_names:
        if name != "left_hand":
            ik.set_active(data2, name, False)
    ik.set_target(data2, "left_hand", position=np.array([0.3, 0.1, 0.6]))
    with pytest.raises(ValueError, match=r"task 'left_hand' has no orientation target"):
        ik.solve(data2, q0)
    ik.set_active(data2, "left_hand", False)  # inactive tasks need no target
    assert ik.solve(data2, q0)["status"] in ("converged", "stationary")


def test_set_target_refuses_arguments_that_do_not_apply(setup):
    model, ik, data, q0 = setup
    ik.set_targets_from_configuration(data, q0)
    with pytest.raises(ValueError, match=r"give position, quaternion or posture for task 'left_hand'"):
        ik.set_target(data, "left_hand")
    with pytest.raises(ValueError, match=r"posture applies to a posture task; task 'left_hand' is frame_pose"):
        ik.set_target(data, "left_hand", posture=q0[7:])
    with pytest.raises(ValueError, match=r"task 'posture' is a posture task: give posture="):
        ik.set_target(data, "posture", position=np.zeros(3))
    with pytest.raises(ValueError, match=r"IK task 'com' \(com\) takes no orientation target"):
        ik.set_target(data, "com", quaternion=np.array([1.0, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"IK task 'pelvis' \(frame_orientation\) takes no position target"):
        ik.set_target(data, "pelvis", position=np.zeros(3))


def test_stationary_is_told_apart_from_converged_and_still_moving(setup):
    """An unreachable hand target: the step vanishes with the hand task unmet -> 'stationary'."""
    model, ik, data, q0 = setup
    ik.set_targets_from_configuration(data, q0)
    ik.set_target(data, "left_hand", position=np.array([2.0, 0.5, 0.6]))  # 2 m ahead: out of reach
    r = ik.solve(data, q0)
    assert r["status"] in ("stationary", "max_iterations")
    many = dik.WholeBodyIk(model, max_iterations=1000)
    d = many.create_data()
    many.set_targets_from_configuration(d, q0)
    many.set_target(d, "left_hand", position=np.array([2.0, 0.5, 0.6]))
    r = many.solve(d, q0)
    assert r["status"] == "stationary" and "left_hand" in r["unmet"], r["status"]
    many.set_targets_from_configuration(d, q0)  # reachable (the start itself): converged
    assert many.solve(d, q0)["status"] == "converged"
