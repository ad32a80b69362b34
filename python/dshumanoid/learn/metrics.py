"""Metrics of a learned DS against demonstrations, as in the LPV-DS literature (Figueroa & Billard
2018, CoRL; the ds-opt evaluation of the LASA dataset):

- velocity RMSE: for each point the root of the mean over the M coordinates of the squared
  velocity error, averaged over all points;
- e_dot: the mean over points of |1 - cos angle(f(x_i), xdot_i)|; velocity_errors also gives it on
  the moving samples only (moving_samples), since near-rest samples have a noisy direction and
  dominate it on walking data (0.35-0.57 on all samples against 0.13-0.20 on the moving ones);
- DTWD: the dynamic time warping distance (sum of the Euclidean costs along the optimal warping
  path, Sakoe-Chiba window max(20, |n_s - n_t|)) between a rollout of the DS and a demonstration;
- the final distance of the rollouts to the attractor.

Rollouts follow the ds-opt protocol: explicit Euler with dt 0.01 s, at most 3000 steps, from the
20th point (0-based row 19) of each demonstration, stopping once within ``tolerance`` of the
attractor. evaluate_rollouts' max_steps=None (its default) scales the step count to the data:
at least 3000, and enough for ROLLOUT_HORIZON times the longest demo's path at the DS's median speed
along the demos (walking demos at 0.25 m/s over 4 m need ~10x LASA's 30 s); rollout_settings gives
dt, max_steps and tolerance from the demos' speed and extent. DTW and LpvDS rollouts run in C++ (dshumanoid._core.learn); any other velocity
function is rolled out in Python.

Shapes: a point (M,), a trajectory (N, M) [L], velocities (N, M) [L/s]; several demonstrations are
a sequence of (N_i, M) arrays (their points are pooled for RMSE and e_dot).
"""
from __future__ import annotations

from typing import Callable, Sequence, Union

import numpy as np

from .. import ds as _ds
from .._core import learn as _learn
from .._core.ds import LpvDS

__all__ = [
    "DEFAULT_DTW_WINDOW",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_ROLLOUT_DT",
    "DEFAULT_START_INDEX",
    "DEFAULT_TOLERANCE",
    "dtw_distance",
    "dtw_distances",
    "evaluate_rollouts",
    "final_distances",
    "moving_samples",
    "rollout",
    "rollout_settings",
    "rollouts_from_demos",
    "velocity_cosine_error",
    "velocity_errors",
    "velocity_rmse",
]

# The ds-opt LASA protocol (reference facts, "LPV-DS learning").
DEFAULT_ROLLOUT_DT = 0.01     # Euler step [s]
DEFAULT_MAX_STEPS = 3000      # steps at most per rollout
DEFAULT_START_INDEX = 19      # rollouts start at the 20th point of each demo (0-based row 19)
DEFAULT_DTW_WINDOW = 20       # Sakoe-Chiba half-width, widened to |n_s - n_t|
DEFAULT_TOLERANCE = 1e-3      # stop within this distance of the attractor [L] (ds-opt's opt_sim.tol)
ROLLOUT_HORIZON = 5.0         # rollouts may last this many times the longest demo's path / the DS's speed
MOVING_FRACTION = 0.1         # moving samples: speed above this fraction of the 95th-percentile speed
_ZERO_SPEED_PRODUCT = 1e-10   # |f| |xdot| below this: the angle is undefined, e_dot counts 0 there

VelocityField = Union[LpvDS, Callable[[np.ndarray], np.ndarray]]
Trajectories = Union[np.ndarray, Sequence[np.ndarray]]


# ---------------------------------------------------------------- velocity errors

def velocity_rmse(predicted: Trajectories, demonstrated: Trajectories) -> float:
    """Velocity RMSE [L/s]: mean over points of sqrt(mean over coordinates of (f - xdot)^2).

    predicted, demonstrated: (N, M) arrays, or sequences of them pooled point by point.
    """
    f, v = _paired(predicted, demonstrated, "velocity_rmse")
    return float(np.mean(np.sqrt(np.mean((f - v) ** 2, axis=1))))


