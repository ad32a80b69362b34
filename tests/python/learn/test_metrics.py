"""Metrics of a learned DS: the C++ DTW against a pure-Python reference, RMSE and e_dot on
hand-made cases, rollouts (LpvDS in C++ and a Python velocity function agree) and the ds-opt
rollout evaluation, plus the error messages."""
import numpy as np
import pytest

from dshumanoid.ds import LpvDS
from dshumanoid.learn import (
    moving_samples,
    rollout_settings,
    dtw_distance,
    dtw_distances,
    evaluate_rollouts,
    final_distances,
    rollout,
    rollouts_from_demos,
    velocity_cosine_error,
    velocity_errors,
    velocity_rmse,
)
from dshumanoid.learn.metrics import DEFAULT_MAX_STEPS


def reference_dtw(s, t, window=None):
    """Textbook DTW on the full matrix; band |i - j| <= max(window, |n_s - n_t|)."""
    s, t = np.atleast_2d(np.asarray(s, float).T).T, np.atleast_2d(np.asarray(t, float).T).T
    ns, nt = len(s), len(t)
    w = max(ns, nt) if window is None else max(window, abs(ns - nt))
    D = np.full((ns + 1, nt + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(1, ns + 1):
        for j in range(max(1, i - w), min(nt, i + w) + 1):
            D[i, j] = np.linalg.norm(s[i - 1] - t[j - 1]) + min(D[i - 1, j], D[i, j - 1], D[i - 1, j - 1])
    return D[ns, nt]


def linear_ds(attractor, rate=1.0):
    """K = 1 LPV-DS x_dot = -rate (x - x*)."""
    M = len(attractor)
    return LpvDS(np.ones(1), np.asarray(attractor, float)[None, :], np.eye(M)[None], -rate * np.eye(M)[None],
                 np.asarray(attractor, float), name="linear")


# ---------------------------------------------------------------- DTW

def test_dtw_matches_the_python_reference_on_random_cases(rng):
    for trial in range(60):
        M = int(rng.integers(1, 4))
        s, t = rng.normal(size=(int(rng.integers(1, 40)), M)), rng.normal(size=(int(rng.integers(1, 40)), M))
        window = [None, 0, 2, 5, 20][trial % 5]
        assert dtw_distance(s, t, window=window) == pytest.approx(reference_dtw(s, t, window), rel=1e-12), trial


def test_dtw_identities(rng):
    s = rng.normal(size=(30, 2))
    assert dtw_distance(s, s) == 0.0
    assert dtw_distance(s, np.repeat(s, 2, axis=0), window=None) == 0.0  # a slower replay is no distance
    t = rng.normal(size=(45, 2))
    assert dtw_distance(s, t) == dtw_distance(t, s)
    assert dtw_distance(s, t, window=0) == dtw_distance(s, t, window=15)  # widened to |30 - 45|
    assert dtw_distance(s, t, window=None) <= dtw_distance(s, t, window=15)
    # window 0 on equal lengths: the sum of the pointwise distances
    u = rng.normal(size=(30, 2))
    assert dtw_distance(s, u, window=0) == pytest.approx(np.linalg.norm(s - u, axis=1).sum(), rel=1e-12)
    # 1-D series: s = 0 1 2 against t = 0 2 costs 1
    assert dtw_distance(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0])) == 1.0


def test_dtw_distances_pairs_and_errors(rng):
    s = [rng.normal(size=(n, 2)) for n in (5, 12, 30)]
    t = [rng.normal(size=(n, 2)) for n in (7, 12, 3)]
    np.testing.assert_allclose(dtw_distances(s, t), [reference_dtw(a, b, 20) for a, b in zip(s, t)], rtol=1e-12)
    with pytest.raises(ValueError, match="3 sequences in s but 2 in t"):
        dtw_distances(s, t[:2])
    with pytest.raises(ValueError, match=r"pair 1: dtw_distance: s has 2 coordinates per point, t has 3"):
        dtw_distances(s[:2], [t[0], np.zeros((4, 3))])


def test_dtw_rejects_bad_input():
    good = np.zeros((4, 2))
    with pytest.raises(ValueError, match="empty sequence"):
        dtw_distance(np.zeros((0, 2)), good)
    with pytest.raises(ValueError, match="s has 3 coordinates per point, t has 2"):
        dtw_distance(np.zeros((4, 3)), good)
    bad = good.copy()
    bad[2, 0] = np.nan
    with pytest.raises(ValueError, match="t row 2 is not finite"):
        dtw_distance(good, bad)
    with pytest.raises(ValueError, match="window is -3"):
        dtw_distance(good, good, window=-3)
    with pytest.raises(ValueError, match=r"must have shape \(N, M\) or \(N,\), got \(2, 2, 2\)"):
        dtw_distance(np.zeros((2, 2, 2)), good)


