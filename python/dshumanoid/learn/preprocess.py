"""Preprocessing of demonstrations for learning an LPV-DS: validation, velocity estimation,
subsampling and alignment to the attractor.

A demonstration is an array (N, M) of N points (rows) of dimension M (2 for LASA, 3 for hand or
CoM motions), in any length unit L ([mm] for LASA, [m] on the robot); velocities are (N, M) [L/s].
Every function takes one demonstration or a sequence of them (of different lengths allowed) and
returns the same kind: an array for an array, a list for a sequence. Inputs are never modified.
Errors are ValueError naming the demo index (0-based) and the field.
"""
from __future__ import annotations

from typing import Sequence, Union

import numpy as np

__all__ = [
    "align_to_attractor",
    "estimate_velocities",
    "subsample",
    "validate_demonstrations",
]

Demos = Union[np.ndarray, Sequence[np.ndarray]]

# Savitzky-Golay defaults: a 15-sample window (45 ms at LASA's ~3 ms sampling) with cubic fits
# removes the tablet's quantisation noise while keeping the shape of the strokes.
DEFAULT_SMOOTHING_WINDOW = 15
DEFAULT_POLYORDER = 3


def validate_demonstrations(positions: Demos, velocities: Demos | None = None, *, M: int | None = None,
                            min_points: int = 2) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """Check and convert demonstrations to lists of float64 C-contiguous arrays.

    positions: one array (N, M) or a sequence of arrays (N_i, M) [L].
    velocities: None or the same structure as positions, each (N_i, M) [L/s].
    M: the expected dimension (default: that of demo 0). min_points: fewest points per demo.
    Returns (positions list, velocities list or None). ValueError naming the demo and field for
    a wrong shape, too few points, NaN/Inf, a dimension differing from M, or velocities whose
    count or shapes do not match the positions.
    """
    pos_list, _ = _as_list(positions, "positions")
    if not pos_list:
        raise ValueError("positions: no demonstrations given")
    checked = []
    for i, p in enumerate(pos_list):
        a = _as_matrix(p, i, "positions")
        if M is None:
            M = a.shape[1]
        if a.shape[1] != M:
            raise ValueError(f"demo {i}: positions has M = {a.shape[1]} coordinates per point, expected M = {M}"
                             " (as demo 0 or the M given)")
        if a.shape[0] < min_points:
            raise ValueError(f"demo {i}: positions has {a.shape[0]} point(s), at least {min_points} needed")
        checked.append(a)
    if velocities is None:
        return checked, None
    vel_list, _ = _as_list(velocities, "velocities")
    if len(vel_list) != len(checked):
        raise ValueError(f"velocities: {len(vel_list)} demonstrations given for {len(checked)} of positions")
    vel_checked = []
    for i, (v, p) in enumerate(zip(vel_list, checked)):
        a = _as_matrix(v, i, "velocities")
        if a.shape != p.shape:
            raise ValueError(f"demo {i}: velocities has shape {a.shape}, positions {p.shape}: they must match")
        vel_checked.append(a)
    return checked, vel_checked


def estimate_velocities(positions: Demos, dt: float | Sequence[float], *,
                        smoothing: int = DEFAULT_SMOOTHING_WINDOW, polyorder: int = DEFAULT_POLYORDER,
                        zero_final_velocity: bool = True) -> np.ndarray | list[np.ndarray]:
    """Velocities (N, M) [L/s] of demonstrations (N, M) [L] sampled every dt [s].

    1. Smoothing: a Savitzky-Golay filter (Savitzky & Golay 1964, Anal. Chem. 36(8)) of window
       ``smoothing`` samples (odd) and polynomial order ``polyorder`` along time, each coordinate
       separately (scipy.signal.savgol_filter, polynomial fits at the ends). The window is
       shortened to the largest odd number <= N for short demos; smoothing is skipped when
       ``smoothing`` <= 1 or the window is not longer than ``polyorder``.
    2. Differentiation of the smoothed positions: second-order central differences
       (x_{n+1} - x_{n-1}) / (2 dt) inside, first-order one-sided differences at both ends
       (numpy.gradient).
    3. zero_final_velocity: the last sample's velocity is set to 0 (the demonstration is at rest
       at the attractor, as the LASA files and ds-opt's preprocessing have it).
    The positions themselves are not changed. dt: one value, or one per demonstration.
    """
    pos_list, single = _as_list(positions, "positions")
    checked, _ = validate_demonstrations(pos_list)
    dts = _per_demo(dt, len(checked), "dt")
    if int(smoothing) != smoothing or smoothing < 0:
        raise ValueError(f"estimate_velocities: smoothing is {smoothing!r}, expected a window length >= 0 [samples]")
    if smoothing > 1 and smoothing % 2 == 0:
        raise ValueError(f"estimate_velocities: smoothing is {smoothing}, expected an odd window length [samples]")
    if int(polyorder) != polyorder or polyorder < 0:
        raise ValueError(f"estimate_velocities: polyorder is {polyorder!r}, expected an integer >= 0")
    out = []
    for a, step in zip(checked, dts):
        smooth = _savgol(a, int(smoothing), int(polyorder))
        v = np.gradient(smooth, step, axis=0)
        if zero_final_velocity:
            v[-1] = 0.0
        out.append(v)
    return out[0] if single else out


