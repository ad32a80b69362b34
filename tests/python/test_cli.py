"""The command line: usage errors exit 2 with one line naming the argument, failed runs exit 1
with one line (no traceback), --version (issue 12, CLI part); the grasp options and campaigns
(issue 13)."""
import subprocess
import sys

import pytest

import dshumanoid
from dshumanoid import cli


def run(*args):
    p = subprocess.run([sys.executable, "-m", "dshumanoid", *args], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.parametrize("args,message", [
    (["bench", "kinematics", "--samples", "-1"], r"argument --samples: expected a whole number >= 1, got -1"),
    (["bench", "kinematics", "--samples", "0"], r"argument --samples: expected a whole number >= 1, got 0"),
    (["bench", "ik", "--seed", "1.5"], r"argument --seed: expected a whole number >= 0, got '1.5'"),
    (["bench", "ds", "--data", "foo"], r"argument --data: no folder 'foo'"),
    (["bench", "lpvds", "--data", "/nonexistent"], r"argument --data: no folder '/nonexistent'"),
    (["bench", "kinematics", "--data", "."], r"--data is for the lpvds benchmark, not 'kinematics'"),
    (["run", "model", "--model", "iCubFoo"], r"unknown --model 'iCubFoo'; icub-models has: .*iCubGazeboV2_5"),
    (["bench", "nope"], r"unknown benchmark 'nope'; available: kinematics"),
    (["run", "nope"], r"unknown scenario 'nope'; available: grasp, model"),
    (["run", "grasp", "--mass", "0"], r"argument --mass: expected a number > 0 and <= 50 \[kg\], got '0'"),
    (["run", "grasp", "--position", "0.5,0.5"], r"position: the box at \(0.5, 0.5\) m .* is not on the table top"),
    (["run", "model", "--no-video"], r"--no-video is for the grasp scenario, not 'model'"),
    (["campaign", "nope"], r"unknown campaign 'nope'; available: grasp"),
    (["campaign", "grasp", "--trials", "0"], r"argument --trials: expected a whole number >= 1, got 0"),
    (["campaign", "grasp", "--backend", "local", "--address", "auto"], r"--address is for the ray backend"),
])
def test_usage_errors_exit_2_with_one_line(args, message):
    import re
    with pytest.raises(SystemExit) as e:
        cli.main(args)
    assert e.value.code == 2
    code, out, err = run(*args)
    assert code == 2 and "Traceback" not in err, err
    assert re.search(message, err.strip().splitlines()[-1]), err


def test_a_failed_run_is_one_line_exit_1(tmp_path):
    code, out, err = run("bench", "lpvds", "--data", str(tmp_path), "--samples", "1")
    assert code == 1 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith("dshumanoid: error: FileNotFoundError: LASA dataset: no motion"), err
    assert "holds no .mat file" in err


def test_version():
    code, out, _ = run("--version")
    assert code == 0 and out.strip() == f"dshumanoid {dshumanoid.__version__}"


@pytest.mark.parametrize("scenario,message", [
    ("grasp", r"--viewer needs a display: neither DISPLAY nor WAYLAND_DISPLAY is set"),
    ("model", r"--viewer: scenario 'model' does not simulate"),
])
def test_viewer_without_a_display_or_a_simulation_is_a_usage_error(scenario, message, monkeypatch, capsys):
    import re
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(SystemExit) as e:
        cli.main(["run", scenario, "--viewer"])
    assert e.value.code == 2
    assert re.search(message, capsys.readouterr().err.strip().splitlines()[-1])


def test_a_benchmark_missing_its_reference_names_the_bench_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pinocchio", None)  # as if pin were not installed
    assert cli.main(["bench", "kinematics", "--samples", "2"]) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("dshumanoid: error: ModuleNotFoundError:") and "pinocchio" in last, last
    assert "pip install 'dshumanoid[bench]'" in last, last