# ---------------------------------------------------------------- RMSE and e_dot

def test_rmse_is_the_mean_over_points_of_the_root_mean_over_coordinates():
    f = np.array([[1.0, 0.0], [0.0, 0.0]])
    v = np.array([[0.0, 0.0], [0.0, 2.0]])
    assert velocity_rmse(f, v) == pytest.approx((np.sqrt(0.5) + np.sqrt(2.0)) / 2)
    assert velocity_rmse(v, v) == 0.0
    # demos are pooled point by point: [a, b] == the concatenation
    assert velocity_rmse([f, v], [v, v]) == pytest.approx(velocity_rmse(np.vstack([f, v]), np.vstack([v, v])))


def test_e_dot_is_the_mean_of_one_minus_cosine():
    f = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0], [3.0, 0.0]])
    v = np.array([[0.0, 1.0], [-1.0, 0.0], [2.0, 2.0], [1.0, 0.0], [1.0, 1.0]])
    # 90 deg: 1; opposite: 2; same direction, other speed: 0; undefined (f = 0): 0; 45 deg: 1 - cos 45
    expected = (1.0 + 2.0 + 0.0 + 0.0 + (1.0 - np.sqrt(0.5))) / 5
    assert velocity_cosine_error(f, v) == pytest.approx(expected)
    assert velocity_cosine_error(v[:3], v[:3]) == pytest.approx(0.0, abs=1e-15)


def test_velocity_errors_of_a_linear_ds_on_its_own_field(rng):
    att = np.array([1.0, -1.0])
    ds = linear_ds(att, 2.0)
    X = rng.normal(size=(50, 2)) * 10
    V = -2.0 * (X - att)
    for field in (ds, lambda x: -2.0 * (x - att)):
        r = velocity_errors(field, X, V)
        assert r["rmse"] == pytest.approx(0.0, abs=1e-12) and r["e_dot"] == pytest.approx(0.0, abs=1e-12)
        assert r["predicted"].shape == (50, 2)
    rotated = V @ np.array([[0.0, -1.0], [1.0, 0.0]])  # every demo velocity turned by 90 deg
    r = velocity_errors(ds, [X[:20], X[20:]], [rotated[:20], rotated[20:]])
    assert r["e_dot"] == pytest.approx(1.0)
    assert r["rmse"] == pytest.approx(np.mean(np.linalg.norm(V, axis=1)))  # |e| = sqrt(2)|v|, / sqrt(M)


def test_velocity_metrics_reject_mismatched_input():
    with pytest.raises(ValueError, match=r"shapes \(3, 2\) and \(4, 2\) differ"):
        velocity_rmse(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="as many demos"):
        velocity_cosine_error([np.zeros((3, 2))], np.zeros((3, 2)))
    bad = np.zeros((3, 2))
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match=r"demo 1 row 1 holds NaN or Inf"):
        velocity_rmse([np.zeros((3, 2)), np.zeros((3, 2))], [np.zeros((3, 2)), bad])
    with pytest.raises(ValueError, match=r"returned shape \(2,\) for points \(3, 2\)"):
        velocity_errors(lambda x: np.zeros(2), np.zeros((3, 2)), np.zeros((3, 2)))


# ---------------------------------------------------------------- rollouts

def test_rollout_of_an_lpvds_and_of_its_python_field_agree():
    att = np.array([0.5, -0.5])
    ds = linear_ds(att, 1.5)
    x0 = np.array([40.0, 30.0])
    a = rollout(ds, x0)
    b = rollout(lambda x: -1.5 * (x - att), x0, attractor=att)
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # closed form of the Euler steps; stops at the first state within 1e-3 of x*
    q, e0 = 1.0 - 1.5 * 0.01, np.linalg.norm(x0 - att)
    n = int(np.ceil(np.log(1e-3 / e0) / np.log(q)))
    assert len(a) == n + 1
    assert np.linalg.norm(a[-1] - att) < 1e-3 <= np.linalg.norm(a[-2] - att)
    # without an attractor a Python field runs all max_steps steps
    assert len(rollout(lambda x: -(x - att), x0, max_steps=50)) == 51


def test_rollouts_start_at_the_20th_point_of_each_demo(rng):
    att = np.zeros(3)
    ds = linear_ds(att, 0.2)  # slow: 3000 steps do not reach the tolerance
    demos = [rng.normal(size=(n, 3)) * 50 for n in (40, 100)]
    paths = rollouts_from_demos(ds, demos)
    assert [len(p) for p in paths] == [3001, 3001]
    for p, d in zip(paths, demos):
        np.testing.assert_array_equal(p[0], d[19])
    np.testing.assert_allclose(final_distances(paths, att), [np.linalg.norm(d[19]) * 0.998**3000 for d in demos],
                               rtol=1e-9)
    with pytest.raises(ValueError, match=r"demo 1 has 19 points, needs more than start_index = 19"):
        rollouts_from_demos(ds, [demos[0], demos[0][:19]])
    with pytest.raises(ValueError, match="differs from the LpvDS's own"):
        rollouts_from_demos(ds, demos, attractor=np.ones(3))


