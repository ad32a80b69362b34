"""fit_lpvds: a stable LPV-DS (eq. 19) learned from demonstrations, as in the paper's Section IV
(Figueroa & Billard, CoRL 2018):

1. preprocessing: validation (a transposed (M, N) array is named as such), velocities estimated
   from positions when not given (Savitzky-Golay smoothing, central differences), the
   standing-still start and end of each demo trimmed (``trim``: a speed threshold with
   hysteresis, preprocess.still_bounds), each demonstration shifted to end at the attractor
   (ds-opt does this; a DemonstrationWarning names a demo shifted by more than
   ``shift_tolerance``, and one that jumps in position as a vstack of several demos does),
   optional subsampling;
2. clustering with the physically-consistent GMM (C++ ``fit_pc_gmm``: ddCRP + NIW, collapsed
   Gibbs), which finds K;
3. GMM post-processing: covariance dilation (eigenvalues floored at ``covariance_floor`` times the
   largest, then all scaled by ``covariance_scale``, so that neighbouring Gaussians overlap and the
   posteriors blend smoothly, as ds-opt's adjust_Covariances does), optionally a component moved
   to the attractor;
4. the Lyapunov matrix P: the identity or estimated from the data (C++ ``estimate_lyapunov_matrix``);
5. the A_k under A_k' P + P A_k <= -eps I (C++ ``fit_lpv_dynamics``, exact by parametrisation).

The result wraps an ``LpvDS`` (dshumanoid.ds.LpvDS), which can be saved in our YAML
(``LpvDS.save``) and exported to the original's text folder.
"""
from __future__ import annotations

import difflib
import logging
import os
import tempfile
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .. import _logging
from .._core import learn as _learn
from .._core.ds import LpvDS
from .metrics import moving_samples, velocity_cosine_error
from .preprocess import (align_to_attractor, check_jumps, estimate_velocities, still_bounds, subsample as _subsample,
                         validate_demonstrations)

__all__ = ["LpvDsFit", "fit_lpvds", "load_lpvds", "merge_components", "with_model_fields"]


@dataclass
class LpvDsFit:
    """What fit_lpvds learned and from which data.

    Fields: ds (the learned, certified-stable LpvDS), positions (training positions (N_i, M) [L] after
    preprocessing, per demonstration), velocities ((N_i, M) [L/s]), labels (cluster of each training point
    (N_i,), per demonstration), attractor (x* (M,) [L]), P (Lyapunov matrix (M, M)), objective (mean squared
    velocity error on the training points [L^2/s^2]), least_squares_objective (the same for unconstrained
    A_k: a lower bound), clustering (fit_pc_gmm's output: K, log_posterior, length_scale, ...), timings
    (seconds per stage), e_dot (training e_dot on "all" samples, as ds-opt reports it, and on the
    "moving" ones: speed above metrics.moving_samples' threshold; near-rest samples have a noisy direction
    and dominate "all" on walking data), trimmed ((first, last) input row kept per demo). [L]: the unit
    of the demonstrations.
    """

    ds: LpvDS                        # the learned, certified-stable LPV-DS
    positions: list[np.ndarray]      # training positions (N_i, M) [L] after preprocessing
    velocities: list[np.ndarray]     # training velocities (N_i, M) [L/s]
    labels: list[np.ndarray]         # cluster of each training point, per demonstration (N_i,)
    attractor: np.ndarray            # x* (M,) [L]
    P: np.ndarray                    # Lyapunov matrix (M, M)
    objective: float                 # mean squared velocity error on the training points [L^2/s^2]
    least_squares_objective: float   # the same for unconstrained A_k (a lower bound)
    clustering: dict                 # fit_pc_gmm's output (K, log_posterior, length_scale, ...)
    timings: dict = field(default_factory=dict)  # seconds per stage
    e_dot: dict = field(default_factory=dict)    # training e_dot: "all" samples (ds-opt's), "moving" ones only
    trimmed: list = field(default_factory=list)  # (first, last) row kept of each demo (trim), of the input

    @property
    def K(self) -> int:
        """Number of Gaussian components of ds."""
        return self.ds.K


