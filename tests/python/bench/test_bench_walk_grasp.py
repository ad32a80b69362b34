"""`dshumanoid bench walk-grasp --json` runs and reports what it promises (no timing assertions): the tick with
walking and holding both active, against standing, in the follow-person scenario."""
import json
import subprocess
import sys


def test_bench_walk_grasp_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "walk-grasp", "--json", "--samples", "14"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["benchmark"] == "walk-grasp" and r["simulated_s"] == 14.0
    assert r["ticks"] == 2800
    # the lead starts at ~7 s: the robot walks holding the box for several seconds, and grasped it standing
    assert r["walk_and_hold_ticks"] > 400 and r["walk_and_hold_tick"]["n"] == r["walk_and_hold_ticks"]
    assert r["standing_ticks"] > 50 and not r["fell"]
    for s in (r["walk_and_hold_tick"], r["standing_tick"]):
        assert 0 < s["median_ms"] <= s["p95_ms"] <= s["max_ms"] and s["mean_ms"] > 0
    assert r["ratio_mean_to_standing"] > 0 and r["real_time_factor"] > 0
    assert r["goal_tick_p95_ms"] == 0.5 and isinstance(r["goal_tick_met"], bool)


def test_bench_walk_grasp_rejects_too_short_a_run():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "walk-grasp", "--samples", "5"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0 and "must be >= 12 for the walk-grasp benchmark, got 5" in proc.stderr