def test_evaluate_rollouts_in_cpp_and_python_agree(rng):
    att = np.array([0.0, 0.0])
    ds = linear_ds(att, 1.0)
    # Demos that the DS reproduces from their 20th point: its own rollouts from earlier points.
    demos = [rollout(ds, x0) for x0 in rng.normal(size=(3, 2)) * 100]
    cpp = evaluate_rollouts(ds, demos)
    py = evaluate_rollouts(lambda x: -(x - att), demos, attractor=att)
    for key in ("dtw", "final_distance", "steps"):
        np.testing.assert_allclose(cpp[key], py[key], rtol=1e-12, atol=1e-12)
    assert cpp["converged"].dtype == bool and cpp["converged"].all() and py["converged"].all()
    assert np.all(cpp["final_distance"] < 1e-3)
    np.testing.assert_array_equal(cpp["steps"], [len(d) - 1 - 19 for d in demos])
    # Against the whole demo only its first 19 points cost something; from the start nothing.
    start = evaluate_rollouts(ds, demos, compare_from_start=True)
    np.testing.assert_array_equal(start["dtw"], 0.0)
    assert np.all(cpp["dtw"] > 0.0)
    np.testing.assert_allclose(cpp["dtw"], [reference_dtw(r, d, 20) for r, d in zip(cpp["rollouts"], demos)],
                               rtol=1e-12)
    with pytest.raises(ValueError, match="give the attractor"):
        evaluate_rollouts(lambda x: -x, demos)
    with pytest.raises(ValueError, match=r"demo 1 has 3 columns, expected M = 2"):
        evaluate_rollouts(ds, [demos[0], np.zeros((30, 3))])


def test_rollout_rejects_bad_settings():
    with pytest.raises(ValueError, match="dt is -0.1"):
        rollout(lambda x: -x, np.ones(2), dt=-0.1)
    with pytest.raises(ValueError, match="tolerance is 0"):
        rollout(lambda x: -x, np.ones(2), tolerance=0.0)
    with pytest.raises(ValueError, match="dt is 0"):
        rollout(linear_ds(np.zeros(2)), np.ones(2), dt=0.0)
    with pytest.raises(ValueError, match=r"rollout 0: shape \(3,\), expected \(n >= 1, 2\)"):
        final_distances([np.zeros(3)], np.zeros(2))


def test_rollout_steps_scale_with_the_data():
    # a slow DS over a long way (rate 0.05 /s from 4 m): 3000 steps of 0.01 s end 4 exp(-1.5) = 0.89 m short
    ds = LpvDS(np.array([1.0]), np.zeros((1, 2)), np.eye(2)[None], -0.05 * np.eye(2)[None], np.zeros(2))
    demo = np.linspace([4.0, 0.0], [0.0, 0.0], 400)
    short = evaluate_rollouts(ds, [demo], start_index=0, max_steps=DEFAULT_MAX_STEPS)
    scaled = evaluate_rollouts(ds, [demo], start_index=0)
    assert not short["converged"][0] and short["final_distance"][0] > 0.8
    assert scaled["converged"][0] and scaled["steps"][0] > DEFAULT_MAX_STEPS
    walk = np.linspace([4.0, 0.0], [0.0, 0.0], 4000)  # 0.1 m/s at dt 0.01 s: 40 s
    s = rollout_settings([walk], 0.01)
    assert s["dt"] == 0.01 and s["max_steps"] == pytest.approx(5 * 39.99 / 0.01, abs=2)  # 5 x 3999 steps of 0.01 s
    assert s["tolerance"] == pytest.approx(1e-3)
    assert rollout_settings([walk], velocity=ds)["max_steps"] > DEFAULT_MAX_STEPS  # the DS's speed along the demo
    lasa_like = np.linspace([40.0, 0.0], [0.0, 0.0], 201)  # 2 s: 5 x 2 s is under 3000 steps of 0.01 s
    assert rollout_settings([lasa_like], 0.01)["max_steps"] == DEFAULT_MAX_STEPS
    with pytest.raises(ValueError, match="give dt"):
        rollout_settings([demo])


def test_moving_samples_leave_out_the_rest():
    v = np.vstack([np.ones((30, 2)), np.full((70, 2), 1e-4)])
    mask = moving_samples(v)
    assert mask[:30].all() and not mask[30:].any()
