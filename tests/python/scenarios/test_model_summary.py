"""`dshumanoid run model` (the README demo until the simulation lands)."""
import json
import subprocess
import sys

import numpy as np


def test_run_model_writes_summary_and_plot(tmp_path):
    out = tmp_path / "model"
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "run", "model", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "32 joints + 6 floating base" in proc.stdout
    assert "total mass 33.06" in proc.stdout
    assert f"wrote {out / 'standing_frames.png'}" in proc.stdout
    png = (out / "standing_frames.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    summary = json.loads((out / "model_summary.json").read_text())
    assert summary["nq"] == 39 and summary["nv"] == 38 and len(summary["joint_table"]) == 32
    feet = np.array([summary["standing_frames_m"][f] for f in ("l_sole", "r_sole")])
    assert np.all(np.abs(feet[:, 2]) < 1e-3)
    for joint in summary["joint_table"]:
        assert joint["lower_deg"] <= joint["standing_deg"] <= joint["upper_deg"], joint


def test_unknown_scenario_is_named(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "run", "nosuch"], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert proc.returncode != 0
    assert "unknown scenario 'nosuch'" in proc.stderr and "model" in proc.stderr
