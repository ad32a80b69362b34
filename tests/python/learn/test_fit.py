"""fit_lpvds (Section IV, eqs. 19-20): recovery of a known stable LPV-DS, stability and convergence
of every fit, reproducibility, degenerate input, the A-step against an SDP solved by cvxpy, model
files of the learned DS."""
import numpy as np
import pytest

from dshumanoid import learn
from dshumanoid._core import learn as core_learn
from dshumanoid.ds import LpvDS

ROLLOUT = dict(dt=0.01, max_steps=3000, tolerance=1e-3)


def known_lpvds(M, seed=0):
    """A stable LPV-DS (P = I) with K = 3 Gaussians spread along the way to the attractor at 0."""
    rng = np.random.default_rng(seed)
    K = 3
    mu = np.array([[4.0, 3.0, 0, 0][:M], [2.0, -2.0, 1, 0][:M], [0.5, 0.5, -0.5, 0][:M]])
    sigma = np.array([np.eye(M) * s for s in (2.0, 1.5, 0.8)])
    A = []
    for _ in range(K):
        S = rng.normal(size=(M, M)) * 0.5
        W = rng.normal(size=(M, M))
        A.append(-(S @ S.T + 0.8 * np.eye(M)) + 1.5 * (W - W.T) / 2)
    return LpvDS(np.full(K, 1 / K), mu, sigma, np.array(A), np.zeros(M))


def demos_of(ds, starts, spacing=0.03):
    """Rollouts resampled every `spacing` of arc length (a demonstrator's pace, rather than the
    exponential crawl into the attractor that would put most points at x*), with f(x) as velocity."""
    pos, vel = [], []
    for x0 in starts:
        r = ds.rollout(np.asarray(x0, float), 0.005, 20000, 1e-4)
        keep, last = [0], r[0]
        for i in range(1, len(r)):
            if np.linalg.norm(r[i] - last) >= spacing:
                keep.append(i)
                last = r[i]
        keep.append(len(r) - 1)
        pos.append(r[keep])
        vel.append(ds.velocity(r[keep]))
    return pos, vel


@pytest.mark.parametrize("M", [2, 3])
def test_recovers_a_known_stable_lpvds(M):
    true = known_lpvds(M)
    starts = [[6, 4, 2][:M], [5, -3, -1][:M], [-3, 5, 1][:M], [6, 0, -2][:M], [2, 6, 0][:M]]
    pos, vel = demos_of(true, starts)
    fit = learn.fit_lpvds(pos, np.zeros(M), velocities=vel, seed=1)
    pred = [fit.ds.velocity(p) for p in pos]
    speed = np.mean(np.linalg.norm(np.vstack(vel), axis=1))
    rmse = learn.velocity_rmse(pred, vel)
    assert rmse < 0.02 * speed, f"RMSE {rmse:.4g} vs mean speed {speed:.4g}"
    assert fit.ds.stable and np.all(fit.ds.stability_margins <= -1e-3 * (1 - 1e-9))
    ro = learn.evaluate_rollouts(fit.ds, pos, start_index=0)
    assert np.all(ro["converged"]), ro["final_distance"]


def lasa(lasa_dir, name="Sshape"):
    shape = learn.load_lasa_shape(name, lasa_dir)
    p = learn.subsample(shape.positions([0, 1, 2, 3]), 2, keep_last=False)
    v = learn.subsample(shape.velocities([0, 1, 2, 3]), 2, keep_last=False)
    return shape, p, v


@pytest.mark.parametrize("name", ["Angle", "GShape", "Snake", "WShape"])
def test_lasa_fits_are_certified_and_converge(lasa_dir, name):
    shape, p, v = lasa(lasa_dir, name)
    for lyapunov in ("estimate", "identity"):
        fit = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=0, lyapunov=lyapunov)
        P = fit.P
        for A in fit.ds.A:
            assert np.linalg.eigvalsh(A.T @ P + P @ A).max() < -1e-3 * (1 - 1e-9)
        ro = learn.evaluate_rollouts(fit.ds, p)
        assert np.all(ro["converged"]), (lyapunov, ro["final_distance"])
        # dV/dt = 2 (x - x*)' P f(x) < 0 along every rollout and on the data (Proposition 2).
        for r in ro["rollouts"] + p:
            e = r - fit.attractor
            e = e[np.linalg.norm(e, axis=1) > 1e-9]
            vdot = 2 * np.einsum("ni,ij,nj->n", e, P, fit.ds.velocity(e + fit.attractor))
            assert np.all(vdot < 0)


def test_same_seed_same_model_other_seed_runs(lasa_dir):
    shape, p, v = lasa(lasa_dir)
    a = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=3)
    b = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=3)
    assert a.K == b.K
    for la, lb in zip(a.labels, b.labels):
        np.testing.assert_array_equal(la, lb)
    np.testing.assert_array_equal(a.ds.A, b.ds.A)
    c = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=4)
    assert c.ds.stable and c.K >= 2


