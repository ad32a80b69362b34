"""`dshumanoid learn` (issue 16): an LPV-DS fitted from demonstration files (CSV one demo per file or
with a demo column, NPZ), written as our YAML and the lpvDS-lib folder; bad input is a one-line
usage error (exit 2) naming the file, column, line/row or value. Demos are generated here: the
package's example walks (learn.example) and a heading that wraps at +-pi."""
import csv
import re
import subprocess
import sys

import numpy as np
import pytest

from dshumanoid import cli
from dshumanoid.ds import LpvDS
from dshumanoid.learn import load_demonstrations
from dshumanoid.learn.example import example_demonstrations

DT = 0.05  # [s]
END_HEADING = 3.6  # [rad], beyond pi: written wrapped to (-pi, pi]


def demos(dt=DT):
    """The three example walks to the origin, (N, 2) [m], subsampled to 51 samples each."""
    return [p[::4] for p in example_demonstrations(dt / 4)[0]]


def with_heading(positions):
    """(N, 3): x, y and a heading [rad] turning from 2.4-3.0 to END_HEADING, wrapped to (-pi, pi]."""
    out = []
    for p, h0 in zip(positions, (2.4, 2.8, 3.0)):
        s = np.linspace(0.0, 1.0, len(p))
        out.append(np.column_stack([p, h0 + (END_HEADING - h0) * s]))
    return out


def wrap(a):
    return np.angle(np.exp(1j * a))


def write_csv(path, rows, header=("x", "y"), labels=None):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(header) + (["demo"] if labels is not None else []))
        for n, row in enumerate(rows):
            w.writerow(list(row) + ([labels[n]] if labels is not None else []))
    return str(path)


def learn(*args):
    return cli.main(["learn", *map(str, args)])


def check_model(out, attractor, dt, starts, M):
    """model.yml and lpvds/ load, certified, with the attractor and dt; rollouts from the demo
    starts end at the attractor."""
    ds = LpvDS.load(out / "model.yml")
    assert ds.M == M and ds.stable
    np.testing.assert_allclose(ds.attractor, attractor, atol=1e-9)
    assert ds.dt == pytest.approx(dt)
    text = LpvDS.load(out / "lpvds")
    np.testing.assert_allclose(text.velocity(np.asarray(starts)), ds.velocity(np.asarray(starts)), rtol=1e-6, atol=1e-9)
    for x0 in starts:
        path = ds.rollout(x0, dt, 20000, 1e-3)
        assert np.linalg.norm(path[-1] - attractor) < 1e-3, (x0, path[-1])
    return ds


STILL = 60  # samples standing at the start of walk0.csv


def test_csv_one_demo_per_file_and_npz(tmp_path, capsys):
    positions = demos()
    positions[0] = np.vstack([np.repeat(positions[0][:1], STILL, axis=0), positions[0]])
    files = [write_csv(tmp_path / f"walk{i}.csv", p) for i, p in enumerate(positions[:2])]
    np.savez(tmp_path / "walk2.npz", x=positions[2][:, 0], y=positions[2][:, 1], t=np.arange(len(positions[2])))
    files.append(str(tmp_path / "walk2.npz"))
    out = tmp_path / "model"
    assert learn("--demos", *files, "--dt", DT, "--out", out, "--no-plot") == 0
    ds = check_model(out, np.zeros(2), DT, [p[0] for p in positions], 2)
    stdout = capsys.readouterr().out
    assert f"demos: 3 ({files[0]}, {files[1]}, {files[2]}); {sum(map(len, positions))} samples" in stdout
    cut = int(re.search(r"samples, (\d+) cut as standing still", stdout).group(1))
    assert STILL <= cut <= STILL + 15, stdout  # + the minimum-jerk start's first samples, within 0.5 % of the extent
    assert f"K = {ds.K}," in stdout and "stability certified" in stdout and "M = 2 (x, y), dt 0.05 s" in stdout
    assert re.search(r"fit \d+\.\d\d s", stdout) and f"wrote: {out / 'model.yml'}, {out / 'lpvds'}/" in stdout
    assert not (out / "model.png").exists()


