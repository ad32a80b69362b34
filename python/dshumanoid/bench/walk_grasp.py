"""`dshumanoid bench walk-grasp`: the controller tick with walking and grasping both active (issue 15), timed in
the follow-person scenario (scenarios.follow_person, no video): a person hands the iCub a box and leads it by
the box; the ticks where the robot walks while it holds the box (Manipulation hold x Locomotion walk: estimate,
grasp behaviour with force tracking, guided walk source, time projection, task set, IK, collision) against the
same run's standing ticks (reaching, squeezing, lifting, holding: the reference in the same process).
`samples`: simulated seconds (default 30; the person leads 0.6 m ahead then 0.4 m to the left from ~7 s).

Reported: the tick (GraspController::step on C++'s steady clock) over the walk-and-hold ticks and the standing
ticks, their ratio, and the run's real-time factor (MuJoCo, the controller and the scenario's logging).
Goal (issue 15): the walk-and-hold tick p95 <= 0.5 ms.
"""
from __future__ import annotations

import json
import platform
import time

import numpy as np

from .scenario_grasp import _stats_ms

GOAL_TICK_P95_MS = 0.5
PATH = ((0.0, 0.0), (0.6, 0.0), (0.6, 0.4))


def run(samples: int = 30, seed: int = 0) -> dict:
    """samples: simulated seconds (>= 12: the lead starts at ~7 s). seed: unused (deterministic), kept for the CLI."""
    from .. import models
    from ..scenarios import follow_person

    duration = float(samples)
    if not duration >= 12.0:
        raise ValueError(f"samples (simulated seconds) must be >= 12 for the walk-grasp benchmark, got {samples!r}")
    wall0 = time.perf_counter()
    log, m = follow_person.run(points=PATH, duration=duration)
    wall = time.perf_counter() - wall0
    tick = np.asarray(log.tick_s)
    phase, loco = np.asarray(log.phase), np.asarray(log.locomotion)
    both = (phase == "hold") & (loco == "walk")
    standing = loco == "stand"        # reaching, squeezing, lifting, holding: the grasp without the walk
    r = {
        "benchmark": "walk-grasp", "robot": models.load_icub().name, "machine": platform.machine(),
        "python": platform.python_version(), "seed": seed, "simulated_s": duration, "ticks": int(len(tick)),
        "walk_and_hold_ticks": int(both.sum()), "standing_ticks": int(standing.sum()),
        "wall_s": wall, "real_time_factor": duration / wall,
        "walk_and_hold_tick": _stats_ms(tick[both]) if both.any() else None,
        "standing_tick": _stats_ms(tick[standing]) if standing.any() else None,
        "scenario_success": bool(m["success"]), "fell": bool(m["fell"]),
        "goal_tick_p95_ms": GOAL_TICK_P95_MS,
    }
    if r["walk_and_hold_tick"] and r["standing_tick"]:
        r["ratio_mean_to_standing"] = r["walk_and_hold_tick"]["mean_ms"] / r["standing_tick"]["mean_ms"]
    r["goal_tick_met"] = bool(r["walk_and_hold_tick"]) and r["walk_and_hold_tick"]["p95_ms"] <= GOAL_TICK_P95_MS
    return r


def format_table(r: dict) -> str:
    lines = [f"walk-grasp benchmark: {r['robot']}, {r['simulated_s']:.1f} s simulated of follow-person ({r['ticks']} "
             f"controller ticks, {r['walk_and_hold_ticks']} walking while holding, {r['standing_ticks']} standing: reaching, "
             f"squeezing, lifting, holding), no video, one core; scenario success {r['scenario_success']}, fell {r['fell']}",
             f"whole loop (MuJoCo + controller + the scenario's logging): {r['wall_s']:.2f} s wall, real-time factor "
             f"{r['real_time_factor']:.2f}x",
             f"{'controller tick':<40}{'median ms':>10}{'p95 ms':>10}{'mean ms':>10}{'max ms':>10}"]
    for label, key in (("  walking and holding", "walk_and_hold_tick"), ("  standing (reach, grasp, hold)", "standing_tick")):
        s = r[key]
        if s:
            lines.append(f"{label:<40}{s['median_ms']:10.3f}{s['p95_ms']:10.3f}{s['mean_ms']:10.3f}{s['max_ms']:10.3f}")
    if "ratio_mean_to_standing" in r:
        lines.append(f"walking and holding / standing (mean): {r['ratio_mean_to_standing']:.2f}x")
    lines.append(f"goal: walking-and-holding tick p95 <= {r['goal_tick_p95_ms']} ms "
                 f"{'met' if r['goal_tick_met'] else 'NOT met'}")
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 30, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main("--json" in sys.argv))
