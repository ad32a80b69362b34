"""Benchmarks (`dshumanoid bench <name>`): ratios against a reference run in the same process."""
from __future__ import annotations

import time

import numpy as np


def stats_us(samples) -> dict:
    """median / p95 / mean of per-call times given in microseconds."""
    a = np.asarray(samples, dtype=float)
    return {"median_us": float(np.median(a)), "p95_us": float(np.percentile(a, 95)),
            "mean_us": float(a.mean()), "n": int(a.size)}


def time_call(fn, repeats: int) -> float:
    """Mean time of fn() over `repeats` back-to-back calls [us]."""
    t0 = time.perf_counter_ns()
    for _ in range(repeats):
        fn()
    return (time.perf_counter_ns() - t0) / repeats / 1e3