def test_demo_column_with_heading_wrapped_and_an_attractor(tmp_path, capsys):
    positions = with_heading(demos())
    rows = np.vstack([np.column_stack([p[:, :2], wrap(p[:, 2])]) for p in positions])
    labels = sum(([name] * len(p) for name, p in zip("abc", positions)), [])
    path = write_csv(tmp_path / "walks.csv", rows, header=("x", "y", "heading"), labels=labels)
    loaded = load_demonstrations([path])
    assert loaded.names == [f"{path} demo 'a'", f"{path} demo 'b'", f"{path} demo 'c'"]
    for got, want in zip(loaded.positions, positions):  # unwrapped back to the continuous heading
        np.testing.assert_allclose(got, want, atol=1e-12)
    out = tmp_path / "heading"
    attractor = [0.0, 0.0, END_HEADING]
    assert learn("--demos", path, "--dt", DT, "--out", out, "--attractor", *attractor, "--no-trim", "--seed", 3,
                 "--no-plot") == 0
    check_model(out, attractor, DT, [p[0] for p in positions], 3)
    captured = capsys.readouterr()
    assert "M = 3 (x, y, heading)" in captured.out and "standing still" not in captured.out
    assert "jumps" not in captured.err  # the wrap at pi is not taken for stacked demos


