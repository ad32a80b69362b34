"""Our Goldfarb-Idnani QP against quadprog (an independent dual active-set code, test-only)."""
import numpy as np
import pytest

from dshumanoid._core.ik import solve_qp

quadprog = pytest.importorskip("quadprog", reason="quadprog (PyPI) is a test dependency: install .[test]")


def reference(H, g, A, b, lo, hi, C_rows=None, d_rows=None):
    """quadprog: min 1/2 x'Gx - a'x s.t. C'x >= b with the first meq columns equalities (and the rows
    C_rows x >= d_rows when given)."""
    finite_lo, finite_hi = np.isfinite(lo), np.isfinite(hi)
    n = len(g)
    C_rows = np.zeros((0, n)) if C_rows is None else C_rows
    d_rows = np.zeros(0) if d_rows is None else d_rows
    C = np.hstack([A.T, C_rows.T, np.eye(n)[:, finite_lo], -np.eye(n)[:, finite_hi]])
    c = np.concatenate([b, d_rows, lo[finite_lo], -hi[finite_hi]])
    if C.shape[1] == 0:
        return np.linalg.solve(H, -g)
    return quadprog.solve_qp(H, -g, C, c, len(b))[0]


def ours_and_reference(H, g, A, b, lo, hi, C=None, d=None):
    """Our solve, checked against quadprog's x: optimal and equal, or infeasible where quadprog finds the
    constraints inconsistent (then the second value is None)."""
    ours = solve_qp(H, g, A, b, lo, hi) if C is None else solve_qp(H, g, A, b, lo, hi, C=C, d=d)
    try:
        x_ref = reference(H, g, A, b, lo, hi, C, d)
    except ValueError:  # quadprog: "constraints are inconsistent, no solution"
        assert ours["status"] == "infeasible"
        return ours, None
    assert ours["status"] == "optimal"
    np.testing.assert_allclose(ours["x"], x_ref, atol=1e-6)
    return ours, x_ref


def random_qp(rng):
    n = int(rng.integers(2, 40))
    m = int(rng.integers(0, min(n, 15) + 1))
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.01 * np.eye(n)
    g = 3 * rng.normal(size=n)
    A, b = rng.normal(size=(m, n)), 0.3 * rng.normal(size=m)
    lo, hi = -rng.uniform(0.05, 1, n), rng.uniform(0.05, 1, n)
    free = rng.random(n) < 0.2
    lo[free], hi[free] = -np.inf, np.inf
    return H, g, A, b, lo, hi


def test_random_qps_match_quadprog():
    rng = np.random.default_rng(7)
    optimal = infeasible = 0
    for _ in range(2000):
        H, g, A, b, lo, hi = random_qp(rng)
        ours, x_ref = ours_and_reference(H, g, A, b, lo, hi)
        if x_ref is None:
            infeasible += 1
            continue
        assert np.all(ours["x"] >= lo - 1e-9) and np.all(ours["x"] <= hi + 1e-9)
        if len(b):
            np.testing.assert_allclose(A @ ours["x"], b, atol=1e-9)
        optimal += 1
    assert optimal > 1000 and infeasible > 10  # both branches exercised


def test_warm_started_solves_match_quadprog_whatever_the_guess():
    """The primal-dual pass is used only when it satisfies KKT; wrong guesses fall back."""
    rng = np.random.default_rng(8)
    used = 0
    for _ in range(1000):
        H, g, A, b, lo, hi = random_qp(rng)
        cold = solve_qp(H, g, A, b, lo, hi)
        if cold["status"] != "optimal":
            continue
        # the right guess (a neighbouring problem's active set) and a random one
        m, n = len(b), len(g)
        random_guess = [m + 2 * i + int(rng.integers(0, 2)) for i in range(n) if rng.random() < 0.3]
        for guess in (cold["active"], random_guess):
            g2 = g + 0.01 * rng.normal(size=n)
            warm = solve_qp(H, g2, A, b, lo, hi, warm_start=guess)
            np.testing.assert_allclose(warm["x"], reference(H, g2, A, b, lo, hi), atol=1e-6)
            used += warm["solved_by_guess"]
    assert used > 100  # the fast path did serve


