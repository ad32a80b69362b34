"""Preprocessing of demonstrations for learning an LPV-DS: validation, velocity estimation,
trimming of standing-still starts and ends, subsampling, alignment to the attractor, and checks
that warn about suspicious input (several demos stacked into one, large shifts to the attractor).

A demonstration is an array (N, M) of N points (rows) of dimension M (2 for LASA, 3 for hand or
CoM motions), in any length unit L ([mm] for LASA, [m] on the robot); velocities are (N, M) [L/s].
Every function takes one demonstration or a sequence of them (of different lengths allowed) and
returns the same kind: an array for an array, a list for a sequence. Inputs are never modified.
Errors are ValueError naming the demo index (0-based) and the field.
"""
from __future__ import annotations

from typing import Sequence, Union

import warnings

import numpy as np

__all__ = [
    "DemonstrationWarning",
    "align_to_attractor",
    "check_jumps",
    "estimate_velocities",
    "still_bounds",
    "subsample",
    "trim_still",
    "validate_demonstrations",
]


class DemonstrationWarning(UserWarning):
    """Demonstrations that fit_lpvds accepts but that are probably not what was meant."""


Demos = Union[np.ndarray, Sequence[np.ndarray]]

# Savitzky-Golay defaults: a 15-sample window (45 ms at LASA's ~3 ms sampling) with cubic fits
# removes the tablet's quantisation noise while keeping the shape of the strokes.
DEFAULT_SMOOTHING_WINDOW = 15
DEFAULT_POLYORDER = 3

# Trimming (trim_still): a Schmitt trigger on the speed. Motion starts once the speed exceeds
# TRIM_THRESHOLD x the demo's reference speed (its 95th percentile, robust to a few fast samples
# and to long pauses) and the trimmed part extends back/forward while the speed stays above
# TRIM_HYSTERESIS x that threshold, so the acceleration and braking ramps are kept.
TRIM_THRESHOLD = 0.1
TRIM_HYSTERESIS = 0.5
TRIM_SPEED_WINDOW = 25       # moving average of the velocity [samples]: noise spikes do not start motion
TRIM_REFERENCE_PERCENTILE = 95
TRIM_RADIUS = 0.005          # only samples within this fraction of the extent of the demo's end are "still"
TRIM_MIN_STILL = 50          # fewer still samples are kept: LASA's strokes cut 0-27 samples, 2.5 s of standing ~240

# check_jumps: a step longer than JUMP_FACTOR x the median step and JUMP_EXTENT x the demo's extent
# is a jump (a vstack of demos jumps from one end to the next start).
JUMP_FACTOR = 20.0
JUMP_EXTENT = 0.1
# the largest M of the learning pipeline (fit_pc_gmm): wider input is a transposed (M, N) array
MAX_LEARN_M = 8
# align_to_attractor warns above this fraction of the demonstrations' extent
SHIFT_TOLERANCE = 0.02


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
            hint = (f"; transposed? it has shape {a.shape}, points are rows: pass its .T" if a.shape[0] == M else "")
            raise ValueError(f"demo {i}: positions has M = {a.shape[1]} coordinates per point, expected M = {M}"
                             f" (as demo 0 or the M given){hint}")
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


