"""The walking-quality runs of issue 14 at full length in MuJoCo (the tests run shorter versions):
`python scripts/walk_quality.py [CASE ...] [--out DIR]` with CASE among in-place-60s, forward-0.3,
forward-0.4, sideways-0.15, turn-1, pull-15N (default: all). Prints one line per case, read from the
physics (MuJoCo's base pose, the floor's contact forces), and writes DIR/walk_quality.json (default
out/walk_quality). The numbers are in docs/walking.md, "The walk behaviour"."""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from dshumanoid.scenarios import walk

FORWARD_M = 10.0  # the distance for the forward speed error


def base_speed(log, t0: float, t1: float, axis: int) -> float:
    """Mean speed of MuJoCo's base along a world axis between t0 and t1 [m/s]."""
    t, b = np.asarray(log.t), np.asarray(log.base)
    i, j = np.searchsorted(t, t0), min(np.searchsorted(t, t1), len(t) - 1)
    return float((b[j, axis] - b[i, axis]) / (t[j] - t[i])) if j > i else math.nan


def forward(v: float) -> dict:
    # 2 s to start, the first-order approach (4 s settle), then 10 m at v
    settle, start = 4.0, 2.0
    duration = start + settle + FORWARD_M / v + 1.0
    log, m = walk.run(duration, commands=((0.5, (0.0, 0.0, 0.0)), (start, (v, 0.0, 0.0))),
                      walk_speed_limits=np.array([max(0.3, v), 0.3, 1.0]))
    return {**m, "requested_mps": v, "travel_after_settle_m": float(np.asarray(log.base)[-1, 0] -
                                                                     np.asarray(log.base)[np.searchsorted(log.t, start + settle), 0])}


def in_place() -> dict:
    log, m = walk.run(60.5, commands=((0.5, (0.0, 0.0, 0.0)),))
    return {**m, "drift_m": m["distance_m"]}


def sideways(v: float = 0.15) -> dict:
    log, m = walk.run(14.0, commands=((0.5, (0.0, 0.0, 0.0)), (2.0, (0.0, v, 0.0)), (12.0, None)))
    return {**m, "requested_mps": v, "lateral_speed_6_12_s_mps": base_speed(log, 6.0, 12.0, 1)}


def turn(w: float = 1.0) -> dict:
    log, m = walk.run(16.0, commands=((0.5, (0.0, 0.0, 0.0)), (2.0, (0.0, 0.0, w)), (10.0, None)))
    h = np.unwrap(np.asarray(log.heading))
    t = np.asarray(log.t)
    i, j = np.searchsorted(t, 5.0), np.searchsorted(t, 10.0)
    return {**m, "requested_radps": w, "yaw_rate_5_10_s_radps": float((h[j] - h[i]) / (t[j] - t[i]))}


def pull(force: float = 15.0, start: float = 4.0, duration: float = 3.0) -> dict:
    total = start + duration + 6.0
    log, m = walk.run(total, commands=((0.5, (0.0, 0.0, 0.0)),), pushes=((start, (force, 0.0, 0.0), duration),))
    t, b = np.asarray(log.t), np.asarray(log.base)
    i0, i1 = np.searchsorted(t, start), min(np.searchsorted(t, start + duration), len(t) - 1)
    last = t >= t[-1] - 2.0
    return {**m, "force_N": force, "travel_during_pull_m": float(b[i1, 0] - b[i0, 0]),
            "travel_after_pull_m": float(b[-1, 0] - b[i1, 0]),
            "base_speed_last_2_s_mps": float(np.linalg.norm(b[last][-1, :2] - b[last][0, :2]) / 2.0)}


CASES = {"in-place-60s": in_place, "forward-0.3": lambda: forward(0.3), "forward-0.4": lambda: forward(0.4),
         "sideways-0.15": sideways, "turn-1": turn, "pull-15N": pull}
SHOWN = ("fell", "duration_s", "steps", "travel_m", "turned_rad", "max_tilt_rad", "mean_speed_mps", "rms_speed_error_mps",
         "drift_m", "travel_after_settle_m", "lateral_speed_6_12_s_mps", "yaw_rate_5_10_s_radps", "travel_during_pull_m",
         "travel_after_pull_m", "base_speed_last_2_s_mps")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", help=f"any of {', '.join(CASES)} (default: all)")
    ap.add_argument("--out", default="out/walk_quality")
    a = ap.parse_args(argv)
    unknown = [c for c in a.cases if c not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}")
    results = {}
    for name in a.cases or list(CASES):
        r = CASES[name]()
        results[name] = {k: r[k] for k in SHOWN if k in r}
        print(name, json.dumps(results[name]))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "walk_quality.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
