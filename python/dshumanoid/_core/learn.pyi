# Type stubs of dshumanoid._core.learn (bindings/bind_learn.cpp, bindings/bind_learn_metrics.cpp).
# Points are rows: a trajectory is (N, M); a 1-D array (N,) is N points of one coordinate.
from typing import Any, Sequence, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .ds import LpvDS

# ---- trajectory metrics (bindings/bind_learn_metrics.cpp, cpp/include/dshumanoid/learn/trajectory_metrics.hpp)

class RolloutEvaluation(TypedDict):
    rollouts: list[NDArray[np.float64]]
    dtw: NDArray[np.float64]
    final_distance: NDArray[np.float64]
    steps: NDArray[np.int32]
    converged: NDArray[np.bool_]

def dtw_distance(s: ArrayLike, t: ArrayLike, window: int | None = None) -> float:
    """Sum of Euclidean costs along the optimal warping path; band max(window, |n_s - n_t|), None = none."""
def dtw_distances(s: Sequence[ArrayLike], t: Sequence[ArrayLike], window: int | None = None) -> NDArray[np.float64]:
    """DTW distance of each pair (s[i], t[i])."""
def lpv_rollouts(ds: LpvDS, starts: ArrayLike, dt: float = 0.01, max_steps: int = 3000,
                 tolerance: float = 1e-3) -> list[NDArray[np.float64]]: ...
def evaluate_rollouts(ds: LpvDS, demos: Sequence[ArrayLike], *, dt: float = 0.01, max_steps: int = 3000,
                      tolerance: float = 1e-3, start_index: int = 19, dtw_window: int | None = 20,
                      compare_from_start: bool = False) -> RolloutEvaluation: ...

# ---------------------------------------------------------------- clustering and fit (pc_gmm.hpp, lpvds_fit.hpp)

def fit_pc_gmm(positions: NDArray[np.float64], velocities: NDArray[np.float64], *, alpha: float = 2.0,
               length_scale: float = 0.0, neighbours: int = 8, sweeps: int = 30, seed: int = 0, kappa0: float = 1.0,
               nu0: float = 0.0, prior_spread: float = 0.3, min_cluster_size: int = 0,
               max_points: int = 1000, direction_weight: float = 1.0) -> dict[str, Any]:
    """PC-GMM (ddCRP + NIW, collapsed Gibbs) of positions (N, M) with velocities (N, M): labels (N,),
    K, priors (K,), mu (K, M), sigma (K, M, M), log_posterior, best_sweep, length_scale, clusters_per_sweep."""

def fit_lpv_dynamics(positions: NDArray[np.float64], velocities: NDArray[np.float64], gamma: NDArray[np.float64],
                     attractor: NDArray[np.float64], P: NDArray[np.float64] | None = None, *, eps: float = 1e-3,
                     max_evaluations: int = 4000, relative_tolerance: float = 1e-10,
                     symmetric_components: list[int] = ...) -> dict[str, Any]:
    """A_k (K, M, M) minimising the mean squared velocity error s.t. A_k' P + P A_k <= -eps I (exact)."""

def lpv_velocity_objective(positions: NDArray[np.float64], velocities: NDArray[np.float64],
                           gamma: NDArray[np.float64], attractor: NDArray[np.float64], A: NDArray[np.float64]) -> float:
    """1/N sum |xdot - sum_k gamma_k A_k (x - x*)|^2 [unit^2/s^2]."""

def estimate_lyapunov_matrix(positions: NDArray[np.float64], velocities: NDArray[np.float64],
                             attractor: NDArray[np.float64], *, negative_weight: float = 1e-6,
                             conditioning: float = 0.02, max_evaluations: int = 2000,
                             relative_tolerance: float = 1e-10) -> dict[str, Any]:
    """P (M, M) (max eigenvalue 1) from the control-Lyapunov objective of Khansari-Zadeh & Billard 2014."""

def niw_log_marginal(n: int, sum: NDArray[np.float64], sum_outer: NDArray[np.float64], mu0: NDArray[np.float64],
                     kappa0: float, nu0: float, Lambda0: NDArray[np.float64]) -> float:
    """log NIW marginal likelihood (Murphy 2007 eq. 266)."""
