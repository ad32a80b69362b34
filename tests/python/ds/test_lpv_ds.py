"""LpvDS (eq. 19-20) from Python: API and shapes, a NumPy/SciPy reference of eq. 19 to 1e-12, batch
against single-point calls, convergence and the Lyapunov function, the lpvDS-lib and ds-opt file
formats on files the tests write from models with known parameters, the original example models'
own values (read from the shared data folder, never copied into the repository; skipped without it,
failed with CI=true), file round trips and the error cases."""
from __future__ import annotations

import re
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import dshumanoid as dsh
from dshumanoid._core.ds import LpvDS
from shared_data import require_shared_data

MODELS = ("coManip-DS-0", "iCub-Narrow-Passage", "iCub-Object-Conveyor", "nav-target1-left", "nav-target1-right")
YAML_MODELS = ("nav-target1-left", "nav-target1-right")


@pytest.fixture(scope="module")
def models_dir() -> Path:
    """The original example models: skips the test without them, fails it with CI=true (CI has them)."""
    return require_shared_data("icub-assistant-models")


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


MODEL_KEYS = ("priors", "mu", "sigma", "A", "attractor", "P")  # the LpvDS constructor's parameters


def known_model(M: int, K: int, rng: np.random.Generator, name: str) -> dict:
    """Stable for P = I, numbers on the text files' 6-decimal grid (a text folder holds them exactly),
    unnormalised priors summing to prior_scale, demo starts and dt as ds-opt exports them."""
    p = random_stable(M, K, rng)
    raw = np.round(0.37 * p["priors"], 6)
    p.update(name=name, priors=raw / raw.sum(), prior_scale=raw.sum(), mu=np.round(p["mu"], 6),
             sigma=np.round(0.5 * (p["sigma"] + p["sigma"].transpose(0, 2, 1)), 6), A=np.round(p["A"], 6),
             attractor=np.round(p["attractor"], 6), dt=1.0 / 96.0)
    p["starts"] = p["attractor"] + rng.uniform(-3, 3, size=(3, M))
    return p


def write_text_folder_6_decimals(p: dict, folder: Path) -> None:
    """lpvDS-lib text folder printed as the shared files are ("%.6f", one space between the numbers of
    a row): dimensions (K, M), Priors (times prior_scale), Mu (M rows of K), Sigma and A_k (K stacked
    M x M blocks, rows of the block = rows of the matrix), attractor."""
    folder.mkdir(parents=True, exist_ok=True)
    K, M = p["mu"].shape

    def rows(file: str, m) -> None:
        (folder / file).write_text("".join(" ".join(f"{v:.6f}" for v in row) + "\n" for row in np.asarray(m)))

    rows("dimensions", [[K], [M]])
    rows("Priors", [p["priors"] * p["prior_scale"]])
    rows("Mu", p["mu"].T)
    rows("Sigma", p["sigma"].reshape(K * M, M))
    rows("A_k", p["A"].reshape(K * M, M))
    rows("attractor", p["attractor"][:, None])


def java_double(x: float) -> str:
    """Java's Double.toString, which ds-opt's YAML export prints: the shortest digits that read back to
    the same double, plain for 1e-3 <= |x| < 1e7 with at least one decimal ("5.0"), else "d.dddE-5"."""
    x = float(x)
    if x == 0.0:
        return "-0.0" if np.signbit(x) else "0.0"
    d = Decimal(repr(abs(x))).normalize()
    digits, exponent = "".join(map(str, d.as_tuple().digits)), d.adjusted()
    if 1e-3 <= abs(x) < 1e7:
        if exponent < 0:
            out = "0." + "0" * (-exponent - 1) + digits
        else:
            digits = digits.ljust(exponent + 2, "0")
            out = digits[:exponent + 1] + "." + digits[exponent + 1:]
    else:
        out = digits[0] + "." + (digits[1:] or "0") + f"E{exponent}"
    return ("-" if x < 0 else "") + out


