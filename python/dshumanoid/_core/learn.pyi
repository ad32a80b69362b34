# Type stubs of dshumanoid._core.learn (bindings/bind_learn.cpp, bindings/bind_learn_metrics.cpp).
# Points are rows: a trajectory is (N, M); a 1-D array (N,) is N points of one coordinate.
from typing import Sequence, TypedDict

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
