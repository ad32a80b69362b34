"""Preprocessing of demonstrations: velocity estimation accuracy on an analytic circle (with and
without noise), subsampling, alignment to the attractor (with its shift warning), trimming of
standing-still starts and ends, the warning for stacked demos and input validation messages (transposition)."""
import numpy as np
import pytest

from dshumanoid import learn
from dshumanoid.learn import (DemonstrationWarning, align_to_attractor, check_jumps, estimate_velocities, still_bounds,
                             subsample, trim_still, validate_demonstrations)
from dshumanoid.learn.preprocess import TRIM_RADIUS, TRIM_THRESHOLD


def circle(n=1000, dt=0.003, radius=100.0, omega=2.0):
    """Positions (n, 2) [mm] and exact velocities (n, 2) [mm/s] of x = R (cos wt, sin wt)."""
    t = np.arange(n) * dt
    pos = radius * np.column_stack([np.cos(omega * t), np.sin(omega * t)])
    vel = radius * omega * np.column_stack([-np.sin(omega * t), np.cos(omega * t)])
    return pos, vel


def rms(a):
    return float(np.sqrt(np.mean(np.sum(a**2, axis=1))))


# ---------------------------------------------------------------- velocities

def test_velocities_of_a_clean_circle_are_accurate():
    pos, vel = circle()
    est = estimate_velocities(pos, 0.003, zero_final_velocity=False)
    speed = 200.0  # R w [mm/s]
    # inside: central differences of a smooth curve, error O(dt^2) plus the filter's O(dt^4) bias
    assert np.abs(est[1:-1] - vel[1:-1]).max() < 1e-3 * speed
    # at the ends: one-sided differences, error O(dt)
    assert np.abs(est[[0, -1]] - vel[[0, -1]]).max() < 1e-2 * speed
    raw = estimate_velocities(pos, 0.003, smoothing=0, zero_final_velocity=False)
    np.testing.assert_allclose(raw, np.gradient(pos, 0.003, axis=0))  # no smoothing = plain differences


def test_smoothing_removes_most_of_the_noise(rng):
    pos, vel = circle()
    noisy = pos + rng.normal(scale=0.05, size=pos.shape)  # 0.05 mm of measurement noise
    inner = slice(20, -20)
    raw_err = rms((estimate_velocities(noisy, 0.003, smoothing=0) - vel)[inner])
    smooth_err = rms((estimate_velocities(noisy, 0.003) - vel)[inner])
    assert raw_err > 5.0  # differencing amplifies the noise: ~ 0.05 / (sqrt(2) 0.003) mm/s
    assert smooth_err < raw_err / 4
    assert smooth_err < 0.02 * 200.0  # under 2 % of the speed
    assert rms((estimate_velocities(noisy, 0.003, smoothing=31) - vel)[inner]) < smooth_err  # wider: smoother


def test_final_velocity_is_zero_by_default_and_inputs_are_not_modified():
    pos, _ = circle(100)
    before = pos.copy()
    est = estimate_velocities(pos, 0.003)
    np.testing.assert_array_equal(est[-1], 0.0)
    assert np.linalg.norm(est[-2]) > 100.0
    np.testing.assert_array_equal(pos, before)


def test_lists_of_demos_of_different_lengths_and_dts():
    a, va = circle(300, 0.003)
    b, vb = circle(120, 0.01)
    est = estimate_velocities([a, b], [0.003, 0.01], zero_final_velocity=False)
    assert isinstance(est, list) and [e.shape for e in est] == [(300, 2), (120, 2)]
    assert np.abs(est[0][1:-1] - va[1:-1]).max() < 0.2
    assert np.abs(est[1][1:-1] - vb[1:-1]).max() < 2.0
    same_dt = estimate_velocities([a, a], 0.003)
    np.testing.assert_array_equal(same_dt[0], same_dt[1])


def test_short_demos_shrink_the_window_or_skip_smoothing():
    pos, _ = circle(9, 0.01)
    est = estimate_velocities(pos, 0.01, zero_final_velocity=False)  # window 15 -> 9
    assert est.shape == (9, 2) and np.all(np.isfinite(est))
    two = np.array([[0.0, 0.0], [1.0, 2.0]])
    np.testing.assert_allclose(estimate_velocities(two, 0.5, zero_final_velocity=False), [[2.0, 4.0], [2.0, 4.0]])