def subsample(traj: Demos, step: int, *, keep_last: bool = True) -> np.ndarray | list[np.ndarray]:
    """Every ``step``-th sample of each demonstration (N, ...) from the first one.

    keep_last: also keep the final sample when the stride skips it, so that a demonstration still
    ends at its last point (the attractor). ds-opt's ``Data(:, 1:step:end)`` is keep_last=False.
    The sample time becomes step * dt. Works for any array whose first axis is time (positions,
    velocities, times).
    """
    if isinstance(step, bool) or int(step) != step or step < 1:
        raise ValueError(f"subsample: step is {step!r}, expected an integer >= 1")
    step = int(step)
    items, single = _as_list(traj, "traj")
    out = []
    for i, t in enumerate(items):
        a = np.asarray(t)
        if a.ndim == 0 or a.shape[0] == 0:
            raise ValueError(f"demo {i}: traj has shape {a.shape}, expected at least one sample along axis 0")
        idx = np.arange(0, a.shape[0], step)
        if keep_last and idx[-1] != a.shape[0] - 1:
            idx = np.append(idx, a.shape[0] - 1)
        out.append(a[idx].copy())
    return out[0] if single else out


def align_to_attractor(positions: Demos, attractor=None) -> tuple[np.ndarray | list[np.ndarray], np.ndarray]:
    """Shift each demonstration so that it ends exactly at the attractor.

    attractor: (M,) [L]; default the mean of the demonstrations' final points, as ds-opt's
    preprocessing (processDataStructure) computes it. Each demo is translated by
    attractor - (its last point); velocities are unchanged by a translation.
    Returns (shifted positions, attractor (M,)).
    """
    pos_list, single = _as_list(positions, "positions")
    checked, _ = validate_demonstrations(pos_list, min_points=1)
    M = checked[0].shape[1]
    if attractor is None:
        target = np.mean([a[-1] for a in checked], axis=0)
    else:
        target = np.asarray(attractor, dtype=float)
        if target.shape != (M,):
            raise ValueError(f"attractor has shape {target.shape}, expected ({M},) like the demonstrations")
        if not np.all(np.isfinite(target)):
            raise ValueError(f"attractor {target} is not finite")
    shifted = [a + (target - a[-1]) for a in checked]
    for a in shifted:
        a[-1] = target  # exact, whatever the rounding of the translation
    return (shifted[0] if single else shifted), target


# ---------------------------------------------------------------- helpers

def _as_list(x: Demos, field: str) -> tuple[list, bool]:
    """([arrays], True) for one array, (list(x), False) for a sequence of arrays."""
    if isinstance(x, np.ndarray):
        return [x], True
    if isinstance(x, (str, bytes)) or not hasattr(x, "__len__"):
        raise ValueError(f"{field}: expected an array (N, M) or a sequence of them, got {type(x).__name__}")
    items = list(x)
    return items, False


def _as_matrix(x, i: int, field: str) -> np.ndarray:
    try:
        a = np.array(x, dtype=float, order="C")
    except (TypeError, ValueError) as err:
        raise ValueError(f"demo {i}: {field} is not a numeric array: {err}") from err
    if a.ndim != 2 or a.shape[1] < 1:
        raise ValueError(f"demo {i}: {field} must have shape (N, M), got {a.shape}")
    bad = ~np.all(np.isfinite(a), axis=1)
    if bad.any():
        raise ValueError(f"demo {i}: {field} row {int(np.argmax(bad))} holds NaN or Inf")
    return a


def _per_demo(value, n: int, field: str) -> list[float]:
    values = list(np.ravel(np.asarray(value, dtype=float)))
    if len(values) == 1:
        values = values * n
    if len(values) != n:
        raise ValueError(f"{field}: {len(values)} values for {n} demonstrations (give one, or one per demo)")
    for i, v in enumerate(values):
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"demo {i}: {field} is {v}, expected > 0 [s]")
    return [float(v) for v in values]


def _savgol(a: np.ndarray, window: int, polyorder: int) -> np.ndarray:
    n = a.shape[0]
    w = min(window, n if n % 2 == 1 else n - 1)
    if window <= 1 or w <= polyorder:
        return a
    from scipy.signal import savgol_filter  # scipy is a runtime dependency

    return savgol_filter(a, w, polyorder, axis=0, mode="interp")