def write_ds_opt_yaml(p: dict, path: Path) -> None:
    """ds-opt's YAML export as in the shared .yml files: name, K and M as floats, then flat flow lists
    Priors (times prior_scale), Mu (K means of M), Sigma and A (K blocks, each COLUMN-major), attractor,
    x0_all (the starts as [x1 y1 x2 y2 ...]) and dt; a list breaks after the comma that passes column 80."""
    K, M = p["mu"].shape
    lines = [f"name: {p['name']}", f"K: {java_double(K)}", f"M: {java_double(M)}"]

    def flow(key: str, values) -> None:
        items = [java_double(v) for v in np.ravel(values)]
        line, column = f"{key}: [", len(key) + 3
        for i, item in enumerate(items):
            item += "," if i + 1 < len(items) else "]"
            line, column = line + item, column + len(item)
            if i + 1 < len(items):
                line, column = (line + "\n  ", 2) if column > 80 else (line + " ", column + 1)
        lines.append(line)

    flow("Priors", p["priors"] * p["prior_scale"])
    flow("Mu", p["mu"])  # row k = mu_k: [mu_1 mu_2 ...]
    flow("Sigma", p["sigma"].transpose(0, 2, 1))  # each block column-major
    flow("A", p["A"].transpose(0, 2, 1))
    flow("attractor", p["attractor"])
    if len(p.get("starts", [])):
        flow("x0_all", p["starts"])
    if p.get("dt", 0.0) > 0:
        lines.append(f"dt: {java_double(p['dt'])}")
    path.write_text("\n".join(lines) + "\n")