def velocity_cosine_error(predicted: Trajectories, demonstrated: Trajectories) -> float:
    """e_dot: mean over points of |1 - f.xdot / (|f| |xdot|)|, in [0, 2].

    Points where |f| |xdot| < 1e-10 (e.g. the rest at the end of a demonstration) have no defined
    angle: they contribute 0 and still count in the mean, as in the ds-opt evaluation code.
    """
    f, v = _paired(predicted, demonstrated, "velocity_cosine_error")
    norms = np.linalg.norm(f, axis=1) * np.linalg.norm(v, axis=1)
    defined = norms >= _ZERO_SPEED_PRODUCT
    err = np.zeros(len(f))
    err[defined] = np.abs(1.0 - np.einsum("ij,ij->i", f[defined], v[defined]) / norms[defined])
    return float(np.mean(err))


def moving_samples(velocities: Trajectories, fraction: float = MOVING_FRACTION) -> np.ndarray:
    """Mask (sum N_i,) of the samples whose demonstrated speed exceeds ``fraction`` x the 95th
    percentile of all speeds (pooled over the demos): the samples where the direction is defined."""
    V = _stack(velocities, "moving_samples")
    if not np.isfinite(fraction) or not 0 <= fraction < 1:
        raise ValueError(f"moving_samples: fraction is {fraction}, expected in [0, 1)")
    speed = np.linalg.norm(V, axis=1)
    return speed > fraction * np.percentile(speed, 95) if len(speed) else np.zeros(0, bool)


def velocity_errors(velocity: VelocityField, positions: Trajectories, velocities: Trajectories) -> dict:
    """RMSE and e_dot of a DS at the demonstrated points, on all of them and on the moving ones.

    velocity: an LpvDS, or a function mapping a batch of points (N, M) to velocities (N, M).
    Returns {"rmse": float [L/s], "e_dot": float (all samples, ds-opt's), "rmse_moving", "e_dot_moving"
    (samples of moving_samples; NaN when none moves), "moving_fraction": float, "predicted": (sum N_i, M) [L/s]}.
    """
    X, V = _paired(positions, velocities, "velocity_errors")
    F = np.asarray(velocity.velocity(X) if isinstance(velocity, LpvDS) else velocity(X), dtype=float)
    if F.shape != X.shape:
        raise ValueError(f"velocity_errors: the velocity function returned shape {F.shape} for points {X.shape}")
    moving = moving_samples(V)
    some = bool(moving.any())
    return {"rmse": velocity_rmse(F, V), "e_dot": velocity_cosine_error(F, V),
            "rmse_moving": velocity_rmse(F[moving], V[moving]) if some else float("nan"),
            "e_dot_moving": velocity_cosine_error(F[moving], V[moving]) if some else float("nan"),
            "moving_fraction": float(np.mean(moving)), "predicted": F}


# ---------------------------------------------------------------- DTW

def dtw_distance(rollout: np.ndarray, demo: np.ndarray, *, window: int | None = DEFAULT_DTW_WINDOW) -> float:
    """DTW distance [L] between two trajectories (n_s, M) and (n_t, M) (or 1-D series (n,)).

    The sum of the Euclidean costs |s_i - t_j| along the optimal warping path, cells restricted to
    |i - j| <= max(window, |n_s - n_t|) (Sakoe & Chiba 1978); window=None: no restriction.
    Symmetric; 0 for identical trajectories. ValueError for empty input, differing M, NaN/Inf.
    """
    return float(_learn.dtw_distance(rollout, demo, window))


def dtw_distances(rollouts: Sequence[np.ndarray], demos: Sequence[np.ndarray], *,
                  window: int | None = DEFAULT_DTW_WINDOW) -> np.ndarray:
    """DTW distance of each pair (rollouts[i], demos[i]): (n,) [L]. Errors name the pair index."""
    return np.asarray(_learn.dtw_distances(list(rollouts), list(demos), window))


