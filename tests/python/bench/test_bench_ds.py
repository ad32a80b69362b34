"""`dshumanoid bench ds --json` runs and reports both implementations agreeing (no timing assertions)."""
import json
import subprocess
import sys


def test_bench_ds_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "ds", "--json", "--samples", "200"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["agree"] and r["max_rel_diff_M2"] < 1e-12 and r["max_rel_diff_M3"] < 1e-12
    for M in (2, 3):
        for key in (f"ours_batch_M{M}", f"numpy_batch_M{M}", f"ours_single_M{M}", f"numpy_single_M{M}"):
            assert 0 < r[key]["median_us"] <= r[key]["p95_us"]
    assert r["grasp_step"]["grasp_tick_cpp"]["median_us"] > 0
