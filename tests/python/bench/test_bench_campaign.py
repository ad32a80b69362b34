"""`dshumanoid bench campaign --json` runs and reports what it promises (no timing assertions):
the same trials with 1 and 2 workers on one local Ray cluster, the same rows from both."""
import json
import subprocess
import sys

import pytest


def test_bench_campaign_json():
    pytest.importorskip("ray", reason="the campaign extra: pip install 'dshumanoid[campaign]'")
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "campaign", "--json", "--samples", "2"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert r["benchmark"] == "campaign" and r["trials"] == 2 and r["goal_speedup"] == 1.7
    for key in ("one_worker", "two_workers"):
        run = r[key]
        assert run["wall_s"] > 0 and run["trials_per_s"] > 0 and run["trial_cpu_s_mean"] > 0, run
    assert r["speedup"] == pytest.approx(r["two_workers"]["trials_per_s"] / r["one_worker"]["trials_per_s"])
    assert r["same_rows"] is True           # deterministic trials: 1 or 2 workers, the same results
    assert isinstance(r["goal_met"], bool) and len(r["machine_speedup"]) == 2