_LOG = logging.getLogger(__name__)


def _log(verbose: bool, message: str) -> None:
    """Progress on the logger dshumanoid.learn.fit: INFO with verbose=True (shown on stderr when the
    application configured no logging), DEBUG otherwise."""
    if verbose:
        _logging.ensure_visible()
    _LOG.log(logging.INFO if verbose else logging.DEBUG, "[fit_lpvds] %s", message)


def _dilate(sigma: np.ndarray, floor: float) -> np.ndarray:
    """Eigenvalues of each (M, M) covariance floored at floor x its largest one."""
    out = np.empty_like(sigma)
    for k, S in enumerate(sigma):
        w, V = np.linalg.eigh(0.5 * (S + S.T))
        w = np.maximum(w, floor * w.max())
        out[k] = (V * w) @ V.T
        out[k] = 0.5 * (out[k] + out[k].T)
    return out


def merge_components(X: np.ndarray, Xdot: np.ndarray, labels: np.ndarray, bounds: np.ndarray, attractor: np.ndarray,
                     tolerance: float) -> np.ndarray:
    """Labels after merging clusters that one linear DS explains about as well as two.

    Greedy: of the pairs of clusters that follow each other along a demonstration, the one whose
    merged least-squares fit xdot = A (x - x*) raises the squared velocity error by the least,
    relative to the sum of |xdot|^2 over all points, is merged while that rise is below ``tolerance``.
    PC-GMM splits a dense, slowly curving walk into many short clusters; the A_k fit cannot tell
    most of them apart. Returns relabelled (0..K'-1) labels.
    """
    labels = np.asarray(labels, dtype=int).copy()
    Y = X - attractor
    total = max(float(np.sum(Xdot * Xdot)), 1e-300)

    def stats(mask):
        y, v = Y[mask], Xdot[mask]
        G = y.T @ y
        B = y.T @ v
        vv = float(np.sum(v * v))
        A, *_ = np.linalg.lstsq(G + 1e-12 * np.trace(G) * np.eye(len(G)), B, rcond=None)
        return G, B, vv, vv - float(np.sum(A * B))  # residual of the least-squares fit

    def residual(G, B, vv):
        A, *_ = np.linalg.lstsq(G + 1e-12 * np.trace(G) * np.eye(len(G)), B, rcond=None)
        return vv - float(np.sum(A * B))

    while True:
        ids = np.unique(labels)
        if len(ids) < 2:
            break
        cache = {k: stats(labels == k) for k in ids}
        pairs = set()
        for a, b in zip(bounds[:-1], bounds[1:]):
            seq = labels[a:b]
            change = np.flatnonzero(seq[1:] != seq[:-1])
            pairs.update((min(seq[c], seq[c + 1]), max(seq[c], seq[c + 1])) for c in change)
        best, best_cost = None, tolerance
        for k, j in pairs:
            Gk, Bk, vk, rk = cache[k]
            Gj, Bj, vj, rj = cache[j]
            cost = (residual(Gk + Gj, Bk + Bj, vk + vj) - rk - rj) / total
            if cost < best_cost:
                best, best_cost = (k, j), cost
        if best is None:
            break
        labels[labels == best[1]] = best[0]
    return np.unique(labels, return_inverse=True)[1]


def _gaussians(X: np.ndarray, labels: np.ndarray, reference: np.ndarray) -> tuple:
    """Priors, means and covariances of the labelled points (a cluster's covariance floored at 1e-6 of
    `reference`'s trace, so that a near-degenerate cluster stays SPD)."""
    K, M = int(labels.max()) + 1, X.shape[1]
    floor = 1e-6 * float(np.trace(reference)) / M * np.eye(M)
    priors = np.array([np.mean(labels == k) for k in range(K)])
    mu = np.array([X[labels == k].mean(0) for k in range(K)])
    sigma = np.array([(np.cov(X[labels == k].T, bias=True).reshape(M, M) if np.sum(labels == k) > 1
                       else np.zeros((M, M))) + floor for k in range(K)])
    return priors, mu, sigma