def test_a_step_matches_a_cvxpy_sdp_within_one_percent(lasa_dir):
    cp = pytest.importorskip("cvxpy", reason="cvxpy is a test dependency: install .[test]")
    shape, p, v = lasa(lasa_dir, "NShape")
    fit = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=0)  # estimated P
    X, V = np.vstack(fit.positions), np.vstack(fit.velocities)
    gamma = fit.ds.posteriors(X)
    K, M = gamma.shape[1], X.shape[1]
    A = [cp.Variable((M, M)) for _ in range(K)]
    E = X - fit.attractor
    pred = sum(cp.multiply(gamma[:, [k]], E @ A[k].T) for k in range(K))
    cons = [A[k].T @ fit.P + fit.P @ A[k] << -1e-3 * np.eye(M) for k in range(K)]
    problem = cp.Problem(cp.Minimize(cp.sum_squares(V - pred) / len(X)), cons)
    problem.solve(solver="CLARABEL")
    assert problem.status == "optimal"
    ours = core_learn.lpv_velocity_objective(X, V, np.ascontiguousarray(gamma), fit.attractor, fit.ds.A)
    assert ours == pytest.approx(fit.objective, rel=1e-9)
    assert abs(ours - problem.value) <= 0.01 * problem.value, (ours, problem.value)


def test_velocities_estimated_when_not_given(lasa_dir):
    shape, _, _ = lasa(lasa_dir)
    pos = shape.positions([0, 1, 2])
    fit = learn.fit_lpvds(pos, dt=shape.dt, subsample=2, seed=0, trim=False)  # rows as the true velocities
    assert fit.ds.stable
    vel = learn.subsample(shape.velocities([0, 1, 2]), 2)
    pred = [fit.ds.velocity(p) for p in fit.positions]
    speed = np.mean(np.linalg.norm(np.vstack(vel), axis=1))
    assert learn.velocity_rmse(pred, vel) < 0.25 * speed


def test_degenerate_input_gives_a_sane_model_or_a_clear_error():
    t = np.linspace(0, 1, 200)[:, None]
    line = np.hstack([1 - t, 2 * (1 - t)])  # one straight demonstration ending at 0
    fit = learn.fit_lpvds(line, dt=0.01, seed=0)
    assert fit.ds.stable and np.all(np.isfinite(fit.ds.A))
    assert np.linalg.norm(fit.ds.rollout(line[0], 0.01, 5000, 1e-3)[-1]) < 1e-3
    # repeated points (the demo pauses) are fine
    paused = np.vstack([line[:50], np.repeat(line[50:51], 30, axis=0), line[50:]])
    assert learn.fit_lpvds(paused, dt=0.01, seed=0).ds.stable
    # demos ending away from the attractor: shifted (default) or fitted as they are
    a = line + [0.3, -0.2]
    b = np.hstack([1 - t, -(1 - t)]) + [0.1, 0.1]
    with pytest.warns(learn.DemonstrationWarning, match=r"demo 0 by 0\.3606, demo 1 by 0\.1414"):
        shifted = learn.fit_lpvds([a, b], np.zeros(2), dt=0.01, seed=0)
    for align in (True, False):
        fit = shifted if align else learn.fit_lpvds([a, b], np.zeros(2), dt=0.01, seed=0, align_ends=False)
        assert fit.ds.stable
        np.testing.assert_array_equal(fit.attractor, [0.0, 0.0])
        for p in fit.positions:
            assert np.linalg.norm(fit.ds.rollout(p[0], 0.01, 5000, 1e-3)[-1]) < 1e-3
    bad = line.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match="demo 0"):
        learn.fit_lpvds(bad, dt=0.01)
    with pytest.raises(ValueError, match="dt"):
        learn.fit_lpvds(line)
    with pytest.raises(ValueError, match="zero"):
        learn.fit_lpvds(line, velocities=np.zeros_like(line))
    with pytest.raises(ValueError, match="attractor"):
        learn.fit_lpvds(line, [0.0, 0.0, 0.0], dt=0.01)
    with pytest.raises(ValueError, match="lyapunov"):
        learn.fit_lpvds(line, dt=0.01, lyapunov="cholesky")


def test_learned_model_saves_loads_and_exports(lasa_dir, tmp_path):
    shape, p, v = lasa(lasa_dir, "Angle")
    fit = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=0, name="Angle")
    fit.ds.save(tmp_path / "angle.yml")
    back = LpvDS.load(tmp_path / "angle.yml")
    X = np.vstack(p)
    np.testing.assert_allclose(back.velocity(X), fit.ds.velocity(X), rtol=0, atol=1e-12)
    fit.ds.export_text_folder(tmp_path / "angle_text")
    text = LpvDS.from_text_folder(tmp_path / "angle_text", check_stability=False)
    assert text.K == fit.K
    # text files carry 6 decimals: agreement to that precision relative to the speed
    assert np.max(np.abs(text.velocity(X) - fit.ds.velocity(X))) < 1e-3 * np.max(np.abs(fit.ds.velocity(X)))


