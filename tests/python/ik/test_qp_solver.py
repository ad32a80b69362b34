"""Our Goldfarb-Idnani QP against quadprog (an independent dual active-set code, test-only)."""
import numpy as np
import pytest

from dshumanoid._core.ik import solve_qp

quadprog = pytest.importorskip("quadprog", reason="quadprog (PyPI) is a test dependency: install .[test]")


def reference(H, g, A, b, lo, hi):
    """quadprog: min 1/2 x'Gx - a'x s.t. C'x >= b with the first meq columns equalities."""
    finite_lo, finite_hi = np.isfinite(lo), np.isfinite(hi)
    n = len(g)
    C = np.hstack([A.T, np.eye(n)[:, finite_lo], -np.eye(n)[:, finite_hi]])
    c = np.concatenate([b, lo[finite_lo], -hi[finite_hi]])
    if C.shape[1] == 0:
        return np.linalg.solve(H, -g)
    return quadprog.solve_qp(H, -g, C, c, len(b))[0]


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
        ours = solve_qp(H, g, A, b, lo, hi)
        try:
            x_ref = reference(H, g, A, b, lo, hi)
        except ValueError:  # quadprog: "constraints are inconsistent, no solution"
            assert ours["status"] == "infeasible"
            infeasible += 1
            continue
        assert ours["status"] == "optimal"
        np.testing.assert_allclose(ours["x"], x_ref, atol=1e-6)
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