def still_bounds(velocities: np.ndarray, positions: np.ndarray | None = None, *, threshold: float = TRIM_THRESHOLD,
                 hysteresis: float = TRIM_HYSTERESIS, min_speed: float | None = None,
                 window: int = TRIM_SPEED_WINDOW, radius: float = TRIM_RADIUS,
                 min_still: int = TRIM_MIN_STILL) -> tuple[int, int]:
    """(first, last) row of the moving part of one demonstration from its velocities (N, M) [L/s].

    The speed is |v| of the velocity averaged over ``window`` samples (centred; the noise of a
    standing robot cancels in the average, its norm's would not). The demo starts moving where this
    speed first stays above the threshold ``high`` for ``window`` samples in a row; high = threshold x
    (its 95th percentile), or ``min_speed`` [L/s] when given. ``first`` is then moved back to the last row whose speed is below
    ``low`` = hysteresis x high (the start of the acceleration). ``last`` is found the same way from
    the end (the last such run above high, moved forward while above low: the end of the braking).
    positions (N, M) [L], when given: only standing still is cut, i.e. samples within ``radius`` x the
    demo's extent (bounding-box diagonal) of its first (at the start) or last point (at the end); a
    slow but travelling approach to the attractor is kept, so that the trimmed demo still ends there.
    A still part shorter than ``min_still`` samples is kept (a demo that sets off at once, as LASA's
    strokes do, loses nothing). A demo that never exceeds ``high`` is kept whole: (0, N - 1).
    """
    v = np.asarray(velocities, dtype=float)
    if v.ndim != 2 or v.shape[0] < 1:
        raise ValueError(f"still_bounds: velocities must have shape (N, M), got {v.shape}")
    if not 0 < hysteresis <= 1:
        raise ValueError(f"still_bounds: hysteresis is {hysteresis}, expected in (0, 1] (low = hysteresis x high)")
    if int(window) != window or window < 1:
        raise ValueError(f"still_bounds: window is {window!r}, expected an integer >= 1 [samples]")
    w = min(int(window), len(v))
    if w > 1:  # the velocity (not its norm) averaged: zero-mean noise cancels, a walk does not
        padded = np.pad(v, ((w // 2, w - 1 - w // 2), (0, 0)), mode="edge")
        v = np.column_stack([np.convolve(padded[:, j], np.full(w, 1.0 / w), mode="valid") for j in range(v.shape[1])])
    speed = np.linalg.norm(v, axis=1)
    if min_speed is not None:
        if not np.isfinite(min_speed) or min_speed <= 0:
            raise ValueError(f"still_bounds: min_speed is {min_speed}, expected > 0 [L/s]")
        high = float(min_speed)
    else:
        if not np.isfinite(threshold) or not 0 < threshold < 1:
            raise ValueError(f"still_bounds: threshold is {threshold}, expected in (0, 1) (a fraction of the "
                             "demo's 95th-percentile speed)")
        high = threshold * float(np.percentile(speed, TRIM_REFERENCE_PERCENTILE))
    low = hysteresis * high
    # moving: above high for `window` samples in a row (an edge artefact or a spike is shorter)
    run = max(1, min(w, len(speed)))
    sustained = np.convolve((speed > high).astype(float), np.ones(run), mode="valid") >= run - 0.5
    starts = np.flatnonzero(sustained)
    if high <= 0 or starts.size == 0:
        return 0, len(speed) - 1
    first, last = int(starts[0]), int(starts[-1]) + run - 1
    while first > 0 and speed[first - 1] > low:
        first -= 1
    while last < len(speed) - 1 and speed[last + 1] > low:
        last += 1
    if positions is not None:
        x = np.asarray(positions, dtype=float)
        if x.shape != v.shape:
            raise ValueError(f"still_bounds: positions has shape {x.shape}, velocities {v.shape}: they must match")
        r = radius * float(np.linalg.norm(x.max(0) - x.min(0)))
        away = np.flatnonzero(np.linalg.norm(x[:first] - x[0], axis=1) > r)
        if away.size:
            first = int(away[0]) - 1
        away = np.flatnonzero(np.linalg.norm(x[last + 1:] - x[-1], axis=1) > r)
        if away.size:
            last = last + 1 + int(away[-1]) + 1
    if first < min_still:
        first = 0
    if len(speed) - 1 - last < min_still:
        last = len(speed) - 1
    return first, last


def trim_still(positions: Demos, dt: float | Sequence[float] | None = None, *, velocities: Demos | None = None,
               threshold: float = TRIM_THRESHOLD, hysteresis: float = TRIM_HYSTERESIS,
               min_speed: float | None = None, window: int = TRIM_SPEED_WINDOW, radius: float = TRIM_RADIUS,
               min_still: int = TRIM_MIN_STILL, return_bounds: bool = False):
    """Demonstrations without their standing-still start and end (see still_bounds for the rule).

    velocities: (N_i, M) [L/s] like positions; when None they are estimated with dt
    (estimate_velocities). Returns the trimmed positions (an array for an array, a list for a
    sequence); with return_bounds, (positions, [(first, last)] per demo) to cut other arrays alike.
    Pauses in the middle of a demo are kept.
    """
    pos_list, single = _as_list(positions, "positions")
    checked, vel = validate_demonstrations(pos_list, None if velocities is None else
                                           ([velocities] if isinstance(velocities, np.ndarray) else velocities))
    if vel is None:
        if dt is None:
            raise ValueError("trim_still: give velocities, or dt [s] to estimate them from the positions")
        vel = estimate_velocities(checked, dt, zero_final_velocity=False)
    bounds = [still_bounds(v, p, threshold=threshold, hysteresis=hysteresis, min_speed=min_speed, window=window,
                           radius=radius, min_still=min_still) for p, v in zip(checked, vel)]
    out = [p[a:b + 1].copy() for p, (a, b) in zip(checked, bounds)]
    result = out[0] if single else out
    return (result, bounds) if return_bounds else result


def check_jumps(positions: Demos, *, factor: float = JUMP_FACTOR, extent: float = JUMP_EXTENT,
                where: str = "fit_lpvds") -> list[tuple[int, int, float]]:
    """Warn (DemonstrationWarning) about jumps in position: a step longer than ``factor`` x the
    demo's median step and ``extent`` x its extent (bounding-box diagonal), as where several
    demonstrations were stacked into one array. Returns [(demo, row, step length [L])] of the
    jumps found (row: the first point after the jump)."""
    pos_list, _ = _as_list(positions, "positions")
    found = []
    for i, p in enumerate(pos_list):
        a = np.asarray(p, dtype=float)
        if a.ndim != 2 or len(a) < 3:
            continue
        steps = np.linalg.norm(np.diff(a, axis=0), axis=1)
        size = float(np.linalg.norm(a.max(0) - a.min(0)))
        limit = max(factor * float(np.median(steps)), extent * size)
        rows = np.flatnonzero((steps > limit) & (steps > 0))
        for r in rows:
            found.append((i, int(r) + 1, float(steps[r])))
        if rows.size:
            listed = ", ".join(f"{steps[r]:.4g} between rows {r} and {r + 1}" for r in rows[:5])
            warnings.warn(f"{where}: demo {i} jumps {rows.size} time(s) in position ({listed}; the median step is "
                          f"{np.median(steps):.3g}): several demonstrations stacked into one array? Pass them as a "
                          "list of (N_i, M) arrays", DemonstrationWarning, stacklevel=3)
    return found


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


def align_to_attractor(positions: Demos, attractor=None, *, tolerance: float | None = None,
                       where: str = "align_to_attractor") -> tuple[np.ndarray | list[np.ndarray], np.ndarray]:
    """Shift each demonstration so that it ends exactly at the attractor.

    attractor: (M,) [L]; default the mean of the demonstrations' final points, as ds-opt's
    preprocessing (processDataStructure) computes it. Each demo is translated by
    attractor - (its last point); velocities are unchanged by a translation.
    tolerance: a demo shifted by more than this [L] gets a DemonstrationWarning naming it and the
    shift; default 2 % of the demonstrations' extent (their joint bounding-box diagonal).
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
    size = float(np.linalg.norm(np.vstack(checked).max(0) - np.vstack(checked).min(0)))
    limit = SHIFT_TOLERANCE * size if tolerance is None else float(tolerance)
    shifts = [float(np.linalg.norm(target - a[-1])) for a in checked]
    moved = [(i, d) for i, d in enumerate(shifts) if d > limit]
    if moved:
        listed = ", ".join(f"demo {i} by {d:.4g}" for i, d in moved)
        warnings.warn(f"{where}: demonstrations shifted to end at the attractor {np.round(target, 6)} by more than "
                      f"{limit:.3g} [L]: {listed}. Do they end at the same place? (give the attractor, "
                      "align_ends=False, or tolerance)", DemonstrationWarning, stacklevel=3)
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
    if a.shape[1] > MAX_LEARN_M and a.shape[0] <= MAX_LEARN_M:
        raise ValueError(f"demo {i}: {field} has shape {a.shape}, i.e. M = {a.shape[1]} coordinates per point "
                         f"(at most {MAX_LEARN_M}): transposed? Points are rows, (N, M); pass its .T, shape "
                         f"{a.shape[::-1]}")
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