def test_velocity_estimation_rejects_bad_input():
    pos, _ = circle(50)
    with pytest.raises(ValueError, match=r"demo 0: dt is 0.0, expected > 0"):
        estimate_velocities(pos, 0.0)
    with pytest.raises(ValueError, match=r"dt: 3 values for 2 demonstrations"):
        estimate_velocities([pos, pos], [0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="odd window"):
        estimate_velocities(pos, 0.1, smoothing=10)
    with pytest.raises(ValueError, match="smoothing is -1"):
        estimate_velocities(pos, 0.1, smoothing=-1)
    bad = pos.copy()
    bad[12, 1] = np.nan
    with pytest.raises(ValueError, match=r"demo 1: positions row 12 holds NaN or Inf"):
        estimate_velocities([pos, bad], 0.1)
    with pytest.raises(ValueError, match=r"demo 0: positions has 1 point\(s\), at least 2 needed"):
        estimate_velocities(pos[:1], 0.1)


# ---------------------------------------------------------------- subsampling

def test_subsample_keeps_every_step_th_sample_and_the_last():
    x = np.arange(20.0).reshape(10, 2)
    np.testing.assert_array_equal(subsample(x, 2)[:, 0], [0, 4, 8, 12, 16, 18])
    np.testing.assert_array_equal(subsample(x, 2, keep_last=False)[:, 0], [0, 4, 8, 12, 16])
    np.testing.assert_array_equal(subsample(x, 3)[:, 0], [0, 6, 12, 18])  # 9 is on the stride: not twice
    np.testing.assert_array_equal(subsample(x, 1), x)
    t = np.arange(7.0)
    out = subsample([x, t], 4)
    assert isinstance(out, list)
    np.testing.assert_array_equal(out[1], [0, 4, 6])
    y = subsample(x, 2)
    y[0, 0] = 99.0
    assert x[0, 0] == 0.0  # a copy


@pytest.mark.parametrize("step", [0, -2, 1.5, True])
def test_subsample_rejects_bad_steps(step):
    with pytest.raises(ValueError, match="step is"):
        subsample(np.zeros((5, 2)), step)


def test_subsample_rejects_empty_demos():
    with pytest.raises(ValueError, match=r"demo 1: traj has shape \(0, 2\)"):
        subsample([np.zeros((3, 2)), np.zeros((0, 2))], 2)


# ---------------------------------------------------------------- alignment

def test_align_to_the_mean_final_point_as_ds_opt():
    a = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.1]])
    b = np.array([[5.0, 0.0], [3.0, 1.9]])
    with pytest.warns(DemonstrationWarning, match=r"demo 0 by 0\.5099, demo 1 by 0\.5099"):
        (sa, sb), att = align_to_attractor([a, b])
    np.testing.assert_allclose(att, [2.5, 2.0])
    np.testing.assert_array_equal(sa[-1], att)
    np.testing.assert_array_equal(sb[-1], att)
    np.testing.assert_allclose(np.diff(sa, axis=0), np.diff(a, axis=0))  # a translation
    np.testing.assert_allclose(sa[0], a[0] + [0.5, -0.1])
    assert a[-1, 1] == 2.1  # input untouched


def test_align_to_a_given_attractor_and_single_demo():
    a = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    with pytest.warns(DemonstrationWarning, match=r"demo 0 by 1\.5"):
        shifted, att = align_to_attractor(a, [0.0, 0.0, 0.5])
    assert isinstance(shifted, np.ndarray)
    np.testing.assert_array_equal(shifted, [[-1.0, -1.0, -0.5], [0.0, 0.0, 0.5]])
    with pytest.raises(ValueError, match=r"attractor has shape \(2,\), expected \(3,\)"):
        align_to_attractor(a, [0.0, 0.0])
    with pytest.raises(ValueError, match="attractor .* is not finite"):
        align_to_attractor(a, [0.0, np.inf, 0.0])


# ---------------------------------------------------------------- validation