def test_active_set_reports_the_bounds_that_hold_with_equality():
    H, g = np.eye(3), np.array([-5.0, 5.0, 0.0])
    r = solve_qp(H, g, None, None, -np.ones(3), np.ones(3))
    np.testing.assert_allclose(r["x"], [1.0, -1.0, 0.0])
    assert sorted(r["active"]) == [1, 2]  # upper bound of x0 (2*0+1), lower bound of x1 (2*1+0)


def test_bad_qp_input():
    with pytest.raises(ValueError, match="finite"):
        solve_qp(np.eye(2), np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="bounds of variable 1"):
        solve_qp(np.eye(2), np.zeros(2), None, None, np.array([0.0, 1.0]), np.array([1.0, 0.0]))
    assert solve_qp(-np.eye(2), np.zeros(2))["status"] == "not_convex"


# ---- issue 11: solve_qp checks its input and never reports a number that is not a solution


def assert_no_solution(r, status, objective):
    assert r["status"] == status, r
    assert np.isnan(r["x"]).all(), r["x"]
    assert r["active"] == []
    if np.isnan(objective):
        assert np.isnan(r["objective"]), r["objective"]
    else:
        assert r["objective"] == objective


def test_a_non_symmetric_hessian_is_refused_naming_the_entries():
    """It used to be solved from one triangle: [-0.5, 0.5] instead of the symmetric part's [-2/3, 2/3]."""
    H = np.array([[2.0, 1.0], [0.0, 2.0]])
    with pytest.raises(ValueError, match=r"solve_qp: H must be symmetric, but H\[0, 1\] = 1 and H\[1, 0\] = 0 "
                                         r"\(relative difference 0\.5 > tolerance 1e-10\)"):
        solve_qp(H, np.array([1.0, -1.0]))
    r = solve_qp(0.5 * (H + H.T), np.array([1.0, -1.0]))
    np.testing.assert_allclose(r["x"], [-2 / 3, 2 / 3], rtol=1e-14)


def test_round_off_asymmetry_is_accepted():
    rng = np.random.default_rng(1)
    M = rng.normal(size=(6, 6))
    H = M @ M.T + np.eye(6)
    H_noisy = H * (1 + 1e-13 * rng.normal(size=H.shape))  # each entry off by ~1e-13, relative
    np.testing.assert_allclose(solve_qp(H_noisy, np.ones(6))["x"], np.linalg.solve(H, -np.ones(6)), rtol=1e-10)
    H_bad = H.copy()
    H_bad[4, 1] *= 1 + 1e-8
    with pytest.raises(ValueError, match=r"H must be symmetric, but H\[1, 4\] = .* and H\[4, 1\] = "):
        solve_qp(H_bad, np.ones(6))


def test_more_equality_rows_than_variables():
    """Used to return uninitialised memory as x. Dependent rows that agree are skipped; rows that
    disagree make it infeasible."""
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    r = solve_qp(np.eye(2), np.zeros(2), A, np.array([1.0, 2.0, 3.0]))
    assert r["status"] == "optimal"
    np.testing.assert_allclose(r["x"], [1.0, 2.0], atol=1e-12)
    assert r["objective"] == pytest.approx(2.5)
    assert_no_solution(solve_qp(np.eye(2), np.zeros(2), A, np.array([1.0, 2.0, 4.0])), "infeasible", np.inf)


def test_a_non_convex_hessian_gives_not_convex_with_nan_x():
    """solve_qp(-eye(3), ones(3)) said not_convex but returned uninitialised memory as x."""
    assert_no_solution(solve_qp(-np.eye(3), np.ones(3)), "not_convex", np.nan)
    v = np.array([1.0, 2.0, 3.0])
    assert_no_solution(solve_qp(np.outer(v, v), np.ones(3)), "not_convex", np.nan)  # singular (rank 1)
    # indefinite on the null space of A = [0 1] (x0 free, curvature -1)
    assert_no_solution(solve_qp(np.diag([-1.0, 1.0]), np.zeros(2), np.array([[0.0, 1.0]]), np.array([2.0])),
                       "not_convex", np.nan)


