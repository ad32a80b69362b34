"""`dshumanoid bench walking --json` runs and reports what it promises (no timing assertions).

--samples is the number of simulated seconds; run through the command line as a user calls it."""
import json
import subprocess
import sys


def test_bench_walking_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "walking", "--json", "--samples", "3"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["benchmark"] == "walking" and r["simulated_s"] == 3.0
    assert r["ticks"] == 600 and r["tick"]["n"] == 600
    # the walk starts at 0.5 s and is still ramping down at 3 s: most ticks walk
    assert 300 < r["walking_ticks"] <= 600 and r["walking_tick"]["n"] == r["walking_ticks"]
    assert not r["fell"]
    for key in ("wall_s", "real_time_factor", "real_time_factor_simulation_only", "real_time_factor_controller_only",
                "controller_share_of_wall"):
        assert r[key] > 0, key
    # the loop is MuJoCo plus the controller: never faster than MuJoCo alone
    assert r["real_time_factor"] < r["real_time_factor_simulation_only"]
    for s in (r["tick"], r["walking_tick"]):
        assert 0 < s["median_ms"] <= s["p95_ms"] <= s["max_ms"] and s["mean_ms"] > 0
    assert set(r["parts"]) == {"validate", "estimate", "feasibility", "supervise", "behaviours", "ik", "gate", "command"}
    for part, s in r["parts"].items():
        assert s["n"] == r["walking_ticks"] and s["max_ms"] > 0, part
    assert r["goal_tick_ms"] == 0.3 and r["goal_tick_p95_ms"] == 0.5 and r["goal_real_time_factor"] == 4.0
    for key in ("goal_tick_met", "goal_tick_mean_met", "goal_real_time_factor_met"):
        assert isinstance(r[key], bool), key


def test_bench_walking_rejects_a_run_too_short():
    proc = subprocess.run([sys.executable, "-c", "from dshumanoid.bench import walking; walking.run(samples=0)"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert "samples (simulated seconds) must be >= 1 for the walking benchmark, got 0" in proc.stderr