def test_validation_names_the_demo_and_field():
    good = np.zeros((5, 2))
    with pytest.raises(ValueError, match=r"demo 1: positions must have shape \(N, M\), got \(5,\)"):
        validate_demonstrations([good, np.zeros(5)])
    with pytest.raises(ValueError, match=r"demo 2: positions has M = 3 coordinates per point, expected M = 2"):
        validate_demonstrations([good, good, np.zeros((5, 3))])
    with pytest.raises(ValueError, match=r"demo 0: positions has M = 2 .* expected M = 3"):
        validate_demonstrations([good], M=3)
    with pytest.raises(ValueError, match=r"velocities: 1 demonstrations given for 2"):
        validate_demonstrations([good, good], [good])
    with pytest.raises(ValueError, match=r"demo 1: velocities has shape \(4, 2\), positions \(5, 2\)"):
        validate_demonstrations([good, good], [good, np.zeros((4, 2))])
    bad = good.copy()
    bad[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"demo 1: velocities row 3 holds NaN or Inf"):
        validate_demonstrations([good, good], [good, bad])
    with pytest.raises(ValueError, match=r"demo 0: positions is not a numeric array"):
        validate_demonstrations([[["a", "b"]]])
    with pytest.raises(ValueError, match="no demonstrations"):
        validate_demonstrations([])
    with pytest.raises(ValueError, match="expected an array"):
        validate_demonstrations("positions.csv")


def test_validation_converts_to_float_arrays():
    pos, vel = validate_demonstrations([[[0, 1], [2, 3]]], [np.ones((2, 2), dtype=np.float32)])
    assert pos[0].dtype == np.float64 and pos[0].flags.c_contiguous and pos[0].shape == (2, 2)
    assert vel[0].dtype == np.float64


# ---------------------------------------------------------------- real demonstrations

def test_estimated_velocities_of_every_lasa_demo_match_the_files(lasa_dir):
    """On all 26 x 7 LASA demos the estimate agrees with the velocities stored in the files to
    within 1 % of the mean speed (both come from the same positions; the files' own method is
    not documented), and the demo ends at rest as in the files."""
    from dshumanoid.learn import LASA_SHAPE_NAMES, load_lasa_shape, velocity_rmse

    worst = 0.0
    for name in LASA_SHAPE_NAMES:
        for demo in load_lasa_shape(name, lasa_dir).demos:
            est = estimate_velocities(demo.pos, demo.dt)
            np.testing.assert_array_equal(est[-1], demo.vel[-1])
            inner = slice(5, -5)  # the files treat the first and last samples their own way
            rel = velocity_rmse(est[inner], demo.vel[inner]) / np.linalg.norm(demo.vel, axis=1).mean()
            worst = max(worst, rel)
    assert worst < 0.01


def test_a_small_shift_does_not_warn_and_the_tolerance_is_an_option():
    a = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    b = a + [0.0, 0.01]  # ends 1 cm from a: 0.35 % of the extent, under the 2 % default
    align_to_attractor([a, b])  # warnings are errors in the tests
    with pytest.warns(DemonstrationWarning, match=r"by more than 0\.001 \[L\]: demo 0 by 0\.005, demo 1 by 0\.005"):
        align_to_attractor([a, b], tolerance=1e-3)


# ---------------------------------------------------------------- trimming, jumps, transposition

def walk_with_rests(rng, still=(100, 150), noise=1e-4):
    """A straight 2-m walk at up to 0.5 m/s (dt 0.01 s) with a smooth start and stop, standing still before and after."""
    dt = 0.01
    tau = np.linspace(0, 1, 800)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    walk = np.outer(s, [2.0, 0.0])
    x = np.vstack([np.repeat(walk[:1], still[0], 0), walk, np.repeat(walk[-1:], still[1], 0)])
    return x + rng.normal(scale=noise, size=x.shape), dt


