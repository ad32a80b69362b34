"""`dshumanoid bench scenario-grasp --json` runs and reports what it promises (no timing assertions).

--samples is the number of simulated seconds; the benchmark runs through the command line as a
user calls it (`python -m dshumanoid bench ...`)."""
import json
import subprocess
import sys


def test_bench_scenario_grasp_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "scenario-grasp", "--json", "--samples", "3"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["benchmark"] == "scenario-grasp" and r["simulated_s"] == 3.0
    assert r["ticks"] == 600
    for key in ("wall_s", "real_time_factor", "real_time_factor_simulation_only", "real_time_factor_controller_only",
                "controller_share_of_wall", "speedup_vs_paper_tick", "real_time_factor_dict_glue",
                "glue_us_per_tick_dict"):
        assert r[key] > 0, key
    s = r["tick"]
    assert 0 < s["median_ms"] <= s["p95_ms"] <= s["max_ms"] and s["mean_ms"] > 0
    assert r["tick_with_feasibility_check"]["n"] + r["tick_without_feasibility_check"]["n"] == 600
    assert r["tick"]["n"] == 600
    assert r["glue"].startswith("flat") and isinstance(r["glue_us_per_tick"], float)
    assert set(r["parts"]) == {"validate", "estimate", "feasibility", "supervise", "behaviours", "ik", "gate", "command"}
    for part, s in r["parts"].items():
        assert s["n"] == 600 and s["mean_ms"] > 0 and s["max_ms"] > 0, part
    # each stage has its own clock inside the tick: together no more than the tick
    assert 0 < sum(r["parts_share_of_tick_time"].values()) <= 1.0 + 1e-9
    assert r["paper_tick_ms"] == [6.0, 7.0] and r["goal_tick_ms"] == 0.2 and r["goal_real_time_factor"] == 4.0
    assert isinstance(r["goal_tick_met"], bool) and isinstance(r["goal_real_time_factor_met"], bool)