# ---------------------------------------------------------------- rollouts

def rollout(velocity: VelocityField, x0, *, attractor=None, dt: float = DEFAULT_ROLLOUT_DT,
            max_steps: int = DEFAULT_MAX_STEPS, tolerance: float = DEFAULT_TOLERANCE) -> np.ndarray:
    """Explicit-Euler rollout x_{n+1} = x_n + dt f(x_n) from x0 (M,): the trajectory (n, M) with x0.

    Stops at the first state within ``tolerance`` [L] of the attractor (the last row) or after
    max_steps steps. velocity: an LpvDS (rolled out in C++; its own attractor, ``attractor`` must
    be None or equal to it) or a function of one point (M,) -> (M,) (then ``attractor`` enables the
    early stop).
    """
    if isinstance(velocity, LpvDS):
        _check_lpv_attractor(velocity, attractor)
        return velocity.rollout(np.asarray(x0, dtype=float), dt, max_steps, tolerance)
    _check_rollout_settings(dt, max_steps, tolerance)
    target = None if attractor is None else np.asarray(attractor, dtype=float)
    return _ds.rollout(velocity, x0, dt=dt, max_steps=max_steps, attractor=target, tolerance=tolerance)


def rollouts_from_demos(velocity: VelocityField, demos: Sequence[np.ndarray], *, attractor=None,
                        start_index: int = DEFAULT_START_INDEX, dt: float = DEFAULT_ROLLOUT_DT,
                        max_steps: int = DEFAULT_MAX_STEPS, tolerance: float = DEFAULT_TOLERANCE) -> list[np.ndarray]:
    """Rollouts from row ``start_index`` of each demonstration (N_i, M): a list of (n_i, M)."""
    starts = _starts(demos, start_index)
    if isinstance(velocity, LpvDS):
        _check_lpv_attractor(velocity, attractor)
        return list(_learn.lpv_rollouts(velocity, starts, dt, max_steps, tolerance))
    return [rollout(velocity, x0, attractor=attractor, dt=dt, max_steps=max_steps, tolerance=tolerance)
            for x0 in starts]


def final_distances(rollouts: Sequence[np.ndarray], attractor) -> np.ndarray:
    """|x_last - x*| [L] of each rollout (n_i, M): (n,)."""
    target = np.asarray(attractor, dtype=float)
    out = []
    for i, r in enumerate(rollouts):
        a = np.asarray(r, dtype=float)
        if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] != target.size:
            raise ValueError(f"rollout {i}: shape {a.shape}, expected (n >= 1, {target.size}) like the attractor")
        out.append(float(np.linalg.norm(a[-1] - target)))
    return np.asarray(out)