def test_trim_cuts_the_standing_still_start_and_end_with_hysteresis(rng):
    x, dt = walk_with_rests(rng)
    v = estimate_velocities(x, dt, zero_final_velocity=False)
    first, last = still_bounds(v)
    speed = np.linalg.norm(v, axis=1)
    high = TRIM_THRESHOLD * np.percentile(speed, 95)
    # the rests are cut (motion starts at row 100, ends at row 899) ...
    assert 100 <= first < 200 and 800 < last <= 900, (first, last)
    # ... but the ramps below the start threshold and above the lower (hysteresis) one are kept
    assert speed[first] < high and speed[last] < high
    assert first < np.flatnonzero(speed > high)[0] and last > np.flatnonzero(speed > high)[-1]
    trimmed = trim_still(x, dt)
    np.testing.assert_array_equal(trimmed, x[first:last + 1])
    # no hysteresis (low = high): a shorter cut part
    f1, l1 = still_bounds(v, hysteresis=1.0)
    assert f1 > first and l1 < last
    with pytest.raises(ValueError, match=r"hysteresis is 0, expected in \(0, 1\]"):
        still_bounds(v, hysteresis=0)


def test_trim_keeps_a_slow_approach_that_still_travels():
    t = np.linspace(0, 10, 1001)
    x = np.outer(np.exp(-t), [1.0, 0.5])  # an exponential approach: slow at the end, never still
    v = np.gradient(x, t, axis=0)
    first, last = still_bounds(v, x)
    assert np.linalg.norm(x[last] - x[-1]) <= TRIM_RADIUS * np.linalg.norm(x.max(0) - x.min(0)) + 1e-12
    assert still_bounds(v)[1] < last  # speed alone would cut the approach


def test_fit_lpvds_trims_walking_demos(rng):
    demos = [walk_with_rests(rng)[0] + [0.0, dy] for dy in (0.0, 0.02)]
    fit = learn.fit_lpvds(demos, [2.0, 0.0], dt=0.01, seed=0)
    assert all(len(p) < len(d) - 150 for p, d in zip(fit.positions, demos))
    assert [b[0] for b in fit.trimmed] == [still_bounds(estimate_velocities(d, 0.01), d)[0] for d in demos]
    full = learn.fit_lpvds(demos, [2.0, 0.0], dt=0.01, seed=0, trim=False)
    assert [len(p) for p in full.positions] == [len(d) for d in demos]
    with pytest.raises(ValueError, match="trim must be True, False or a dict of threshold"):
        learn.fit_lpvds(demos, dt=0.01, trim={"speed": 1})


def test_stacked_demos_warn_of_the_jump():
    t = np.linspace(0, 1, 100)[:, None]
    a = np.hstack([1 - t, 2 * (1 - t)])
    b = np.hstack([-(1 - t), 1 - t])
    with pytest.warns(DemonstrationWarning, match=r"demo 0 jumps 1 time\(s\) in position \(1\.414 between rows 99 and "
                                                  r"100.*stacked into one array\? Pass them as a list"):
        found = check_jumps(np.vstack([a, b]))
    assert found == [(0, 100, pytest.approx(np.sqrt(2)))]
    check_jumps([a, b])  # no warning: warnings are errors here
    with pytest.warns(DemonstrationWarning, match="fit_lpvds: demo 0 jumps"):
        learn.fit_lpvds(np.vstack([a, b]), np.zeros(2), dt=0.01, seed=0, align_ends=False)


def test_transposed_input_is_named_with_its_shape():
    x = np.zeros((3, 673))
    with pytest.raises(ValueError, match=r"demo 0: positions has shape \(3, 673\).*transposed\? Points are rows, \(N, M\); "
                                         r"pass its \.T, shape \(673, 3\)"):
        learn.fit_lpvds(x, dt=0.01)
    good = np.random.default_rng(0).normal(size=(5, 3))
    with pytest.raises(ValueError, match=r"demo 1: positions has M = 5 .*expected M = 3.*transposed\? it has shape \(3, 5\)"):
        validate_demonstrations([good, good.T])


def test_a_short_still_start_is_kept():
    walk = np.linspace([0.0, 0.0], [2.0, 0.0], 800)  # sets off at once at 0.25 m/s (dt 0.01 s)
    x = np.vstack([np.repeat(walk[:1], 30, axis=0), walk, np.repeat(walk[-1:], 150, axis=0)])
    v = estimate_velocities(x, 0.01, zero_final_velocity=False)
    first, last = still_bounds(v, x)
    assert first == 0 and 825 < last <= 845  # 30 still samples (< 50) kept, the 150 at the end cut (walk ends at 829)
    assert 15 < still_bounds(v, x, min_still=10)[0] <= 30
