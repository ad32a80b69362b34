"""The learning pipeline on walking demonstrations like the original project's (walking_demos: the
original navigation models walked from their stored starts, standing still before and after), and
its learned models loaded with their Lyapunov matrix. Needs the shared data (skips without it,
fails on CI)."""
import numpy as np
import pytest

from dshumanoid import learn
from dshumanoid.ds import LpvDS
from shared_data import require_shared_data
from walking_demos import WALKING, original_model, walking_demos


@pytest.fixture(scope="module")
def models_dir():
    return require_shared_data("icub-assistant-models")


@pytest.fixture(scope="module")
def right(models_dir):
    demos, dt, attractor = walking_demos(models_dir, "nav-target1-right")
    return demos[:3], dt, attractor


def test_trimming_the_rests_takes_k_down_and_keeps_dt(right, models_dir):
    demos, dt, attractor = right
    plain = learn.fit_lpvds(demos, attractor, dt=dt, seed=0, trim=False)
    fit = learn.fit_lpvds(demos, attractor, dt=dt, seed=0)
    merged = learn.fit_lpvds(demos, attractor, dt=dt, seed=0, merge=True)
    assert fit.K < plain.K and merged.K < fit.K, (plain.K, fit.K, merged.K)
    assert merged.K <= 10
    # the prior scaled to a walk (wider expected clusters): K within 2x of the original's (3)
    walking = learn.fit_lpvds(demos, attractor, dt=dt, seed=0, **WALKING)
    assert walking.K <= 2 * original_model(models_dir, "nav-target1-right").K and walking.ds.stable, walking.K
    assert fit.ds.dt == dt and merged.ds.stable
    # e_dot on all samples is dominated by the rests; on the moving ones it is small
    assert plain.e_dot["moving"] < 0.1 < plain.e_dot["all"]
    # the rests are cut: the trimmed demos start and end moving
    still = int(2.5 / dt)  # walking_demos stands 2.5 s before walking off, 3 s after arriving
    for p, (first, last), d in zip(fit.positions, fit.trimmed, demos):
        assert len(p) == last - first + 1 and still - 50 < first <= still + 50 and last < len(d) - 250
        assert np.linalg.norm(d[first] - d[0]) < 0.02  # still where the robot stood
    # a held-out start converges with the rollout steps scaled to the walk
    ro = learn.evaluate_rollouts(merged.ds, [learn.trim_still(d, dt) for d in demos], start_index=0)
    assert np.all(ro["converged"]), ro["final_distance"]
    short = learn.evaluate_rollouts(merged.ds, [learn.trim_still(d, dt) for d in demos], start_index=0, max_steps=3000)
    assert not np.any(short["converged"])  # the ds-opt protocol's 30 s are too short for a 4-m walk


def test_demos_ending_apart_warn_naming_the_shift(right):
    demos, dt, attractor = right
    apart = [demos[0], demos[1] + [0.0, 0.6]]
    for verbose in (False, True):
        with pytest.warns(learn.DemonstrationWarning, match=r"demo 0 by 0\.29\d*, demo 1 by 0\.29"):
            learn.fit_lpvds(apart, dt=dt, seed=0, verbose=verbose)


def test_the_original_left_model_loads_certified_with_its_p(models_dir):
    path = models_dir / "nav-target1-left.yml"
    with pytest.raises(ValueError, match="component 0 .*with P = I"):
        learn.load_lpvds(path)
    # a P under which every A_k' P + P A_k < 0 (found by a search over 2 x 2 SPD matrices)
    P = [[1.0, -0.21], [-0.21, 0.157]]
    ds = learn.load_lpvds(path, P=P)
    assert ds.stable and np.all(ds.stability_margins < 0)
    np.testing.assert_array_equal(LpvDS.load(path, P=P).P, P)    # the same through the core's load
    with pytest.raises(ValueError, match=r"nav-target1-left.yml': P must be M x M = 2 x 2, got 3 x 3"):
        LpvDS.load(path, P=np.eye(3))
    np.testing.assert_array_equal(ds.P, P)
    unchecked = original_model(models_dir, "nav-target1-left")
    np.testing.assert_array_equal(ds.A, unchecked.A)
    assert ds.dt == unchecked.dt and ds.prior_scale == unchecked.prior_scale
    np.testing.assert_array_equal(ds.starts, unchecked.starts)
    # the text folder of the same model too
    assert learn.load_lpvds(models_dir / "nav-target1-left", P=P).stable


def test_a_stored_p_of_a_ds_opt_export_is_read(models_dir, tmp_path):
    text = (models_dir / "nav-target1-left.yml").read_text()
    with_p = tmp_path / "left-with-P.yml"
    with_p.write_text(text + "P: [1.0, -0.21, -0.21, 0.157]\n")  # M*M numbers, column-major as A
    ds = learn.load_lpvds(with_p)
    assert ds.stable
    np.testing.assert_array_equal(ds.P, [[1.0, -0.21], [-0.21, 0.157]])
    bad = tmp_path / "left-bad-P.yml"
    bad.write_text(text + "P: [1.0, 0.0, 1.0]\n")
    with pytest.raises(ValueError, match=r"left-bad-P.yml': field 'P' \(line \d+\): holds 3 numbers, expected M\*M = 4"):
        learn.load_lpvds(bad)