def expect_known_parameters(known: dict, ds: LpvDS) -> None:
    """The loaded model holds the known parameters: exactly, except the priors (normalised on load)."""
    assert (ds.K, ds.M) == known["mu"].shape
    for field in ("mu", "sigma", "A", "attractor"):
        np.testing.assert_array_equal(getattr(ds, field), known[field], err_msg=field)
    assert ds.prior_scale == pytest.approx(known["prior_scale"], abs=1e-15)
    np.testing.assert_allclose(ds.priors, known["priors"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(ds.priors * ds.prior_scale, known["priors"] * known["prior_scale"],
                               rtol=0, atol=1e-15)
    np.testing.assert_array_equal(ds.P, np.eye(ds.M))


# (M, K) with M != K, so a transposed Mu or swapped dimensions cannot load as the known model.
SHAPES = ((1, 3), (2, 3), (2, 6), (3, 4), (3, 2))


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


def test_velocity_zero_at_attractor(rng):
    ds = LpvDS(**random_stable(3, 3, rng, general_P=True))
    np.testing.assert_array_equal(ds.velocity(ds.attractor), np.zeros(3))
    assert ds.lyapunov(ds.attractor) == 0.0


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
    with pytest.raises(ValueError, match=r"component 2 .*largest eigenvalue 0\.5.*check_stability=False"):
        LpvDS(**p)
    ds = LpvDS(**p, check_stability=False)
    assert not ds.stable and "NOT certified" in repr(ds)
    assert ds.stability_margins[2] == pytest.approx(0.5, abs=1e-14)
    assert np.all(ds.stability_margins[:2] < 0)


# ---------------------------------------------------------------- file formats (files written here)

def test_text_folder_printed_like_the_originals_loads(tmp_path, rng):
    for M, K in SHAPES:
        name = f"text-M{M}-K{K}"
        known = known_model(M, K, rng, name)
        write_text_folder_6_decimals(known, tmp_path / name)
        ds = LpvDS.from_text_folder(tmp_path / name)
        assert ds.name == name and ds.prior_scale != 1.0  # the file's priors sum to 0.37, not 1
        expect_known_parameters(known, ds)
        assert ds.starts.shape == (0, M) and ds.dt == 0.0  # the text format has no starts nor dt
        np.testing.assert_array_equal(ds.velocity(ds.attractor), np.zeros(M))
        for path in (tmp_path / name, str(tmp_path / name) + "/"):  # dispatch on a folder
            np.testing.assert_array_equal(LpvDS.load(path).A, ds.A)


def test_ds_opt_yaml_loads_column_major_blocks_starts_and_dt(tmp_path, rng):
    for M, K in SHAPES:
        name = f"yaml-M{M}-K{K}"
        known = known_model(M, K, rng, name)
        write_ds_opt_yaml(known, tmp_path / f"{name}.yml")
        ds = LpvDS.from_ds_opt_yaml(tmp_path / f"{name}.yml")
        assert ds.name == name
        expect_known_parameters(known, ds)  # A_k not symmetric: a row-major reading would differ
        np.testing.assert_array_equal(ds.starts, known["starts"])
        assert ds.dt == known["dt"]
        via_load = LpvDS.load(tmp_path / f"{name}.yml")  # no `format` tag: ds-opt's reader
        for field in ("priors", "mu", "sigma", "A", "attractor", "starts"):
            np.testing.assert_array_equal(getattr(via_load, field), getattr(ds, field), err_msg=field)
        assert via_load.dt == ds.dt


def test_ds_opt_yaml_agrees_with_text_folder(tmp_path, rng):
    for M, K in ((2, 5), (3, 3)):
        # Off the 6-decimal grid, as a learned model is: the text folder rounds, the YAML does not.
        known = {**random_stable(M, K, rng), "name": f"both-M{M}-K{K}", "prior_scale": 0.333827,
                 "dt": 0.010438519507774493}
        known["starts"] = 2.0 * rng.normal(size=(3, M))
        write_text_folder_6_decimals(known, tmp_path / known["name"])
        write_ds_opt_yaml(known, tmp_path / f"{known['name']}.yml")
        text = LpvDS.from_text_folder(tmp_path / known["name"])
        yml = LpvDS.from_ds_opt_yaml(tmp_path / f"{known['name']}.yml")
        expect_known_parameters(known, yml)  # shortest round-trip digits: exact
        # 6 decimals: each text number within 5e-7 of the known one and of the YAML's.
        tol = dict(rtol=0, atol=5.1e-7)
        raw = known["priors"] * known["prior_scale"]
        np.testing.assert_allclose(text.priors * text.prior_scale, raw, **tol)
        np.testing.assert_allclose(text.priors * text.prior_scale, yml.priors * yml.prior_scale, **tol)
        for field in ("mu", "sigma", "A", "attractor"):
            np.testing.assert_allclose(getattr(text, field), known[field], **tol, err_msg=field)
            np.testing.assert_allclose(getattr(text, field), getattr(yml, field), **tol, err_msg=field)


def test_identity_condition_refusal_names_component_and_eigenvalue(tmp_path, rng):
    known = known_model(2, 4, rng, "unstable-for-identity")
    # A_1' + A_1 = diag(0.25, -2) and A_3' + A_3 = diag(-2, 0.075), entries exact in 6 decimals.
    known["A"][1] = [[0.125, 0.5], [-0.5, -1.0]]
    known["A"][3] = [[-1.0, 0.25], [-0.25, 0.0375]]
    folder, yml = tmp_path / "unstable-for-identity", tmp_path / "unstable-for-identity.yml"
    write_text_folder_6_decimals(known, folder)
    write_ds_opt_yaml(known, yml)
    message = (r"component 1 \(0-based, of K = 4\): largest eigenvalue 0\.25; also violated by component 3 "
               r"\(0\.075\).*with P = I; pass check_stability=False")
    for load, path in ((LpvDS.from_text_folder, folder), (LpvDS.load, folder), (LpvDS.from_ds_opt_yaml, yml),
                       (LpvDS.load, yml)):
        with pytest.raises(ValueError, match=re.escape(str(path)) + ".*" + message):
            load(path)
        ds = load(path, check_stability=False)
        expect_known_parameters(known, ds)
        assert not ds.stable
        np.testing.assert_allclose(ds.stability_margins[[1, 3]], [0.25, 0.075], rtol=0, atol=1e-15)
        assert np.all(ds.stability_margins[[0, 2]] < 0)


def test_demo_starts_converge_generated(tmp_path, rng):
    for M, K in ((2, 5), (3, 3)):
        known = known_model(M, K, rng, f"demo-M{M}-K{K}")
        write_ds_opt_yaml(known, tmp_path / "demo.yml")
        ds = LpvDS.load(tmp_path / "demo.yml")
        assert ds.starts.shape == (3, M) and ds.dt == known["dt"]
        for x0 in ds.starts:
            path = ds.rollout(x0, dt=ds.dt, max_steps=200_000, tolerance=1e-3)
            assert len(path) > 1  # the starts lie away from the attractor
            assert np.linalg.norm(path[-1] - ds.attractor) < 1e-3, f"{known['name']} from {x0}: {len(path)} steps"


def _expect_exact_save_load(ds: LpvDS, path: Path, rng) -> None:
    ds.save(path)
    back = LpvDS.load(path, check_stability=False)
    for field in ("priors", "mu", "sigma", "A", "attractor", "P", "starts", "stability_margins", "b"):
        np.testing.assert_array_equal(getattr(back, field), getattr(ds, field), err_msg=field)
    assert (back.name, back.prior_scale, back.dt) == (ds.name, ds.prior_scale, ds.dt)
    X = rng.normal(size=(50, ds.M)) + ds.attractor
    np.testing.assert_array_equal(back.velocity(X), ds.velocity(X))


def test_save_load_round_trip_is_exact(tmp_path, rng):
    text, yml = known_model(2, 4, rng, "text-model"), known_model(3, 2, rng, "yaml-model")
    write_text_folder_6_decimals(text, tmp_path / "text-model")
    write_ds_opt_yaml(yml, tmp_path / "yaml-model.yml")
    models = [LpvDS.from_text_folder(tmp_path / "text-model"), LpvDS.from_ds_opt_yaml(tmp_path / "yaml-model.yml")]
    assert models[0].prior_scale != 1.0 and models[1].starts.shape == (3, 3) and models[1].dt > 0
    models.append(LpvDS(**random_stable(3, 4, rng, general_P=True), name="r: 'q' \"dq\"",
                        starts=rng.normal(size=(4, 3))))
    for i, ds in enumerate(models):
        _expect_exact_save_load(ds, tmp_path / f"m{i}.yaml", rng)


def _expect_export_round_trip(ds: LpvDS, out: Path, files_from: Path) -> None:
    """Export, compare the files to those of files_from, load back: exact except the priors."""
    ds.export_text_folder(out)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in files_from.iterdir())
    for f in ("Mu", "Sigma", "A_k", "attractor", "dimensions"):
        np.testing.assert_array_equal(np.loadtxt(out / f), np.loadtxt(files_from / f), err_msg=f)
    np.testing.assert_allclose(np.loadtxt(out / "Priors"), np.loadtxt(files_from / "Priors"), rtol=0, atol=1e-16)
    back = LpvDS.from_text_folder(out, check_stability=False)
    np.testing.assert_allclose(back.priors, ds.priors, rtol=0, atol=4e-16)
    for field in ("mu", "sigma", "A", "attractor", "P"):
        np.testing.assert_array_equal(getattr(back, field), getattr(ds, field), err_msg=field)


def test_export_text_folder(tmp_path, rng):
    for M, K in SHAPES:
        known = known_model(M, K, rng, f"export-M{M}-K{K}")
        write_text_folder_6_decimals(known, tmp_path / "six")
        ds = LpvDS.from_text_folder(tmp_path / "six")
        _expect_export_round_trip(ds, tmp_path / known["name"], tmp_path / "six")
    ds = LpvDS(**random_stable(2, 2, rng, general_P=True))
    ds.export_text_folder(tmp_path / "withP")
    np.testing.assert_allclose(LpvDS.load(tmp_path / "withP").P, ds.P, rtol=0, atol=1e-15)


# ---------------------------------------------------------------- example models (the shared originals' own values)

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
        np.testing.assert_array_equal(ds.velocity(ds.attractor), np.zeros(M))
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


def test_original_models_save_load_round_trip_is_exact(models_dir, tmp_path, rng):
    models = [LpvDS.from_text_folder(models_dir / n, check_stability=False) for n in MODELS]
    models.append(LpvDS.from_ds_opt_yaml(models_dir / "nav-target1-left.yml", check_stability=False))
    for i, ds in enumerate(models):
        _expect_exact_save_load(ds, tmp_path / f"m{i}.yaml", rng)


def test_export_original_text_folders(models_dir, tmp_path):
    for name in MODELS:
        ds = LpvDS.from_text_folder(models_dir / name, check_stability=False)
        _expect_export_round_trip(ds, tmp_path / name, models_dir / name)


def test_writers_print_like_the_originals(models_dir, tmp_path):
    """The test-side writers reproduce the original files byte for byte from the parameters read from
    them: the files the format tests generate are in the original formats."""
    def params(ds: LpvDS) -> dict:
        return {**{key: getattr(ds, key) for key in MODEL_KEYS}, "name": ds.name, "prior_scale": ds.prior_scale,
                "starts": ds.starts, "dt": ds.dt}

    for name in MODELS:
        write_text_folder_6_decimals(params(LpvDS.from_text_folder(models_dir / name, check_stability=False)),
                                     tmp_path / name)
        originals = sorted((models_dir / name).iterdir())
        assert [f.name for f in originals] == sorted(f.name for f in (tmp_path / name).iterdir())
        for f in originals:
            assert (tmp_path / name / f.name).read_text() == f.read_text(), f"{name}/{f.name}"
    for name in YAML_MODELS:
        original = (models_dir / f"{name}.yml").read_text()
        ds = LpvDS.from_ds_opt_yaml(models_dir / f"{name}.yml", check_stability=False)
        # The file's priors as written: normalised then scaled back they can differ in the last digit.
        raw = np.array([float(v) for v in re.search(r"Priors: \[([^\]]*)\]", original).group(1).split(",")])
        np.testing.assert_allclose(ds.priors * ds.prior_scale, raw, rtol=0, atol=1e-16)
        write_ds_opt_yaml({**params(ds), "priors": raw, "prior_scale": 1.0}, tmp_path / f"{name}.yml")
        assert (tmp_path / f"{name}.yml").read_text() == original, name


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


def test_broken_model_files(tmp_path, rng):
    known = known_model(2, 3, rng, "generated")  # K = 3, M = 2

    def _write_model(to: Path) -> Path:
        write_text_folder_6_decimals(known, to)
        return to

    LpvDS.from_text_folder(_write_model(tmp_path / "intact"))
    d = _write_model(tmp_path / "missing")
    (d / "Sigma").unlink()
    with pytest.raises(FileNotFoundError, match=r"missing.*missing file 'Sigma' \(expected K\*M = 6 rows of M = 2 numbers"):
        LpvDS.from_text_folder(d)
    d = _write_model(tmp_path / "malformed")
    (d / "attractor").write_text("3.28\n0.1o5\n")
    with pytest.raises(ValueError, match=r"file 'attractor' line 2, entry 1: malformed number '0\.1o5'"):
        LpvDS.load(d)
    d = _write_model(tmp_path / "count")
    (d / "Mu").write_text("1 2 3\n4 5\n")
    with pytest.raises(ValueError, match=r"file 'Mu' line 2 has 2 numbers, expected 3"):
        LpvDS.from_text_folder(d)
    d = _write_model(tmp_path / "spd")
    (d / "Sigma").write_text("1 0\n0 1\n1 0\n0 1\n1 2\n2 1\n")
    with pytest.raises(ValueError, match=re.escape(str(d)) + r".*sigma\[2\].*smallest eigenvalue -1"):
        LpvDS.from_text_folder(d, check_stability=False)
    write_ds_opt_yaml(known, tmp_path / "generated.yml")
    text = (tmp_path / "generated.yml").read_text()
    bad = tmp_path / "bad.yml"
    first = f"attractor: [{java_double(known['attractor'][0])}, "
    assert first in text
    bad.write_text(text.replace(first, "attractor: ["))
    with pytest.raises(ValueError, match=r"bad\.yml.*field 'attractor'.*holds 1 numbers, expected M = 2 numbers"):
        LpvDS.from_ds_opt_yaml(bad)
    bad.write_text(text.replace("Sigma:", "Sigmas:"))
    with pytest.raises(ValueError, match=r"missing field 'Sigma'"):
        LpvDS.load(bad)
    bad.write_text(text + "K: 3\n")  # a repeated key: an error, not first-wins
    with pytest.raises(ValueError, match=r"bad\.yml.*key 'K' appears twice \(lines \d+ and \d+\)"):
        LpvDS.load(bad)
    with pytest.raises(FileNotFoundError, match=r"no such file or folder"):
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