def rollout_settings(demos: Sequence[np.ndarray], dt: float | None = None, *, velocity: VelocityField | None = None,
                     horizon: float = ROLLOUT_HORIZON) -> dict:
    """Rollout settings {dt [s], max_steps, tolerance [L]} scaled to demonstrations (N_i, M) [L].

    speed: the median moving speed of the demos (finite differences with their sample time dt),
    or of ``velocity`` (a DS) at the demo points when dt is None. dt: the demos' own dt, else
    DEFAULT_ROLLOUT_DT. max_steps: at least DEFAULT_MAX_STEPS, and enough for ``horizon`` times the
    longest demo's path length at that speed. tolerance: 1e-3 of the demos' extent (bounding-box
    diagonal), at most DEFAULT_TOLERANCE: 1 mm on 1-m walks, as 1e-3 mm-units on LASA.
    """
    items = [demos] if isinstance(demos, np.ndarray) else list(demos)
    X = _stack(items, "rollout_settings")
    paths = [float(np.sum(np.linalg.norm(np.diff(np.asarray(d, float), axis=0), axis=1))) for d in items]
    if dt is not None:
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"rollout_settings: dt is {dt}, expected > 0 [s]")
        speeds = np.concatenate([np.linalg.norm(np.diff(np.asarray(d, float), axis=0), axis=1) / dt for d in items])
    elif velocity is not None:
        F = np.asarray(velocity.velocity(X) if isinstance(velocity, LpvDS) else velocity(X), dtype=float)
        speeds = np.linalg.norm(F, axis=1)
    else:
        raise ValueError("rollout_settings: give dt (the demos' sample time [s]) or velocity (a DS)")
    speed = float(np.median(speeds[speeds > MOVING_FRACTION * np.percentile(speeds, 95)])) if speeds.size else 0.0
    step = float(dt) if dt is not None else DEFAULT_ROLLOUT_DT
    steps = DEFAULT_MAX_STEPS
    if speed > 0 and np.isfinite(speed):
        steps = max(steps, int(np.ceil(horizon * max(paths) / speed / step)))
    extent = float(np.linalg.norm(X.max(0) - X.min(0)))
    tolerance = min(DEFAULT_TOLERANCE, 1e-3 * extent) if extent > 0 else DEFAULT_TOLERANCE
    return {"dt": step, "max_steps": steps, "tolerance": tolerance}


def evaluate_rollouts(velocity: VelocityField, demos: Sequence[np.ndarray], *, attractor=None,
                      start_index: int = DEFAULT_START_INDEX, dt: float = DEFAULT_ROLLOUT_DT,
                      max_steps: int | None = None, tolerance: float = DEFAULT_TOLERANCE,
                      window: int | None = DEFAULT_DTW_WINDOW, compare_from_start: bool = False) -> dict:
    """The ds-opt rollout metrics of one DS on demonstrations (N_i, M).

    A rollout from row start_index of each demo, scored by DTW against the whole demo (or, with
    compare_from_start, against its rows start_index..). Returns a dict of
    rollouts (list of (n_i, M)), dtw (n,) [L], final_distance (n,) [L], steps (n,) int and
    converged (n,) bool (final distance < tolerance). LpvDS: all in C++ (GIL released).
    max_steps: None scales it to the data: at least DEFAULT_MAX_STEPS (ds-opt's 3000), and enough for
    ROLLOUT_HORIZON x the longest demo's path at the DS's median moving speed along the demos (an LpvDS;
    DEFAULT_MAX_STEPS for a velocity function).
    """
    if max_steps is None:
        max_steps = _scaled_steps(velocity, demos, dt)
    if isinstance(velocity, LpvDS):
        _check_lpv_attractor(velocity, attractor)
        return _learn.evaluate_rollouts(velocity, list(demos), dt=dt, max_steps=max_steps, tolerance=tolerance,
                                        start_index=start_index, dtw_window=window,
                                        compare_from_start=compare_from_start)
    if attractor is None:
        raise ValueError("evaluate_rollouts: give the attractor for a velocity function (an LpvDS has its own)")
    paths = rollouts_from_demos(velocity, demos, attractor=attractor, start_index=start_index, dt=dt,
                                max_steps=max_steps, tolerance=tolerance)
    refs = [np.asarray(d, dtype=float)[start_index:] if compare_from_start else d for d in demos]
    final = final_distances(paths, attractor)
    return {"rollouts": paths, "dtw": dtw_distances(paths, refs, window=window), "final_distance": final,
            "steps": np.array([len(p) - 1 for p in paths]), "converged": final < tolerance}


# ---------------------------------------------------------------- helpers