def test_a_hessian_positive_definite_on_the_null_space_of_a_is_solved():
    """H = diag(1, -1) (or diag(1, 0)) with x1 = 2 fixed by A: convex on the feasible set."""
    for H in (np.diag([1.0, -1.0]), np.diag([1.0, 0.0])):
        r = solve_qp(H, np.array([1.0, 0.0]), np.array([[0.0, 1.0]]), np.array([2.0]))
        assert r["status"] == "optimal", r
        np.testing.assert_allclose(r["x"], [-1.0, 2.0], atol=1e-9)
        assert r["objective"] == pytest.approx(0.5 * (1.0 + H[1, 1] * 4.0) - 1.0, abs=1e-9)
    # with bounds and a coupled row, against the reduced problem solved by hand: x0 + x1 = 1,
    # H = [[1, 0], [0, -0.5]] -> on x1 = 1 - x0: 1/2 x0^2 - 1/4 (1 - x0)^2 + g'x, curvature 1/2
    r = solve_qp(np.diag([1.0, -0.5]), np.array([0.0, 0.0]), np.array([[1.0, 1.0]]), np.array([1.0]),
                 np.array([-10.0, -10.0]), np.array([10.0, 10.0]))
    assert r["status"] == "optimal"
    np.testing.assert_allclose(r["x"], [-1.0, 2.0], atol=1e-9)  # d/dx0: x0 + 1/2 (1 - x0) = 0


def test_an_infeasible_qp_reports_an_infinite_objective_not_zero():
    A = np.array([[1.0, 1.0]])
    assert_no_solution(solve_qp(np.eye(2), np.zeros(2), A, np.array([5.0]), -np.ones(2), np.ones(2)),
                       "infeasible", np.inf)


@pytest.mark.parametrize("lower, upper, shown", [(np.inf, np.inf, "inf, upper = inf"),
                                                 (-np.inf, -np.inf, "-inf, upper = -inf"),
                                                 (np.inf, 1.0, "inf, upper = 1"), (0.0, -np.inf, "0, upper = -inf"),
                                                 (np.nan, 1.0, "nan, upper = 1"), (2.5, 1.0, "2.5, upper = 1")])
def test_bounds_that_no_x_can_meet_are_refused(lower, upper, shown):
    """lower = upper = +inf used to give "optimal" with x = 0."""
    lo, hi = np.array([-1.0, lower]), np.array([1.0, upper])
    with pytest.raises(ValueError, match=rf"solve_qp: bounds of variable 1 are invalid: lower = {shown} "
                                         r"\(need lower <= upper, lower < \+inf, upper > -inf\)"):
        solve_qp(np.eye(2), np.zeros(2), None, None, lo, hi)


def test_an_overflowing_result_is_a_numerical_error_not_optimal():
    """Finite input whose minimiser is beyond the doubles used to give "optimal" with x = -inf."""
    assert_no_solution(solve_qp(np.array([[1e-300]]), np.array([1e300])), "numerical_error", np.nan)
    r = solve_qp(np.array([[1e-300]]), np.array([1e300]), None, None, np.array([-5.0]), np.array([5.0]))
    assert r["status"] == "optimal" and r["x"][0] == -5.0  # the bound keeps it finite


@pytest.mark.parametrize("field, args, message", [
    ("H", (np.array([[1.0, 0.0], [0.0, np.inf]]), np.zeros(2)), r"H must be finite, got H\[1, 1\] = inf"),
    ("g", (np.eye(2), np.array([0.0, np.nan])), r"g must be finite, got g\[1\] = nan"),
    ("A", (np.eye(2), np.zeros(2), np.array([[1.0, np.nan]]), np.zeros(1)), r"A must be finite, got A\[0, 1\] = nan"),
    ("b", (np.eye(2), np.zeros(2), np.array([[1.0, 0.0]]), np.array([np.inf])), r"b must be finite, got b\[0\] = inf"),
])
def test_non_finite_input_is_refused_naming_the_entry(field, args, message):
    with pytest.raises(ValueError, match="solve_qp: " + message):
        solve_qp(*args)


