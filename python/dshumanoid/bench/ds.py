"""`dshumanoid bench ds`: LPV-DS evaluation (eq. 19), ours (C++ through the binding) against a
straightforward vectorised NumPy implementation (NumpyLpvDS below), in one process.

Models: random stable LPV-DS with K = 8 components for M = 2 and M = 3 (A_k = -(S S' + 0.5 I) + W,
W skew, so A_k' + A_k < 0 with P = I). Cases: (1) a batch of `batch_size` (10^5) points in one
call, timed `batch_runs` times; (2) single-point calls on `samples` random points, each timed as
the mean of `repeats` back-to-back calls (ours and NumPy alternate point by point so that machine
noise hits both alike). Both evaluate the same points and must agree (max |difference| <= 1e-10
relative to the largest velocity); median and p95 over the timings; ratios are ours / NumPy
(< 1: ours faster).

grasp_step_timings() is a placeholder for one grasp-DS step of both hands (filled in by the
grasp-DS work); its result is reported when it returns anything.
"""
from __future__ import annotations

import json
import platform
import time

import numpy as np

from . import stats_us, time_call
from .._core.ds import LpvDS

K_COMPONENTS = 8
DIMENSIONS = (2, 3)
AGREEMENT = 1e-10  # relative to max |f| over the batch


class NumpyLpvDS:
    """Eq. 19 in NumPy, vectorised over points and components: inverse Cholesky factors and
    log-determinants precomputed, stacked matmuls per component, posteriors with log-sum-exp.
    (A first version with one three-operand einsum for the Mahalanobis distances was 3x slower;
    the stronger baseline is the one reported.)"""

    def __init__(self, priors, mu, sigma, A, attractor):
        self.mu = np.asarray(mu, dtype=float)  # (K, M)
        self.A_T = np.ascontiguousarray(np.asarray(A, dtype=float).transpose(0, 2, 1))  # (K, M, M), A_k'
        self.attractor = np.asarray(attractor, dtype=float)  # (M,)
        sigma = np.asarray(sigma, dtype=float)
        L = np.linalg.cholesky(sigma)
        self.L_inv_T = np.ascontiguousarray(np.linalg.inv(L).transpose(0, 2, 1))  # (K, M, M)
        logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
        m = self.mu.shape[1]
        self.log_weight = np.log(np.asarray(priors, dtype=float)) - 0.5 * logdet - 0.5 * m * np.log(2.0 * np.pi)

    def posteriors(self, X):
        """X (N, M) -> gamma (N, K)."""
        d = X[None, :, :] - self.mu[:, None, :]  # (K, N, M)
        z = np.matmul(d, self.L_inv_T)  # whitened: rows L_k^-1 (x - mu_k)
        log_w = self.log_weight[:, None] - 0.5 * np.einsum("kni,kni->kn", z, z)
        log_w -= log_w.max(axis=0)
        w = np.exp(log_w)
        return (w / w.sum(axis=0)).T

    def velocity(self, X):
        """X (N, M) -> f(X) (N, M) = sum_k gamma_k A_k (x - x*)."""
        gamma = self.posteriors(X)
        Ae = np.matmul((X - self.attractor)[None, :, :], self.A_T)  # (K, N, M)
        return np.einsum("nk,kni->ni", gamma, Ae)


def random_stable_model(M: int, K: int, rng: np.random.Generator) -> dict:
    """Parameters of a random LPV-DS stable for P = I (arrays as LpvDS takes them)."""
    attractor = rng.normal(size=M)
    A, sigma = [], []
    for _ in range(K):
        S = 0.7 * rng.normal(size=(M, M))
        R = rng.normal(size=(M, M))
        A.append(-(S @ S.T + 0.5 * np.eye(M)) + 0.5 * (R - R.T))
        C = rng.normal(size=(M, M))
        sigma.append(0.3 * C @ C.T + 0.05 * np.eye(M))
    priors = rng.uniform(0.2, 1.0, size=K)
    return {"priors": priors / priors.sum(), "mu": attractor + rng.uniform(-2, 2, size=(K, M)),
            "sigma": np.array(sigma), "A": np.array(A), "attractor": attractor}


def grasp_step_timings(samples: int = 200) -> dict:
    """One grasp tick for both hands (virtual-object DS + box grasp points + grasp-DS): from C++,
    and the same through the Python bindings (GraspDs.step alone), per call [us]."""
    from .._core import bench as core_bench
    from .. import ds as dsds

    cpp = core_bench.time_grasp_step(samples, 200)
    grasp = dsds.GraspDs()
    hands = np.array([[0.1, 0.15, 0.5], [0.1, -0.15, 0.5]])
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (2, 1))
    targets = hands + [0.2, 0.0, 0.1]
    zeros = np.zeros((2, 3))
    python = []
    for _ in range(samples):
        state = dsds.GraspDsState(hands, quats)
        python.append(time_call(lambda: grasp.step(state, targets, quats, zeros, zeros, hands, quats, True, 0.005), 50))
    return {"grasp_tick_cpp": stats_us(cpp), "grasp_step_python": stats_us(python)}


