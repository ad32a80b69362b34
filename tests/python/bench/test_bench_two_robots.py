"""`dshumanoid bench two-robots --json` runs and reports what it promises (no timing assertions): a world of two
iCubs stepping in place, each on its own controller, against the same world with one."""
import json
import subprocess
import sys


def test_bench_two_robots_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "two-robots", "--json", "--samples", "2"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["benchmark"] == "two-robots" and r["simulated_s"] == 2.0
    one, two = r["one_robot"], r["two_robots"]
    assert one["robots"] == 1 and two["robots"] == 2
    assert set(two["walk_state"]) == {"a", "b"} and all(s == "walk" for s in two["walk_state"].values()), two
    assert not any(two["fell"].values()) and not any(one["fell"].values())
    for s in (one, two):
        assert s["ticks"] == 400 and s["real_time_factor"] > 0
        # the loop is MuJoCo plus the controllers: never faster than MuJoCo alone
        assert s["real_time_factor"] < s["real_time_factor_physics_only"]
    assert {"controller_a", "controller_b"} <= set(two) and "controller_b" not in one
    for k in ("controller_a", "controller_b"):
        assert 0 < two[k]["mean_ms"] <= two[k]["max_ms"]
    assert r["ratio_to_one_robot"] == two["real_time_factor"] / one["real_time_factor"]
    assert r["goal_real_time_factor"] == 2.0 and isinstance(r["goal_real_time_factor_met"], bool)


def test_bench_two_robots_rejects_too_short_a_run():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "two-robots", "--samples", "1"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0 and "must be >= 2 for the two-robots benchmark, got 1" in proc.stderr