# the keyword arguments of fit_pc_gmm that `clustering` may set
CLUSTERING_OPTIONS = ("alpha", "length_scale", "neighbours", "sweeps", "seed", "kappa0", "nu0", "prior_spread",
                      "min_cluster_size", "max_points", "direction_weight")


TRIM_OPTIONS = ("threshold", "hysteresis", "min_speed", "window", "radius", "min_still")
MERGE_TOLERANCE = 0.002  # merge_components' default: each merge adds at most 0.2 % of the data's sum of |xdot|^2 as squared error


def fit_lpvds(trajectories: Sequence[np.ndarray] | np.ndarray, attractor=None, *, seed: int = 0,
              velocities: Sequence[np.ndarray] | None = None, dt: float | Sequence[float] | None = None,
              subsample: int = 1, trim: bool | dict = True, align_ends: bool = True,
              shift_tolerance: float | None = None, merge: bool | float = False, lyapunov="estimate", eps: float = 1e-3,
              covariance_floor: float = 0.15, covariance_scale: float = 2.0, attractor_component: bool = False,
              clustering: dict | None = None, name: str = "lpvds", verbose: bool = False) -> LpvDsFit:
    """Learn a stable LPV-DS x_dot = sum_k gamma_k(x) A_k (x - x*) from demonstrations.

    trajectories: one array (N, M) or a sequence of (N_i, M) positions [L] (any lengths, M >= 1).
    attractor: x* (M,) [L]; default the mean of the demonstrations' last points.
    seed: seeds the clustering's sampler (same seed -> same model).
    velocities: (N_i, M) [L/s] like trajectories; when None they are estimated, which needs dt.
    dt: sample time [s] (one value or one per demonstration), used to estimate velocities.
    subsample: keep every subsample-th point (after velocity estimation).
    trim: cut each demo's standing-still start and end (preprocess.still_bounds: the speed of the velocity
        averaged over 25 samples, above 0.1 x its 95th percentile starts the motion, which is extended while
        above half that; only samples within 0.5 % of the extent of the demo's end point count as
        still, and only 50 or more of them are cut); True, False, or a dict of still_bounds'
        threshold, hysteresis, min_speed [L/s], window [samples], radius, min_still [samples]. Without it the rests of walking demos get components of their own
        and dominate e_dot (docs/usage.md, "Walking demonstrations").
    align_ends: translate each demonstration so that it ends at the attractor (ds-opt's practice;
        with False, demos that end elsewhere are fitted as they are and still converge to x*).
    shift_tolerance: a demo shifted by more than this [L] to end at the attractor gets a
        DemonstrationWarning naming it and the shift; default 2 % of the demos' extent.
    merge: merge neighbouring clusters (along a demo) while one least-squares linear DS for the pair
        raises the squared velocity error by less than MERGE_TOLERANCE (0.002, or the float given) of
        the data's sum of |xdot|^2 (merge_components); False (default) keeps PC-GMM's clusters. On
        the nav-target1 walking demos True takes K from 13-18 to 7-10 (docs/usage.md); off by default
        as it costs accuracy on smooth data (a known 3-component DS: velocity RMSE 0.02-0.03 -> 0.05-0.14).
    lyapunov: "estimate" (from the data first, as ds-opt does for LASA; on the 26 LASA shapes it
        gave test e_dot 0.058 and DTWD 2589 mm against 0.083 and 3690 with P = I, at a test RMSE
        of 5.60 against 5.29 mm/s), "identity" (P = I) or an (M, M) SPD array.
    eps: stability margin: A_k' P + P A_k <= -eps I [1/s].
    covariance_floor: covariance dilation, eigenvalues floored at this fraction of the largest
        (0 = none).
    covariance_scale: then every covariance is multiplied by this (ds-opt's tot_scale_fact): wider
        Gaussians blend neighbouring A_k more smoothly. 2 (against 1) took the 26 LASA shapes' test
        RMSE from 5.60 to 5.19 mm/s and DTWD from 2589 to 2327 mm, and the known-DS recovery of the
        tests from 3.0-3.3 % to 2.4-2.5 % (M = 2) and 1.1-1.3 % to 0.6-0.9 % (M = 3).
    attractor_component: move the component nearest to the attractor onto it and give it a
        symmetric A (ds-opt's "first Gaussian at the attractor").
    clustering: keyword arguments for fit_pc_gmm (alpha, prior_spread, neighbours, sweeps, ...).
        {"prior_spread": 1.0} (wider expected clusters than LASA's 0.3) keeps K within 2x of the
        original's on walking demos (4-6 against 3 and 5; docs/usage.md).
    verbose: log progress at INFO on the logger ``dshumanoid.learn.fit`` (printed to stderr when the
        application has not configured logging); without it the same lines go to DEBUG.

    ValueError naming the demonstration and field for bad input (NaN, shapes, too few points).
    """
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    single = isinstance(trajectories, np.ndarray)
    pos, vel = validate_demonstrations([trajectories] if single else list(trajectories),
                                       None if velocities is None else
                                       ([velocities] if isinstance(velocities, np.ndarray) else list(velocities)),
                                       min_points=2)
    M = pos[0].shape[1]
    if attractor is not None:
        attractor = np.asarray(attractor, dtype=float)
        if attractor.shape != (M,) or not np.all(np.isfinite(attractor)):
            raise ValueError(f"fit_lpvds: attractor must be a finite array of shape ({M},), got {attractor!r}")
    check_jumps(pos, where="fit_lpvds")
    estimated = vel is None
    if estimated:
        if dt is None:
            raise ValueError("fit_lpvds: give velocities, or dt [s] to estimate them from the positions")
        vel = estimate_velocities(pos, dt)
    trimmed = [(0, len(p) - 1) for p in pos]
    if trim is not False:
        options = {} if trim is True else dict(trim)
        if not isinstance(trim, (bool, dict)) or set(options) - set(TRIM_OPTIONS):
            raise ValueError(f"fit_lpvds: trim must be True, False or a dict of {', '.join(TRIM_OPTIONS)}, got {trim!r}")
        trimmed = [still_bounds(v, p, **options) for p, v in zip(pos, vel)]
        pos = [p[a:b + 1].copy() for p, (a, b) in zip(pos, trimmed)]
        vel = [v[a:b + 1].copy() for v, (a, b) in zip(vel, trimmed)]
        if estimated:
            for v in vel:
                v[-1] = 0.0  # at rest at the end, as estimate_velocities has it
    if align_ends:
        pos, attractor = align_to_attractor(pos, attractor, tolerance=shift_tolerance, where="fit_lpvds")
    elif attractor is None:
        attractor = np.mean([p[-1] for p in pos], axis=0)
    if isinstance(subsample, bool) or int(subsample) != subsample or subsample < 1:
        raise ValueError(f"fit_lpvds: subsample must be an integer >= 1, got {subsample!r}")
    if subsample > 1:
        pos, vel = _subsample(pos, int(subsample)), _subsample(vel, int(subsample))
    X = np.ascontiguousarray(np.vstack(pos))
    Xdot = np.ascontiguousarray(np.vstack(vel))
    if np.all(np.abs(Xdot) == 0):
        raise ValueError("fit_lpvds: every velocity is zero; there is no motion to learn")
    timings["preprocess"] = time.perf_counter() - t0
    _log(verbose, f"{len(pos)} demonstrations, {len(X)} points, M = {M}, attractor {np.round(attractor, 6)}")

    t = time.perf_counter()
    options = dict(clustering or {})
    unknown = sorted(set(options) - set(CLUSTERING_OPTIONS))
    if unknown:
        hints = [f"{k!r}" + (f" (did you mean {close[0]!r}?)" if (close := difflib.get_close_matches(k, CLUSTERING_OPTIONS, 1)) else "")
                 for k in unknown]
        raise ValueError(f"fit_lpvds: unknown clustering option(s) {', '.join(hints)}; "
                         f"known: {', '.join(CLUSTERING_OPTIONS)}")
    options.setdefault("seed", seed)
    gmm = _learn.fit_pc_gmm(X, Xdot, **options)
    timings["clustering"] = time.perf_counter() - t
    _log(verbose, f"PC-GMM: K = {gmm['K']} (best of {len(gmm['log_posterior'])} sweeps: "
                  f"{gmm['best_sweep'] + 1}), {timings['clustering']:.3f} s")

    priors = np.asarray(gmm["priors"], dtype=float)
    mu = np.array(gmm["mu"], dtype=float)
    sigma = np.array(gmm["sigma"], dtype=float)
    K = int(gmm["K"])
    labels_all = np.asarray(gmm["labels"])
    bounds = np.cumsum([0] + [len(p) for p in pos])
    if merge is not False:
        tol = MERGE_TOLERANCE if merge is True else float(merge)
        if not np.isfinite(tol) or tol <= 0:
            raise ValueError(f"fit_lpvds: merge must be True, False or a tolerance > 0, got {merge!r}")
        t = time.perf_counter()
        merged = merge_components(X, Xdot, labels_all, bounds, attractor, tol)
        if merged.max() + 1 < K:
            labels_all = merged
            priors, mu, sigma = _gaussians(X, labels_all, np.cov(X.T).reshape(M, M))
            _log(verbose, f"merge pass: K {K} -> {len(priors)}, {time.perf_counter() - t:.3f} s")
            K = len(priors)
        timings["merge"] = time.perf_counter() - t
    if covariance_floor < 0 or covariance_floor > 1:
        raise ValueError(f"fit_lpvds: covariance_floor must be in [0, 1], got {covariance_floor}")
    if covariance_floor > 0:
        sigma = _dilate(sigma, covariance_floor)
    if not covariance_scale > 0:
        raise ValueError(f"fit_lpvds: covariance_scale must be > 0, got {covariance_scale}")
    sigma = sigma * covariance_scale
    symmetric: list[int] = []
    if attractor_component:
        k0 = int(np.argmin(np.linalg.norm(mu - attractor, axis=1)))
        mu[k0] = attractor
        symmetric = [k0]

    t = time.perf_counter()
    gating = LpvDS(priors, mu, sigma, np.repeat(-np.eye(M)[None], K, axis=0), attractor, name=name)
    gamma = np.ascontiguousarray(gating.posteriors(X))
    if isinstance(lyapunov, str):
        if lyapunov == "identity":
            P = np.eye(M)
        elif lyapunov == "estimate":
            P = np.asarray(_learn.estimate_lyapunov_matrix(X, Xdot, attractor)["P"])
        else:
            raise ValueError(f"fit_lpvds: lyapunov must be 'identity', 'estimate' or an (M, M) array, got {lyapunov!r}")
    else:
        P = np.asarray(lyapunov, dtype=float)
        if P.shape != (M, M):
            raise ValueError(f"fit_lpvds: lyapunov matrix must have shape ({M}, {M}), got {P.shape}")
    timings["lyapunov"] = time.perf_counter() - t

    t = time.perf_counter()
    dyn = _learn.fit_lpv_dynamics(X, Xdot, gamma, attractor, P, eps=eps, symmetric_components=symmetric)
    timings["dynamics"] = time.perf_counter() - t
    _log(verbose, f"A_k: objective {dyn['objective']:.6g} (least squares {dyn['least_squares_objective']:.6g}), "
                  f"{dyn['evaluations']} evaluations, {dyn['status']}, {timings['dynamics']:.3f} s")

    starts = np.array([p[0] for p in pos])
    ds = LpvDS(priors, mu, sigma, np.asarray(dyn["A"]), attractor, P=P, name=name, check_stability=True,
               starts=starts)
    sample_time = _single_dt(dt, subsample)
    if sample_time:
        ds = with_model_fields(ds, dt=sample_time)
    predicted = ds.velocity(X)
    moving = moving_samples(Xdot)
    e_dot = {"all": velocity_cosine_error(predicted, Xdot),
             "moving": velocity_cosine_error(predicted[moving], Xdot[moving]) if moving.any() else float("nan")}
    labels = [labels_all[bounds[i]:bounds[i + 1]].copy() for i in range(len(pos))]
    timings["total"] = time.perf_counter() - t0
    _log(verbose, f"done in {timings['total']:.3f} s, stability margins <= {np.max(ds.stability_margins):.3g}")
    return LpvDsFit(ds=ds, positions=pos, velocities=vel, labels=labels, attractor=attractor, P=P,
                    objective=float(dyn["objective"]), least_squares_objective=float(dyn["least_squares_objective"]),
                    clustering=gmm, timings=timings, e_dot=e_dot, trimmed=trimmed)


