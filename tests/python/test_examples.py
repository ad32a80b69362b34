"""The scripts in examples/ run as a user runs them (own process, any working folder) and print the
results they claim (each also asserts its own outcome, so a wrong result is a non-zero exit)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
EXPECTED = {
    "kinematics_and_ik.py": r"IK converged in \d+ iterations; hand error 0\.\d+ mm",
    "grasp_ds_moving_box.py": r"tau_x = 1\.000, hands \d+\.\d+ mm from the moving grasp points",
    "learned_navigation_ds.py": r"largest eigenvalue of A_k' P \+ P A_k: -[\d.e-]+ \(< 0: stable\)",
}


def test_every_example_is_checked_and_listed():
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert scripts == sorted(EXPECTED), "an example without an expected output (or the reverse)"
    listing = (EXAMPLES / "README.md").read_text()
    assert all(f"`{s}`" in listing for s in scripts), "an example missing from examples/README.md"


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_example_runs_and_prints_its_result(script, tmp_path):
    p = subprocess.run([sys.executable, str(EXAMPLES / script)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    assert re.search(EXPECTED[script], p.stdout), p.stdout