def test_npz_with_a_demo_column_as_a_subprocess(tmp_path):
    positions = demos()
    rows = np.vstack(positions)
    labels = np.repeat(np.arange(3), [len(p) for p in positions])
    np.savez(tmp_path / "walks.npz", x=rows[:, 0], y=rows[:, 1], demo=labels)
    out = tmp_path / "npz"
    p = subprocess.run([sys.executable, "-m", "dshumanoid", "learn", "--demos", str(tmp_path / "walks.npz"),
                        "--dt", str(DT), "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "demos: 3 (" in p.stdout and "walks.npz demo 2" in p.stdout
    check_model(out, np.zeros(2), DT, [q[0] for q in positions], 2)
    assert (out / "model.png").stat().st_size > 10_000 and f"{out / 'model.png'}" in p.stdout


def test_a_warning_names_the_file_of_the_demo(tmp_path, capsys):
    positions = demos()
    positions[1] = positions[1] + [0.4, 0.0]  # ends 0.4 m beside the others
    files = [write_csv(tmp_path / f"w{i}.csv", p) for i, p in enumerate(positions)]
    assert learn("--demos", *files, "--dt", DT, "--out", tmp_path / "m", "--no-plot") == 0
    err = capsys.readouterr().err
    assert re.search(rf"dshumanoid learn: warning: .*demo 1 \({re.escape(files[1])}\) by 0\.2", err), err


def bad_inputs(tmp_path):
    """(argv after `learn`, the text the last stderr line must hold) per bad input."""
    good = demos()[0]
    a = write_csv(tmp_path / "a.csv", good)
    cases = [(["--demos", str(tmp_path / "nope.csv")], f"{tmp_path / 'nope.csv'}: no such file")]
    (tmp_path / "a.txt").write_text("x,y\n0,0\n")
    cases.append((["--demos", str(tmp_path / "a.txt")], "a.txt: unknown extension '.txt', expected .csv or .npz"))
    cases.append((["--demos", write_csv(tmp_path / "noy.csv", good, header=("x", "z"))],
                  "noy.csv: no column 'y' in the header (x, z)"))
    rows = good.astype(object)
    rows[3, 0] = "abc"  # data row 3: line 5 (after the header)
    cases.append((["--demos", write_csv(tmp_path / "text.csv", rows)],
                  "text.csv line 5: column 'x' is 'abc', not a number"))
    rows = good.copy()
    rows[5, 1] = np.nan
    cases.append((["--demos", write_csv(tmp_path / "nan.csv", rows)],
                  "nan.csv line 7: column 'y' is 'nan', expected a finite number"))
    x = good[:, 0].copy()
    x[4] = np.nan
    np.savez(tmp_path / "nan.npz", x=x, y=good[:, 1])
    cases.append((["--demos", str(tmp_path / "nan.npz")], "nan.npz: array 'x' row 4 is nan, expected a finite number"))
    np.savez(tmp_path / "noy.npz", x=good[:, 0], z=good[:, 1])
    cases.append((["--demos", str(tmp_path / "noy.npz")], "noy.npz: no array 'y' (arrays: x, z)"))
    labels = ["1"] * len(good) + ["2"] * 3
    short = write_csv(tmp_path / "short.csv", np.vstack([good, good[:3]]), labels=labels)
    cases.append((["--demos", short], f"short.csv demo '2' (lines {len(good) + 2}-{len(good) + 4}): 3 sample(s), "
                                      "at least 10 needed"))
    h = write_csv(tmp_path / "h.csv", with_heading([good])[0], header=("x", "y", "heading"))
    cases.append((["--demos", a, h], f"{h} has a heading column and {a} has none"))
    (tmp_path / "nohead.csv").write_text("0.1,0.2\n0.3,0.4\n")
    cases.append((["--demos", str(tmp_path / "nohead.csv")], "nohead.csv: line 1 is '0.1,0.2', numbers, not a header"))
    (tmp_path / "ragged.csv").write_text("x,y\n0.1,0.2\n0.3\n")
    cases.append((["--demos", str(tmp_path / "ragged.csv")], "ragged.csv line 3: 1 field(s), the header has 2"))
    for dt in ("0", "-0.1", "nan", "fast"):
        cases.append((["--demos", a, "--dt", dt], f"argument --dt: expected a number > 0 [s], got '{dt}'"))
    cases.append((["--demos", a, "--attractor", "0", "0", "1"],
                  "argument --attractor: 3 value(s), the demos have 2 columns (x, y)"))
    np.savez(tmp_path / "half.npz", x=good[:, 0], y=good[:, 1], demo=np.linspace(0, 1, len(good)))
    cases.append((["--demos", str(tmp_path / "half.npz")], "half.npz: array 'demo' has dtype float64 with values that "
                                                          "are not whole numbers, expected integer or string labels"))
    cases.append((["--demos", a, "--out", a], f"argument --out: {a!r} is a file, expected a folder"))
    return cases


def test_whole_number_float_labels_are_integers(tmp_path):
    rows = np.vstack(demos()[:2])
    labels = np.repeat([7.0, 3.0], len(rows) // 2)
    np.savez(tmp_path / "f.npz", x=rows[:, 0], y=rows[:, 1], demo=labels)
    loaded = load_demonstrations(tmp_path / "f.npz")
    assert loaded.names == [f"{tmp_path / 'f.npz'} demo 7", f"{tmp_path / 'f.npz'} demo 3"]
    assert loaded.M == 2 and loaded.samples == len(rows) and loaded.columns == ("x", "y")


def test_bad_input_is_a_one_line_usage_error_naming_it(tmp_path, capsys):
    for argv, message in bad_inputs(tmp_path):
        if "--dt" not in argv:
            argv = argv + ["--dt", str(DT)]
        if "--out" not in argv:
            argv = argv + ["--out", str(tmp_path / "out")]
        with pytest.raises(SystemExit) as e:
            cli.main(["learn", *argv])
        err = capsys.readouterr().err
        assert e.value.code == 2, (argv, err)
        last = err.strip().splitlines()[-1]
        assert last.startswith("dshumanoid learn: error: ") and message in last, (message, err)
        assert "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing written for bad input


def test_bad_input_as_a_subprocess_exits_2_without_a_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "dshumanoid", "learn", "--demos", str(tmp_path / "gone.npz"), "--dt",
                        "0.01", "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1] == f"dshumanoid learn: error: {tmp_path / 'gone.npz'}: no such file"


def test_help_lists_the_learn_command():
    text = cli.build_parser().format_help()
    assert re.search(r"learn\s+fit a stable LPV-DS from recorded demonstrations", text), text