def _single_dt(dt, subsample: int) -> float:
    """The demos' sample time after subsampling [s] when one dt was given (0: unknown or several)."""
    if dt is None:
        return 0.0
    values = np.unique(np.ravel(np.asarray(dt, dtype=float)))
    return float(values[0]) * int(subsample) if values.size == 1 else 0.0


def with_model_fields(ds: LpvDS, *, P=None, dt: float | None = None, check_stability: bool = True) -> LpvDS:
    """A copy of ds with another Lyapunov matrix P (M, M) and/or sample time dt [s], everything else
    (priors, prior_scale, components, starts, name) unchanged; checked for stability with P when
    check_stability. Goes through our YAML format (exact: 17 significant digits), the only way to set dt."""
    fd, path = tempfile.mkstemp(suffix=".yml")
    os.close(fd)
    try:
        ds.save(path)
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
        for n, line in enumerate(lines):
            if P is not None and line.startswith("P: "):
                Pa = np.asarray(P, dtype=float)
                if Pa.shape != (ds.M, ds.M) or not np.all(np.isfinite(Pa)):
                    raise ValueError(f"{ds.name or 'LpvDS'}: P must be a finite array of shape ({ds.M}, {ds.M}), "
                                     f"got shape {Pa.shape}")
                lines[n] = "P: [" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in Pa) + "]"
            elif dt is not None and line.startswith("dt: "):
                if not np.isfinite(dt) or dt < 0:
                    raise ValueError(f"{ds.name or 'LpvDS'}: dt is {dt}, expected >= 0 [s]")
                lines[n] = f"dt: {float(dt)!r}"
        with open(path, "w", encoding="utf-8") as f:
            f.write("\n".join(lines) + "\n")
        return LpvDS.load(path, check_stability=check_stability)
    except ValueError as err:
        raise ValueError(str(err).replace(path, ds.name or "LpvDS")) from None
    finally:
        os.remove(path)


def load_lpvds(path, *, P=None, check_stability: bool = True) -> LpvDS:
    """LpvDS.load(path, P=P): the model with the Lyapunov matrix P it was learned with.

    P: an (M, M) SPD array, or None: the stored one (our YAML's P, a text folder's P file, or a `P`
    field of a ds-opt YAML export, (M, M) rows or M*M numbers column-major as its other matrices),
    else the identity. ds-opt learns P but its text and YAML exports of the original's models do not
    store it: nav-target1-left fails the P = I check and loads certified with its P given.
    The stability check (check_stability) uses that P; errors name the file.
    """
    return LpvDS.load(os.fspath(path), check_stability=check_stability,
                      P=None if P is None else np.asarray(P, dtype=float))