def _scaled_steps(velocity: VelocityField, demos: Sequence[np.ndarray], dt: float) -> int:
    if not isinstance(velocity, LpvDS) or isinstance(demos, np.ndarray) or not len(demos) or not dt > 0:
        return DEFAULT_MAX_STEPS  # a function of one point has no batch call; bad arguments are named further on
    try:
        X = _stack(demos, "demos")
        speeds = np.linalg.norm(velocity.velocity(X), axis=1)
    except ValueError:
        return DEFAULT_MAX_STEPS
    moving = speeds[speeds > MOVING_FRACTION * np.percentile(speeds, 95)]
    if not moving.size or not np.isfinite(moving).all():
        return DEFAULT_MAX_STEPS
    path = max(float(np.sum(np.linalg.norm(np.diff(np.asarray(d, float), axis=0), axis=1))) for d in demos)
    return max(DEFAULT_MAX_STEPS, int(np.ceil(ROLLOUT_HORIZON * path / float(np.median(moving)) / dt)))


def _stack(x: Trajectories, field: str) -> np.ndarray:
    items = [x] if isinstance(x, np.ndarray) else list(x)
    if not items:
        raise ValueError(f"{field}: no points given")
    arrays = []
    for i, a in enumerate(items):
        b = np.asarray(a, dtype=float)
        if b.ndim != 2:
            raise ValueError(f"{field}: demo {i} must have shape (N, M), got {b.shape}")
        if not np.all(np.isfinite(b)):
            row = int(np.argmax(~np.all(np.isfinite(b), axis=1)))
            raise ValueError(f"{field}: demo {i} row {row} holds NaN or Inf")
        arrays.append(b)
    if len({b.shape[1] for b in arrays}) > 1:
        raise ValueError(f"{field}: the demos have different dimensions M {sorted({b.shape[1] for b in arrays})}")
    return np.concatenate(arrays, axis=0)


def _paired(a: Trajectories, b: Trajectories, where: str) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(a, np.ndarray) != isinstance(b, np.ndarray) or (
            not isinstance(a, np.ndarray) and len(a) != len(b)):
        raise ValueError(f"{where}: give two arrays, or two sequences with as many demos")
    A, B = _stack(a, f"{where} (first argument)"), _stack(b, f"{where} (second argument)")
    if A.shape != B.shape:
        raise ValueError(f"{where}: shapes {A.shape} and {B.shape} differ")
    if A.shape[0] == 0:
        raise ValueError(f"{where}: no points given")
    return A, B


def _starts(demos: Sequence[np.ndarray], start_index: int) -> np.ndarray:
    if isinstance(demos, np.ndarray):
        raise ValueError("demos: give a sequence of demonstrations (N_i, M), not one array")
    if not demos:
        raise ValueError("demos: no demonstrations given")
    if int(start_index) != start_index or start_index < 0:
        raise ValueError(f"start_index is {start_index!r}, expected an integer >= 0")
    starts = []
    for i, d in enumerate(demos):
        a = np.asarray(d, dtype=float)
        if a.ndim != 2:
            raise ValueError(f"demo {i}: shape {a.shape}, expected (N, M)")
        if a.shape[0] <= start_index:
            raise ValueError(f"demo {i} has {a.shape[0]} points, needs more than start_index = {start_index}")
        if not np.all(np.isfinite(a[start_index])):
            raise ValueError(f"demo {i} row {start_index} (the start) holds NaN or Inf")
        starts.append(a[start_index])
    if len({s.size for s in starts}) > 1:
        raise ValueError("demos: the demonstrations have different dimensions M")
    return np.array(starts)


def _check_lpv_attractor(ds: LpvDS, attractor) -> None:
    if attractor is not None and not np.allclose(np.asarray(attractor, dtype=float), ds.attractor, rtol=0, atol=1e-12):
        raise ValueError(f"attractor {np.asarray(attractor)} differs from the LpvDS's own {ds.attractor}")


def _check_rollout_settings(dt: float, max_steps: int, tolerance: float) -> None:
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"rollout: dt is {dt}, expected > 0 [s]")
    if int(max_steps) != max_steps or max_steps < 0:
        raise ValueError(f"rollout: max_steps is {max_steps!r}, expected an integer >= 0")
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise ValueError(f"rollout: tolerance is {tolerance}, expected > 0")
