"""`dshumanoid bench lpvds --json` on two LASA shapes runs and reports the protocol's numbers (no timing assertions)."""
import json
import subprocess
import sys

import pytest

pytest.importorskip("cvxpy", reason="cvxpy is a benchmark/test dependency: install .[test]")


def test_bench_lpvds_json(lasa_dir):
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "lpvds", "--json", "--samples", "2",
                           "--data", str(lasa_dir)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert [row["shape"] for row in r["rows"]] == ["Angle", "BendedLine"]
    s = r["summary"]
    assert s["stable_fraction"] == 1.0 and s["converged_fraction"] == 1.0
    for key in ("train_rmse", "test_rmse", "train_e_dot", "test_e_dot", "train_dtwd", "test_dtwd", "fit_s", "full_res_s"):
        assert s[key] > 0, key
    assert abs(s["max_rel_objective_diff"]) < 0.01
    for row in r["rows"]:
        assert row["K"] >= 2 and row["max_margin"] < 0


def test_bench_lpvds_missing_data_is_named(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "lpvds", "--samples", "1",
                           "--data", str(tmp_path / "nowhere")], capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert "nowhere" in proc.stderr