def test_plot_draws_clusters_and_streamlines(lasa_dir):
    matplotlib = pytest.importorskip("matplotlib", reason="matplotlib is a test dependency: install .[test]")
    matplotlib.use("Agg")
    shape, p, v = lasa(lasa_dir, "Angle")
    fit = learn.fit_lpvds(p, shape.attractor, velocities=v, seed=0)
    ax = learn.plot_lpvds(fit)
    assert len(ax.patches) >= fit.K  # one ellipse per Gaussian (+ streamline arrows)
    assert len(ax.lines) == len(p) + 1  # rollouts + attractor
    with pytest.raises(ValueError, match="dims"):
        learn.plot_lpvds(fit, dims=(0, 0))


@pytest.mark.parametrize("seed,message", [(-1, r"seed must be in \[0, \d+\], got -1"),
                                          (1.5, r"seed must be an integer, got 1.5 \(float\)"),
                                          (True, r"seed must be an integer, got True \(bool\)")])
def test_seed_conversion_names_the_argument(seed, message):
    X = np.random.default_rng(0).normal(size=(40, 2))
    with pytest.raises(ValueError, match=message):
        core_learn.fit_pc_gmm(X, -X, seed=seed, sweeps=2)
    r = core_learn.fit_pc_gmm(X, -X, seed=np.int64(3), sweeps=2)  # NumPy integers are integers
    assert r["K"] >= 1


def test_misspelt_clustering_option_is_named_with_a_hint():
    pos, vel = demos_of(known_lpvds(2), [[4.0, 3.0], [3.0, -3.0]])
    with pytest.raises(ValueError, match=r"unknown clustering option\(s\) 'sweps' \(did you mean 'sweeps'\?\)"):
        learn.fit_lpvds(pos, np.zeros(2), velocities=vel, clustering={"sweps": 3})


def test_dt_is_kept_on_the_model_and_in_its_file(tmp_path):
    t = np.linspace(0, 1, 200)[:, None]
    line = np.hstack([1 - t, 2 * (1 - t)])
    fit = learn.fit_lpvds(line, dt=0.01, seed=0, subsample=2)
    assert fit.ds.dt == pytest.approx(0.02)  # the sample time of the training points
    fit.ds.save(tmp_path / "line.yml")
    assert LpvDS.load(tmp_path / "line.yml").dt == pytest.approx(0.02)
    assert learn.fit_lpvds(line, velocities=np.gradient(line, 0.01, axis=0), seed=0).ds.dt == 0  # unknown
    copy = learn.with_model_fields(fit.ds, dt=0.5)
    np.testing.assert_array_equal(copy.A, fit.ds.A)
    np.testing.assert_array_equal(copy.P, fit.ds.P)
    assert copy.dt == 0.5 and copy.name == fit.ds.name


def test_e_dot_is_reported_on_all_and_on_moving_samples():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 300)[:, None]
    line = np.hstack([1 - t, 2 * (1 - t)])
    rest = np.repeat(line[-1:], 300, axis=0) + rng.normal(scale=1e-4, size=(300, 2))
    demo = np.vstack([line, rest])
    vel = np.gradient(demo, 0.01, axis=0)
    fit = learn.fit_lpvds(demo, np.zeros(2), velocities=vel, seed=0, trim=False, align_ends=False)
    errors = learn.velocity_errors(fit.ds, fit.positions, fit.velocities)
    assert fit.e_dot["all"] == pytest.approx(errors["e_dot"])
    assert fit.e_dot["moving"] == pytest.approx(errors["e_dot_moving"])
    # the noisy rest's directions are random: they dominate e_dot on all samples
    assert fit.e_dot["moving"] < 0.05 < fit.e_dot["all"]
    assert 0.4 < errors["moving_fraction"] < 0.6


def test_the_merge_pass_takes_k_down_on_dense_demos():
    true = known_lpvds(2)
    pos, vel = demos_of(true, [[6, 4], [5, -3], [-3, 5]])
    plain = learn.fit_lpvds(pos, np.zeros(2), velocities=vel, seed=0)
    merged = learn.fit_lpvds(pos, np.zeros(2), velocities=vel, seed=0, merge=True)
    assert merged.K <= plain.K // 2, (plain.K, merged.K)
    assert merged.ds.stable and len(np.unique(np.concatenate(merged.labels))) == merged.K
    with pytest.raises(ValueError, match="merge must be True, False or a tolerance > 0, got -1"):
        learn.fit_lpvds(pos, np.zeros(2), velocities=vel, merge=-1)
