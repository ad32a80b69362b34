"""LpvDS (eq. 19-20) from Python: API and shapes, a NumPy/SciPy reference of eq. 19 to 1e-12, batch
against single-point calls, convergence and the Lyapunov function, the example models (read from
the shared data folder, never copied into the repository), file round trips and the error cases."""
from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import dshumanoid as dsh
from dshumanoid._core.ds import LpvDS

MODELS = ("coManip-DS-0", "iCub-Narrow-Passage", "iCub-Object-Conveyor", "nav-target1-left", "nav-target1-right")
YAML_MODELS = ("nav-target1-left", "nav-target1-right")


@pytest.fixture(scope="module")
def models_dir() -> Path:
    env = os.environ.get("DSH_SHARED_DATA")
    base = Path(env) if env else Path(__file__).resolve().parents[3] / ".." / "shared" / "data"
    folder = base / "icub-assistant-models"
    if not folder.is_dir():
        pytest.fail(f"example LPV-DS models not found at {folder}: set DSH_SHARED_DATA to the folder that holds "
                    "icub-assistant-models (default: ../shared/data beside the repository)")
    return folder


def random_stable(M: int, K: int, rng: np.random.Generator, general_P: bool = False) -> dict:
    """Stable for P by construction: A_k = P^-1 (-(S S' + 0.3 I) + W), W skew, so A_k'P + P A_k < 0."""
    attractor = rng.normal(size=M)
    if general_P:
        C = rng.normal(size=(M, M))
        P = C @ C.T / M + 0.5 * np.eye(M)
    else:
        P = np.eye(M)
    A, sigma = [], []
    for _ in range(K):
        S = 0.7 * rng.normal(size=(M, M))
        R = rng.normal(size=(M, M))
        A.append(np.linalg.solve(P, -(S @ S.T + 0.3 * np.eye(M)) + 0.5 * (R - R.T)))
        C = rng.normal(size=(M, M))
        sigma.append(0.3 * C @ C.T + 0.05 * np.eye(M))
    priors = rng.uniform(0.2, 1.0, size=K)
    return {"priors": priors / priors.sum(), "mu": attractor + rng.uniform(-2, 2, size=(K, M)),
            "sigma": np.array(sigma), "A": np.array(A), "attractor": attractor, "P": P}


