"""The follow-person campaign (issue 15): `dshumanoid run follow-person` over seeded paths of the person: 3 m
with two 90-degree turns, each turn left or right, the first two legs 0.5-1.25 m (the third the rest, 0.5-2 m),
the person walking at 0.08-0.12 m/s. Parameters (one Parquet column each): leg1_m, leg2_m, turn1, turn2 (+1
left, -1 right), speed_mps. Metrics (from MuJoCo): success (handed over, no fall, no drop, held at the end,
followed >= 0.8 of the path with a mean lag <= 1 s), failure_mode, fell, box_dropped, box_held_at_end,
progress_m, lag_s, lag_max_s, max_tilt_rad, max_pull_N, final_path_error_m, real_time_factor.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..scenarios import follow_person as scenario
from .runner import Campaign

PATH_M = 3.0
METRICS = ("success", "failure_mode", "fell", "box_dropped", "box_held_at_end", "progress_m", "lag_s", "lag_max_s",
           "max_tilt_rad", "max_pull_N", "final_path_error_m", "duration_s", "real_time_factor")
TIMING = ("real_time_factor",)


def draw(seed: int) -> dict:
    """The parameters of trial `seed` (module docstring)."""
    rng = np.random.default_rng(seed)
    return {"leg1_m": float(rng.uniform(0.5, 1.25)), "leg2_m": float(rng.uniform(0.5, 1.25)),
            "turn1": int(rng.choice((-1, 1))), "turn2": int(rng.choice((-1, 1))),
            "speed_mps": float(rng.uniform(0.08, 0.12))}


def path_points(params: dict) -> tuple[tuple[float, float], ...]:
    """The person's path (robot frame at the lead's start: x ahead, y left) [m]."""
    legs = (params["leg1_m"], params["leg2_m"], PATH_M - params["leg1_m"] - params["leg2_m"])
    heading, p, pts = 0.0, np.zeros(2), [(0.0, 0.0)]
    for k, length in enumerate(legs):
        p = p + length * np.array([math.cos(heading), math.sin(heading)])
        pts.append((float(p[0]), float(p[1])))
        if k < 2:
            heading += params[f"turn{k + 1}"] * math.pi / 2
    return tuple(pts)


def trial(params: dict, *, duration: float | None = None) -> dict:
    """One follow-person run (default duration: the scenario's, the path at the person's speed and 18 s)."""
    from ..sim.world import SimulationError

    try:
        _, m = scenario.run(points=path_points(params), speed=params["speed_mps"], duration=duration)
    except SimulationError as e:
        return {"success": False, "failure_mode": "diverged", "fell": False, "diverged": str(e)}
    row = {k: m[k] for k in METRICS}
    row["failure_mode"] = row["failure_mode"] or ""
    return row


def make_campaign(duration: float | None = None) -> Campaign:
    """The follow-person campaign; duration: each trial's simulated seconds (None: the scenario's default)."""
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    return Campaign(name="follow-person", draw=draw, trial=functools.partial(trial, duration=duration),
                    settings={"duration_s": -1.0 if duration is None else float(duration)},
                    timing=TIMING, plot_pairs=(("leg1_m", "leg2_m"), ("speed_mps", "turn1")))