def _points(params: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    """Half near the Gaussians, half in a box around the data."""
    mu = params["mu"]
    K, M = mu.shape
    near = mu[rng.integers(0, K, size=n // 2)] + 0.3 * rng.normal(size=(n // 2, M))
    lo, hi = mu.min(axis=0) - 2.0, mu.max(axis=0) + 2.0
    box = rng.uniform(lo, hi, size=(n - n // 2, M))
    return np.ascontiguousarray(np.vstack([near, box]))


def _time_once(fn) -> float:
    t0 = time.perf_counter_ns()
    fn()
    return (time.perf_counter_ns() - t0) / 1e3


def run(samples: int = 1000, seed: int = 0, repeats: int = 20, batch_size: int = 100_000,
        batch_runs: int | None = None) -> dict:
    rng = np.random.default_rng(seed)
    batch_runs = batch_runs or max(3, min(15, samples // 50))
    result = {"benchmark": "ds", "K": K_COMPONENTS, "dimensions": list(DIMENSIONS), "samples": samples,
              "repeats": repeats, "batch_size": batch_size, "batch_runs": batch_runs, "seed": seed,
              "numpy": np.__version__, "machine": platform.machine(), "python": platform.python_version(),
              "agree": True}
    for M in DIMENSIONS:
        params = random_stable_model(M, K_COMPONENTS, rng)
        ours = LpvDS(**params, name=f"bench M={M}")
        ref = NumpyLpvDS(**params)
        X = _points(params, batch_size, rng)
        # Agreement on the whole batch, and single-point calls against the batch.
        f_ours, f_ref = ours.velocity(X), ref.velocity(X)
        scale = max(1.0, float(np.abs(f_ref).max()))
        diff = float(np.abs(f_ours - f_ref).max()) / scale
        g_diff = float(np.abs(ours.posteriors(X) - ref.posteriors(X)).max())
        single = np.array([ours.velocity(x) for x in X[:samples]])
        single_diff = float(np.abs(single - f_ours[:samples]).max())
        agree = diff <= AGREEMENT and g_diff <= AGREEMENT and single_diff == 0.0
        result["agree"] = result["agree"] and agree
        result[f"max_rel_diff_M{M}"] = diff
        result[f"max_abs_diff_posteriors_M{M}"] = g_diff
        result[f"max_abs_diff_single_vs_batch_M{M}"] = single_diff

        batch = {"ours": [], "numpy": []}
        for _ in range(batch_runs):
            batch["ours"].append(_time_once(lambda: ours.velocity(X)))
            batch["numpy"].append(_time_once(lambda: ref.velocity(X)))
        singles = {"ours": [], "numpy": []}
        for x in X[:samples]:
            x1 = x[None, :]
            singles["ours"].append(time_call(lambda: ours.velocity(x), repeats))
            singles["numpy"].append(time_call(lambda: ref.velocity(x1), repeats))
        for impl in ("ours", "numpy"):
            result[f"{impl}_batch_M{M}"] = stats_us(batch[impl])
            result[f"{impl}_single_M{M}"] = stats_us(singles[impl])
            result[f"{impl}_batch_ns_per_point_M{M}"] = result[f"{impl}_batch_M{M}"]["median_us"] * 1e3 / batch_size
        for case in ("batch", "single"):
            result[f"ratio_{case}_M{M}"] = (result[f"ours_{case}_M{M}"]["median_us"]
                                            / result[f"numpy_{case}_M{M}"]["median_us"])
    grasp = grasp_step_timings()
    if grasp:
        result["grasp_step"] = grasp
    return result


def format_table(r: dict) -> str:
    lines = [f"LPV-DS benchmark (eq. 19): K = {r['K']} random stable models, batch of {r['batch_size']} points x "
             f"{r['batch_runs']} runs, {r['samples']} single points x {r['repeats']} calls, NumPy {r['numpy']}",
             f"{'case':<62}{'median us':>12}{'p95 us':>12}"]
    for M in r["dimensions"]:
        lines.append(f"M = {M}")
        for case, label in (("batch", f"velocity of {r['batch_size']} points (one call)"),
                            ("single", "velocity of one point (Python call)")):
            for impl, tag in (("ours", "ours (C++)"), ("numpy", "NumPy, vectorised")):
                s = r[f"{impl}_{case}_M{M}"]
                lines.append(f"  {label + ', ' + tag:<60}{s['median_us']:12.2f}{s['p95_us']:12.2f}")
            lines.append(f"  {'ratio ours/NumPy (median)':<60}{r[f'ratio_{case}_M{M}']:12.3f}")
        lines.append(f"  {'ns per point in the batch, ours / NumPy':<60}{r[f'ours_batch_ns_per_point_M{M}']:12.1f}"
                     f"{r[f'numpy_batch_ns_per_point_M{M}']:12.1f}")
        lines.append(f"  {'max |ours - NumPy| / max |f|':<60}{r[f'max_rel_diff_M{M}']:12.2e}")
    for name, s in r.get("grasp_step", {}).items():
        lines.append(f"  {'grasp-DS step: ' + name:<60}{s['median_us']:12.2f}{s['p95_us']:12.2f}")
    lines.append("results agree" if r["agree"] else "RESULTS DISAGREE (see max_* fields)")
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 1000, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0 if r["agree"] else 1