def reference(params: dict, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 19 as written, with scipy.stats.multivariate_normal: (gamma (K,), x_dot (M,))."""
    w = np.array([p * multivariate_normal(mean=m, cov=s).pdf(x)
                  for p, m, s in zip(params["priors"], params["mu"], params["sigma"])])
    gamma = w / w.sum()
    b = -np.einsum("kij,j->ki", params["A"], params["attractor"])
    f = sum(g * (A @ x + bk) for g, A, bk in zip(gamma, params["A"], b))
    return gamma, f


# ---------------------------------------------------------------- API

def test_constructor_properties_and_shapes(rng):
    p = random_stable(3, 4, rng)
    ds = LpvDS(p["priors"], p["mu"], p["sigma"], p["A"], p["attractor"], name="demo")
    assert (ds.M, ds.K, ds.name) == (3, 4, "demo")
    np.testing.assert_array_equal(ds.priors, p["priors"])
    assert ds.mu.shape == (4, 3)  # one row per component
    np.testing.assert_array_equal(ds.mu, p["mu"])
    np.testing.assert_array_equal(ds.sigma, p["sigma"])
    np.testing.assert_array_equal(ds.A, p["A"])
    np.testing.assert_array_equal(ds.attractor, p["attractor"])
    np.testing.assert_allclose(ds.b, -np.einsum("kij,j->ki", p["A"], p["attractor"]), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(ds.P, np.eye(3))  # default
    assert ds.stability_margins.shape == (4,) and ds.stable
    margins = [np.linalg.eigvalsh(A.T + A).max() for A in p["A"]]
    np.testing.assert_allclose(ds.stability_margins, margins, rtol=1e-12, atol=1e-14)
    assert ds.starts.shape == (0, 3) and ds.prior_scale == 1.0 and ds.dt == 0.0
    assert "demo" in repr(ds) and "M=3" in repr(ds)
    assert dsh.ds.LpvDS is LpvDS  # re-exported by the public front
    # Keyword construction, lists, a general P, starts.
    q = random_stable(2, 3, rng, general_P=True)
    ds2 = LpvDS(priors=q["priors"].tolist(), mu=q["mu"].tolist(), sigma=q["sigma"], A=q["A"],
                attractor=q["attractor"], P=q["P"], starts=[[0.0, 1.0], [2.0, 3.0]])
    np.testing.assert_array_equal(ds2.P, q["P"])
    np.testing.assert_array_equal(ds2.starts, [[0.0, 1.0], [2.0, 3.0]])


@pytest.mark.parametrize("M", [1, 2, 3, 5])
def test_against_scipy_reference(rng, M):
    p = random_stable(M, 4, rng, general_P=M == 2)
    ds = LpvDS(**p)
    for trial in range(60):
        k = trial % 4
        x = p["mu"][k] + np.linalg.cholesky(p["sigma"][k]) @ rng.normal(size=M)
        gamma, f = reference(p, x)
        np.testing.assert_allclose(ds.posteriors(x), gamma, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ds.velocity(x), f, rtol=0, atol=1e-12 * max(1.0, np.abs(f).max()))
        e = x - p["attractor"]
        assert ds.lyapunov(x) == pytest.approx(e @ p["P"] @ e, rel=1e-13)
        assert ds.lyapunov_derivative(x) == pytest.approx(2 * e @ p["P"] @ f, rel=1e-10, abs=1e-13)


def test_batch_equals_single_point_calls(rng):
    for M in (1, 2, 3, 4):
        ds = LpvDS(**random_stable(M, 5, rng, general_P=True))
        X = 3.0 * rng.normal(size=(300, M))
        F, G, V, D = ds.velocity(X), ds.posteriors(X), ds.lyapunov(X), ds.lyapunov_derivative(X)
        assert F.shape == (300, M) and G.shape == (300, 5) and V.shape == (300,) and D.shape == (300,)
        for n, x in enumerate(X):
            np.testing.assert_array_equal(F[n], ds.velocity(x))
            np.testing.assert_array_equal(G[n], ds.posteriors(x))
            assert V[n] == ds.lyapunov(x) and D[n] == ds.lyapunov_derivative(x)
        # Non-contiguous and integer input is converted.
        np.testing.assert_array_equal(ds.velocity(np.asfortranarray(X)), F)
        np.testing.assert_array_equal(ds.velocity(X[::2]), F[::2])
        assert ds.velocity(np.zeros((0, M))).shape == (0, M)
        np.testing.assert_array_equal(ds.velocity(np.ones(M, dtype=int)), ds.velocity(np.ones(M)))


def test_finite_far_from_the_data(rng):
    p = random_stable(2, 6, rng)
    ds = LpvDS(**p)
    dirs = rng.normal(size=(200, 2))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for distance in (1e3, 1e6):
        X = p["attractor"] + (distance + 10.0) * dirs
        assert np.linalg.norm(X[:, None, :] - p["mu"][None], axis=2).min() >= distance
        G = ds.posteriors(X)
        assert np.all(np.isfinite(G)) and np.all(G >= 0)
        np.testing.assert_allclose(G.sum(axis=1), 1.0, rtol=0, atol=1e-14)
        assert np.all(np.isfinite(ds.velocity(X)))
    with np.errstate(all="ignore"):  # the direct (non-log) evaluation gives 0/0 there
        assert not np.all(np.isfinite(reference(p, X[0])[0]))


def test_velocity_zero_at_attractor(rng, models_dir):
    ds = LpvDS(**random_stable(3, 3, rng, general_P=True))
    np.testing.assert_array_equal(ds.velocity(ds.attractor), np.zeros(3))
    assert ds.lyapunov(ds.attractor) == 0.0
    for name in MODELS:
        m = LpvDS.from_text_folder(models_dir / name, check_stability=False)
        np.testing.assert_array_equal(m.velocity(m.attractor), np.zeros(m.M))


@pytest.mark.parametrize("general_P", [False, True])
def test_rollouts_converge_and_lyapunov_decreases(rng, general_P):
    p = random_stable(2, 4, rng, general_P=general_P)
    ds = LpvDS(**p)
    # Euler step for which V decreases at every step (see test_lpv_ds.cpp for the bound).
    q_min = -0.5 * ds.stability_margins.max()
    a_max = max(np.linalg.norm(A, 2) for A in p["A"])
    p_max = np.linalg.eigvalsh(p["P"]).max()
    dt = min(0.05, q_min / (p_max * a_max**2))
    for _ in range(100):
        x0 = p["attractor"] + rng.uniform(-4, 4, size=2)
        path = ds.rollout(x0, dt=dt, max_steps=200_000, tolerance=1e-3)
        assert path.shape[1] == 2
        np.testing.assert_array_equal(path[0], x0)
        assert np.linalg.norm(path[-1] - ds.attractor) < 1e-3
        assert np.linalg.norm(path[-2] - ds.attractor) >= 1e-3 if len(path) > 1 else True
        V = ds.lyapunov(path)
        assert np.all(np.diff(V) <= 1e-12 * V[:-1])
        # One explicit Euler step, as documented.
        np.testing.assert_allclose(path[1], x0 + dt * ds.velocity(x0), rtol=0, atol=1e-15)
    X = p["attractor"] + rng.normal(size=(500, 2)) * 10.0 ** rng.uniform(-3, 3, size=(500, 1))
    assert np.all(ds.lyapunov_derivative(X) < 0)
    assert ds.rollout(np.full(2, 50.0), dt=0.01, max_steps=5).shape == (6, 2)  # max_steps reached


def test_stability_refusal_names_component_and_eigenvalue(rng):
    p = random_stable(2, 3, rng)
    p["A"][2] = np.array([[0.25, 0.0], [0.0, -1.0]])  # A' + A = diag(0.5, -2)
    with pytest.raises(ValueError, match=r"component 2 .*largest eigenvalue 0\.5.*check_stability = false"):
        LpvDS(**p)
    ds = LpvDS(**p, check_stability=False)
    assert not ds.stable and "NOT certified" in repr(ds)
    assert ds.stability_margins[2] == pytest.approx(0.5, abs=1e-14)
    assert np.all(ds.stability_margins[:2] < 0)


# ---------------------------------------------------------------- example models

def test_example_models_load(models_dir):
    expected = {"coManip-DS-0": (6, 2, 0.500001, False), "iCub-Narrow-Passage": (6, 2, 0.5, True),
                "iCub-Object-Conveyor": (5, 2, 0.50028, True), "nav-target1-left": (5, 2, 0.333827, False),
                "nav-target1-right": (3, 2, 0.200366, True)}
    for name, (K, M, prior_sum, stable) in expected.items():
        folder = models_dir / name
        ds = LpvDS.from_text_folder(folder, check_stability=False)
        assert (ds.K, ds.M, ds.name, ds.stable) == (K, M, name, stable)
        assert ds.prior_scale == pytest.approx(prior_sum, abs=1e-12)
        assert ds.priors.sum() == pytest.approx(1.0, abs=1e-15)
        raw = np.loadtxt(folder / "Priors")
        np.testing.assert_allclose(ds.priors * ds.prior_scale, raw, rtol=0, atol=1e-16)
        np.testing.assert_array_equal(ds.mu, np.loadtxt(folder / "Mu").T)
        np.testing.assert_array_equal(ds.A, np.loadtxt(folder / "A_k").reshape(K, M, M))
        if stable:
            LpvDS.from_text_folder(str(folder))
            LpvDS.load(folder)
    with pytest.raises(ValueError, match=r"coManip-DS-0.*component 3 .*largest eigenvalue 0\.0749221"):
        LpvDS.from_text_folder(models_dir / "coManip-DS-0")
    with pytest.raises(ValueError, match=r"nav-target1-left.*component 0 .*0\.0024305.*component 3 \(0\.0396462\)"):
        LpvDS.load(models_dir / "nav-target1-left")


def test_ds_opt_yaml_agrees_with_text(models_dir):
    for name in YAML_MODELS:
        text = LpvDS.from_text_folder(models_dir / name, check_stability=False)
        yml = LpvDS.from_ds_opt_yaml(models_dir / f"{name}.yml", check_stability=False)
        # The text files print 6 decimals: 1e-12 agreement is impossible, 5.1e-7 absolute on every
        # parameter, the priors with the normalisation undone.
        tol = dict(rtol=0, atol=5.1e-7)
        np.testing.assert_allclose(yml.priors * yml.prior_scale, text.priors * text.prior_scale, **tol)
        for field in ("mu", "sigma", "A", "attractor"):
            np.testing.assert_allclose(getattr(yml, field), getattr(text, field), **tol, err_msg=field)
        assert yml.name == name and yml.starts.shape == (3, 2) and yml.dt == pytest.approx(0.010438519507774493)
        via_load = LpvDS.load(models_dir / f"{name}.yml", check_stability=False)
        np.testing.assert_array_equal(via_load.A, yml.A)


def test_demo_starts_converge(models_dir):
    for name in YAML_MODELS:
        ds = LpvDS.from_ds_opt_yaml(models_dir / f"{name}.yml", check_stability=False)
        dt = ds.dt if ds.dt > 0 else 0.01
        for x0 in ds.starts:
            path = ds.rollout(x0, dt=dt, max_steps=200_000, tolerance=1e-3)
            assert np.linalg.norm(path[-1] - ds.attractor) < 1e-3, f"{name} from {x0}: {len(path)} steps"


def test_save_load_round_trip_is_exact(models_dir, tmp_path, rng):
    models = [LpvDS.from_text_folder(models_dir / n, check_stability=False) for n in MODELS]
    models.append(LpvDS.from_ds_opt_yaml(models_dir / "nav-target1-left.yml", check_stability=False))
    models.append(LpvDS(**random_stable(3, 4, rng, general_P=True), name="r: 'q' \"dq\"",
                        starts=rng.normal(size=(4, 3))))
    for i, ds in enumerate(models):
        path = tmp_path / f"m{i}.yaml"
        ds.save(path)
        back = LpvDS.load(path, check_stability=False)
        for field in ("priors", "mu", "sigma", "A", "attractor", "P", "starts", "stability_margins", "b"):
            np.testing.assert_array_equal(getattr(back, field), getattr(ds, field), err_msg=field)
        assert (back.name, back.prior_scale, back.dt) == (ds.name, ds.prior_scale, ds.dt)
        X = rng.normal(size=(50, ds.M)) + ds.attractor
        np.testing.assert_array_equal(back.velocity(X), ds.velocity(X))


def test_export_text_folder(models_dir, tmp_path, rng):
    for name in MODELS:
        ds = LpvDS.from_text_folder(models_dir / name, check_stability=False)
        out = tmp_path / name
        ds.export_text_folder(out)
        assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in (models_dir / name).iterdir())
        for f in ("Mu", "Sigma", "A_k", "attractor", "dimensions"):
            np.testing.assert_array_equal(np.loadtxt(out / f), np.loadtxt(models_dir / name / f), err_msg=f)
        np.testing.assert_allclose(np.loadtxt(out / "Priors"), np.loadtxt(models_dir / name / "Priors"),
                                   rtol=0, atol=1e-16)
        back = LpvDS.from_text_folder(out, check_stability=False)
        np.testing.assert_allclose(back.priors, ds.priors, rtol=0, atol=4e-16)
        np.testing.assert_array_equal(back.A, ds.A)
    ds = LpvDS(**random_stable(2, 2, rng, general_P=True))
    ds.export_text_folder(tmp_path / "withP")
    np.testing.assert_allclose(LpvDS.load(tmp_path / "withP").P, ds.P, rtol=0, atol=1e-15)


# ---------------------------------------------------------------- errors

def test_bad_state_input(rng):
    ds = LpvDS(**random_stable(2, 3, rng))
    with pytest.raises(ValueError, match=r"velocity: x\[1\] is nan"):
        ds.velocity([0.0, np.nan])
    with pytest.raises(ValueError, match=r"X\(3, 0\) \(row 3\) is inf"):
        X = np.zeros((5, 2))
        X[3, 0] = np.inf
        ds.velocity(X)
    with pytest.raises(ValueError, match=r"x has 3 entries, expected M = 2"):
        ds.velocity(np.zeros(3))
    with pytest.raises(ValueError, match=r"X has 3 columns, expected M = 2"):
        ds.posteriors(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"shape \(M,\) or \(N, M\) with M = 2, got \(2, 2, 2\)"):
        ds.velocity(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match=r"lyapunov.*x\[0\] is nan"):
        ds.lyapunov([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"shape \(M,\) or \(N, M\) with M = 2, got \(4, 3\)"):
        ds.lyapunov(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"integrate: x\[0\] is nan"):
        ds.rollout([np.nan, 1.0])
    with pytest.raises(ValueError, match=r"dt is -0\.1, expected > 0"):
        ds.rollout([1.0, 1.0], dt=-0.1)
    with pytest.raises(ValueError, match=r"x0 must have shape \(M,\)"):
        ds.rollout(np.zeros((1, 2)))


def test_bad_parameters(rng):
    p = random_stable(2, 3, rng)
    with pytest.raises(ValueError, match=r"mu must have shape \(K, M\) = \(3, 2\) \(one row per component\), got \(2, 3\)"):
        LpvDS(**{**p, "mu": p["mu"].T})
    with pytest.raises(ValueError, match=r"sigma must have shape \(K, M, M\) = \(3, 2, 2\), got \(2, 2, 2\)"):
        LpvDS(**{**p, "sigma": p["sigma"][:2]})
    bad_sigma = p["sigma"].copy()
    bad_sigma[1] = [[1.0, 2.0], [2.0, 1.0]]
    with pytest.raises(ValueError, match=r"sigma\[1\] \(component 1\) is not symmetric positive definite "
                                         r"\(smallest eigenvalue -1\)"):
        LpvDS(**{**p, "sigma": bad_sigma})
    with pytest.raises(ValueError, match=r"priors sum to 0\.33, expected 1"):
        LpvDS(**{**p, "priors": [0.11, 0.11, 0.11]})  # as the original files store them
    with pytest.raises(ValueError, match=r"A\[0\]\(1, 1\) is nan"):
        A = p["A"].copy()
        A[0, 1, 1] = np.nan
        LpvDS(**{**p, "A": A})
    with pytest.raises(ValueError, match=r"P \(Lyapunov matrix\) is not symmetric positive definite"):
        LpvDS(**{**p, "P": -np.eye(2)})
    with pytest.raises(ValueError, match=r"P must have shape \(M, M\) = \(2, 2\), got \(3, 3\)"):
        LpvDS(**{**p, "P": np.eye(3)})
    with pytest.raises(TypeError):
        LpvDS(p["priors"], p["mu"], p["sigma"], p["A"], p["attractor"], None, "", False)  # keyword only


def _copy_model(models_dir: Path, name: str, to: Path) -> Path:
    to.mkdir(parents=True)
    for f in (models_dir / name).iterdir():
        shutil.copyfile(f, to / f.name)  # contents only: the shared files are read-only
    return to


def test_broken_model_files(models_dir, tmp_path):
    name = "nav-target1-right"
    d = _copy_model(models_dir, name, tmp_path / "missing")
    (d / "Sigma").unlink()
    with pytest.raises(ValueError, match=r"missing.*missing file 'Sigma' \(expected K\*M = 6 rows of M = 2 numbers"):
        LpvDS.from_text_folder(d)
    d = _copy_model(models_dir, name, tmp_path / "malformed")
    (d / "attractor").write_text("3.28\n0.1o5\n")
    with pytest.raises(ValueError, match=r"file 'attractor' line 2, entry 1: malformed number '0\.1o5'"):
        LpvDS.load(d)
    d = _copy_model(models_dir, name, tmp_path / "count")
    (d / "Mu").write_text("1 2 3\n4 5\n")
    with pytest.raises(ValueError, match=r"file 'Mu' line 2 has 2 numbers, expected 3"):
        LpvDS.from_text_folder(d)
    d = _copy_model(models_dir, name, tmp_path / "spd")
    (d / "Sigma").write_text("1 0\n0 1\n1 0\n0 1\n1 2\n2 1\n")
    with pytest.raises(ValueError, match=re.escape(str(d)) + r".*sigma\[2\].*smallest eigenvalue -1"):
        LpvDS.from_text_folder(d, check_stability=False)
    text = (models_dir / f"{name}.yml").read_text()
    bad = tmp_path / "bad.yml"
    bad.write_text(text.replace("attractor: [3.281964072810777, ", "attractor: ["))
    with pytest.raises(ValueError, match=r"bad\.yml.*field 'attractor'.*holds 1 numbers, expected M = 2 numbers"):
        LpvDS.from_ds_opt_yaml(bad)
    bad.write_text(text.replace("Sigma:", "Sigmas:"))
    with pytest.raises(ValueError, match=r"missing field 'Sigma'"):
        LpvDS.load(bad)
    bad.write_text(text + "K: 3\n")  # a repeated key: an error, not first-wins
    with pytest.raises(ValueError, match=r"bad\.yml.*key 'K' appears twice \(lines \d+ and \d+\)"):
        LpvDS.load(bad)
    with pytest.raises(ValueError, match=r"no such file or folder"):
        LpvDS.load(tmp_path / "nothing.yml")
    (tmp_path / "model.txt").write_text("x")
    with pytest.raises(ValueError, match=r"expected a text folder \(lpvDS-lib\) or a \.yml/\.yaml file"):
        LpvDS.load(tmp_path / "model.txt")


# ---------------------------------------------------------------- benchmark

def test_bench_ds_runs_and_agrees():
    from dshumanoid.bench import ds as bench_ds

    r = bench_ds.run(samples=20, repeats=2, batch_size=2000, batch_runs=2)
    assert r["agree"]
    for M in (2, 3):
        for key in (f"ours_batch_M{M}", f"numpy_batch_M{M}", f"ours_single_M{M}", f"numpy_single_M{M}"):
            assert 0 < r[key]["median_us"] <= r[key]["p95_us"]
        assert r[f"ratio_batch_M{M}"] > 0 and r[f"max_rel_diff_M{M}"] <= 1e-10
    assert "grasp_step" not in r or r["grasp_step"]
    assert "M = 3" in bench_ds.format_table(r)
    # The NumPy reference itself against SciPy on one model.
    p = bench_ds.random_stable_model(2, 8, np.random.default_rng(1))
    ref = bench_ds.NumpyLpvDS(**p)
    x = p["mu"][3] + 0.1
    np.testing.assert_allclose(ref.velocity(x[None])[0], reference(p, x)[1], rtol=0, atol=1e-12)
