"""`dshumanoid campaign`: usage errors exit 2 with one line, a run writes the Parquet file and the
plot and prints the summary, a missing ray is one line naming the extra."""
import re
import subprocess
import sys

import pytest

from dshumanoid import cli


def run(*args):
    p = subprocess.run([sys.executable, "-m", "dshumanoid", *args], capture_output=True, text=True, timeout=600)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.parametrize("args,message", [
    (["campaign", "nope"], r"unknown campaign 'nope'; available: grasp"),
    (["campaign", "grasp", "--trials", "0"], r"argument --trials: expected a whole number >= 1, got 0"),
    (["campaign", "grasp", "--seed", "x"], r"argument --seed: expected a whole number >= 0, got 'x'"),
    (["campaign", "grasp", "--workers", "0"], r"argument --workers: expected a whole number >= 1, got 0"),
    (["campaign", "grasp", "--backend", "dask"], r"argument --backend: invalid choice: 'dask'"),
    (["campaign", "grasp", "--backend", "local", "--address", "auto"],
     r"--address is for the ray backend, not --backend local"),
    (["campaign", "grasp", "--backend", "local", "--workers", "2"], r"--workers is for the ray backend"),
    (["campaign", "grasp", "--duration", "-3"], r"argument --duration: expected a number > 0"),
])
def test_usage_errors_exit_2_with_one_line(args, message, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(args)
    assert e.value.code == 2
    assert re.search(message, capsys.readouterr().err.strip().splitlines()[-1])


def test_a_local_campaign_writes_the_table_and_the_plot(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet", reason="the campaign extra")
    code, out, err = run("campaign", "grasp", "--trials", "2", "--seed", "3", "--backend", "local",
                         "--duration", "1", "--out", str(tmp_path))
    assert code == 0, err
    assert pq.read_table(tmp_path / "grasp.parquet").num_rows == 2
    assert (tmp_path / "grasp_success.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert re.search(r"^0/2 trials succeeded.*failures: .*fell: 0; trials with a NaN: 0$", out, re.M), out
    assert "2/2 trials" in err  # the progress bar


def test_a_missing_ray_is_one_line_naming_the_extra(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)
    assert cli.main(["campaign", "grasp", "--trials", "1", "--out", str(tmp_path), "--no-progress"]) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("dshumanoid: error: ModuleNotFoundError:") and "pip install 'dshumanoid[campaign]'" in last
