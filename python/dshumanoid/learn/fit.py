"""fit_lpvds: a stable LPV-DS (eq. 19) learned from demonstrations, as in the paper's Section IV
(Figueroa & Billard, CoRL 2018):

1. preprocessing: validation, each demonstration shifted to end at the attractor (ds-opt does
   this), velocities estimated from positions when not given (Savitzky-Golay smoothing, central
   differences), optional subsampling;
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
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .. import _logging
from .._core import learn as _learn
from .._core.ds import LpvDS
from .preprocess import align_to_attractor, estimate_velocities, subsample as _subsample, validate_demonstrations

__all__ = ["LpvDsFit", "fit_lpvds"]


@dataclass
class LpvDsFit:
    """What fit_lpvds learned and from which data.

    Fields: ds (the learned, certified-stable LpvDS), positions (training positions (N_i, M) [L] after
    preprocessing, per demonstration), velocities ((N_i, M) [L/s]), labels (cluster of each training point
    (N_i,), per demonstration), attractor (x* (M,) [L]), P (Lyapunov matrix (M, M)), objective (mean squared
    velocity error on the training points [L^2/s^2]), least_squares_objective (the same for unconstrained
    A_k: a lower bound), clustering (fit_pc_gmm's output: K, log_posterior, length_scale, ...), timings
    (seconds per stage). [L]: the unit of the demonstrations.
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


# the keyword arguments of fit_pc_gmm that `clustering` may set
CLUSTERING_OPTIONS = ("alpha", "length_scale", "neighbours", "sweeps", "seed", "kappa0", "nu0", "prior_spread",
                      "min_cluster_size", "max_points", "direction_weight")


def fit_lpvds(trajectories: Sequence[np.ndarray] | np.ndarray, attractor=None, *, seed: int = 0,
              velocities: Sequence[np.ndarray] | None = None, dt: float | Sequence[float] | None = None,
              subsample: int = 1, align_ends: bool = True, lyapunov="estimate", eps: float = 1e-3,
              covariance_floor: float = 0.15, covariance_scale: float = 2.0, attractor_component: bool = False,
              clustering: dict | None = None, name: str = "lpvds", verbose: bool = False) -> LpvDsFit:
    """Learn a stable LPV-DS x_dot = sum_k gamma_k(x) A_k (x - x*) from demonstrations.

    trajectories: one array (N, M) or a sequence of (N_i, M) positions [L] (any lengths, M >= 1).
    attractor: x* (M,) [L]; default the mean of the demonstrations' last points.
    seed: seeds the clustering's sampler (same seed -> same model).
    velocities: (N_i, M) [L/s] like trajectories; when None they are estimated, which needs dt.
    dt: sample time [s] (one value or one per demonstration), used to estimate velocities.
    subsample: keep every subsample-th point (after velocity estimation).
    align_ends: translate each demonstration so that it ends at the attractor (ds-opt's practice;
        with False, demos that end elsewhere are fitted as they are and still converge to x*).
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
    if align_ends:
        pos, attractor = align_to_attractor(pos, attractor)
    elif attractor is None:
        attractor = np.mean([p[-1] for p in pos], axis=0)
    if vel is None:
        if dt is None:
            raise ValueError("fit_lpvds: give velocities, or dt [s] to estimate them from the positions")
        vel = estimate_velocities(pos, dt)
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
    bounds = np.cumsum([0] + [len(p) for p in pos])
    labels_all = np.asarray(gmm["labels"])
    labels = [labels_all[bounds[i]:bounds[i + 1]].copy() for i in range(len(pos))]
    timings["total"] = time.perf_counter() - t0
    _log(verbose, f"done in {timings['total']:.3f} s, stability margins <= {np.max(ds.stability_margins):.3g}")
    return LpvDsFit(ds=ds, positions=pos, velocities=vel, labels=labels, attractor=attractor, P=P,
                    objective=float(dyn["objective"]), least_squares_objective=float(dyn["least_squares_objective"]),
                    clustering=gmm, timings=timings)