def test_every_optimal_x_is_finite_and_within_its_bounds():
    rng = np.random.default_rng(21)
    for _ in range(300):
        H, g, A, b, lo, hi = random_qp(rng)
        H *= 10.0 ** rng.uniform(-8, 8)  # badly scaled Hessians
        r = solve_qp(H, g, A, b, lo, hi)
        if r["status"] == "optimal":
            assert np.isfinite(r["x"]).all() and np.isfinite(r["objective"])
            assert np.all(r["x"] >= lo - 1e-9) and np.all(r["x"] <= hi + 1e-9)
        else:
            assert np.isnan(r["x"]).all()


def test_random_qps_with_inequality_rows_match_quadprog():
    rng = np.random.default_rng(11)
    optimal = infeasible = rows_active = 0
    for _ in range(1500):
        H, g, A, b, lo, hi = random_qp(rng)
        n = len(g)
        p = int(rng.integers(1, 12))
        C, d = rng.normal(size=(p, n)), 0.5 * rng.normal(size=p)
        ours, x_ref = ours_and_reference(H, g, A, b, lo, hi, C, d)
        if x_ref is None:
            infeasible += 1
            continue
        assert np.all(C @ ours["x"] >= d - 1e-9)
        m = len(b)
        active_rows = [c - m - 2 * n for c in ours["active"] if c >= m + 2 * n]
        np.testing.assert_allclose(C[active_rows] @ ours["x"], d[active_rows], atol=1e-9)
        rows_active += bool(active_rows)
        optimal += 1
    assert optimal > 500 and infeasible > 10 and rows_active > 300  # every branch exercised


def test_a_warm_start_that_breaks_an_inequality_row_falls_back_to_the_dual_method():
    """The bound guess ignores the rows: where its minimiser breaks one, the whole QP is solved."""
    H, g = np.eye(2), np.array([-1.0, -1.0])  # unconstrained minimum (1, 1)
    C, d = np.array([[-1.0, -1.0]]), np.array([-1.0])  # x0 + x1 <= 1
    lo, hi = np.full(2, -5.0), np.full(2, 5.0)
    warm = solve_qp(H, g, lower=lo, upper=hi, C=C, d=d, warm_start=[])
    assert warm["status"] == "optimal" and not warm["solved_by_guess"]
    np.testing.assert_allclose(warm["x"], [0.5, 0.5], atol=1e-12)
    assert warm["active"] == [4]  # m + 2 n + 0
    free = solve_qp(H, g, lower=lo, upper=hi, C=C, d=d - 10.0, warm_start=[])  # x0 + x1 <= 11
    assert free["solved_by_guess"]  # the row holds at the guess: taken as it is
    np.testing.assert_allclose(free["x"], [1.0, 1.0], atol=1e-12)


def test_inequality_rows_that_no_x_can_meet_are_infeasible():
    C, d = np.array([[1.0], [-1.0]]), np.array([1.0, 0.0])  # x >= 1 and x <= 0
    out = solve_qp(np.eye(1), np.zeros(1), C=C, d=d)
    assert out["status"] == "infeasible" and np.isnan(out["x"]).all()


@pytest.mark.parametrize("C, d, shown", [
    (np.ones((1, 3)), np.zeros(1), "C must be p x n"),
    (np.ones((2, 2)), np.zeros(1), "C must be p x n"),
    (np.array([[1.0, np.nan]]), np.zeros(1), "C[0, 1]"),
    (np.ones((1, 2)), np.array([np.inf]), "d[0]"),
])
def test_bad_inequality_rows_are_refused_naming_them(C, d, shown):
    with pytest.raises(ValueError, match=shown.replace("[", r"\[")):
        solve_qp(np.eye(2), np.zeros(2), C=C, d=d)
