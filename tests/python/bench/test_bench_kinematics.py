"""`dshumanoid bench kinematics --json` runs and reports what it promises (no timing assertions)."""
import json
import math
import shutil
import subprocess
import sys


def test_bench_kinematics_json():
    proc = subprocess.run([sys.executable, "-m", "dshumanoid", "bench", "kinematics", "--json", "--samples", "20"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for key in ("ours_py_fk", "pin_py_fk", "ours_cpp_fk", "ours_py_fk_jac", "pin_py_fk_jac", "ours_cpp_fk_jac"):
        stats = result[key]
        assert stats["n"] == 20
        assert 0 < stats["median_us"] <= stats["p95_us"]
    for key in ("ratio_py_fk", "ratio_py_fk_jac", "ratio_cpp_vs_pin_py_fk_jac"):
        assert math.isfinite(result[key]) and result[key] > 0
    # Pinocchio's C++ library is compiled against on demand; when that cannot work the report says why.
    if "pin_cpp" in result:
        assert result["pin_cpp"]["unavailable"].strip()
    else:
        assert result["pin_cpp_fk_jac"]["n"] == 20 and result["ratio_cpp_fk_jac"] > 0


def test_console_script_is_installed():
    exe = shutil.which("dshumanoid") or shutil.which("dshumanoid", path=str(__import__("pathlib").Path(sys.executable).parent))
    assert exe, "the dshumanoid console script is not on PATH next to the interpreter"
    proc = subprocess.run([exe, "list"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "kinematics" in proc.stdout and "model" in proc.stdout
