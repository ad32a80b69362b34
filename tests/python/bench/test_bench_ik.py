"""`dshumanoid bench ik --json` runs, and both IK implementations reach the targets (no timing assertions)."""
import json
import subprocess
import sys

import pytest

pytest.importorskip("pink", reason="pin-pink is a benchmark/test dependency: install .[test]")
pytest.importorskip("qpsolvers", reason="qpsolvers is a benchmark/test dependency: install .[test]")


def test_bench_ik_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "ik", "--json", "--samples", "5"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    for key in ("ours_cpp_qp", "ours_cpp_qp_warm", "ours_cpp_qp_full", "ours_qp", "daqp_qp", "quadprog_qp", "ours_ik",
                "pink_ik"):
        assert 0 < r[key]["median_us"] <= r[key]["p95_us"]
    assert r["max_abs_diff_qp_vs_daqp"] < 1e-5
    assert r["ours_max_hand_error"] < 1e-6 and r["pink_max_hand_error"] < 1e-3
    t = r["ik_threads"]  # 1 vs 2 threads: measured, not asserted beyond being a measurement
    assert t["one_thread_solves_per_s"] > 0 and t["two_threads_solves_per_s"] > 0
    assert t["ratio_two_vs_one_thread"] == pytest.approx(t["two_threads_solves_per_s"] / t["one_thread_solves_per_s"])
    assert len(t["all_rounds_solves_per_s"]["one"]) == t["rounds"] == len(t["all_rounds_solves_per_s"]["two"])
