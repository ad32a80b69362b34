"""The campaign runner: the same seeded trials on a local 2-worker Ray cluster and in-process give
the same rows; a second run resumes the file (done trials are not rerun); the Parquet schema; a
failing trial is a row, not a crash; a missing ray names the extra."""
import math
import sys

import pytest

pa = pytest.importorskip("pyarrow", reason="the campaign extra: pip install 'dshumanoid[campaign]'")
import pyarrow.parquet as pq  # noqa: E402

from dshumanoid.campaign import Campaign, read_results, run_campaign, summarize, trial_seed  # noqa: E402
from dshumanoid.campaign.grasp import make_campaign  # noqa: E402

PARAMS = ("x", "y", "mass", "friction", "yaw", "size_x", "size_y", "size_z", "person_move_x", "person_move_y",
          "push_y_N")


def reproducible(rows, campaign):
    skip = {"wall_s", "cpu_s", *campaign.timing}
    return [{k: v for k, v in r.items() if k not in skip} for r in rows]


@pytest.fixture(scope="module")
def six_trials(tmp_path_factory):
    """6 short grasp trials (2 s each), on Ray (2 workers) and in-process."""
    pytest.importorskip("ray", reason="the campaign extra: pip install 'dshumanoid[campaign]'")
    campaign = make_campaign(duration=2.0)
    on_ray = tmp_path_factory.mktemp("ray")
    local = tmp_path_factory.mktemp("local")
    rows_ray = run_campaign(campaign, 6, 11, on_ray, backend="ray", workers=2, progress=False,
                            ray_init={"log_to_driver": False})
    rows_local = run_campaign(campaign, 6, 11, local, backend="local", progress=False)
    return campaign, on_ray, local, rows_ray, rows_local


def test_ray_and_in_process_give_identical_rows(six_trials):
    campaign, on_ray, local, rows_ray, rows_local = six_trials
    assert [r["trial"] for r in rows_ray] == list(range(6))
    assert all(r["error"] == "" for r in rows_ray), [r["error"] for r in rows_ray]
    assert reproducible(rows_ray, campaign) == reproducible(rows_local, campaign)
    # and as written to the files
    assert reproducible(read_results(on_ray / "grasp.parquet")[0], campaign) == \
        reproducible(read_results(local / "grasp.parquet")[0], campaign)
    # the trials differ from each other (seeded draws, not one trial six times)
    assert len({r["seed"] for r in rows_ray}) == 6 and len({r["x"] for r in rows_ray}) == 6
    assert [r["seed"] for r in rows_ray] == [trial_seed(11, i) for i in range(6)]


def test_the_parquet_schema(six_trials):
    campaign, on_ray, *_ = six_trials
    table = pq.read_table(on_ray / "grasp.parquet")
    schema = table.schema
    for name, kind in (("trial", pa.int64()), ("seed", pa.int64()), ("success", pa.bool_()),
                       ("failure_mode", pa.string()), ("fell", pa.bool_()), ("wall_s", pa.float64()), ("cpu_s", pa.float64()),
                       ("reachable", pa.bool_())):
        assert schema.field(name).type == kind, name
    for name in PARAMS:
        assert schema.field(name).type == pa.float64(), name
    assert table.num_rows == 6
    rows, meta = read_results(on_ray / "grasp.parquet")
    assert meta == {"campaign": "grasp", "seed": 11, "settings": {"duration_s": 2.0, "moves": False, "pushes": False}}
    for r in rows:
        assert (r["failure_mode"] == "") == r["success"]
        assert r["wall_s"] > 0 and r["cpu_s"] > 0
    assert (on_ray / "grasp_success.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- a toy campaign in-process: resume, errors ----------------------------------------------------

CALLS = []


def toy_draw(seed):
    return {"a": (seed % 1000) / 1000.0, "b": seed % 3}


def toy_trial(params):
    CALLS.append(params["a"])
    if params["b"] == 2 and params.get("fail"):
        raise RuntimeError("boom")
    return {"success": params["a"] > 0.5, "failure_mode": "" if params["a"] > 0.5 else "small", "fell": False,
            "score": params["a"] * 2}


TOY = Campaign("toy", toy_draw, toy_trial, plot_pairs=(("a", "b"),))


def test_resume_runs_only_the_trials_not_in_the_file(tmp_path):
    CALLS.clear()
    first = run_campaign(TOY, 3, 5, tmp_path, backend="local", progress=False)
    assert len(CALLS) == 3 and [r["trial"] for r in first] == [0, 1, 2]
    CALLS.clear()
    rows = run_campaign(TOY, 5, 5, tmp_path, backend="local", progress=False)
    assert CALLS == [toy_draw(trial_seed(5, i))["a"] for i in (3, 4)]    # trials 3 and 4 only
    assert [r["trial"] for r in rows] == [0, 1, 2, 3, 4]
    assert rows[:3] == first                                              # kept as they were (wall_s included)
    CALLS.clear()
    run_campaign(TOY, 5, 5, tmp_path, backend="local", progress=False)
    assert CALLS == []
    assert pq.read_table(tmp_path / "toy.parquet").num_rows == 5


def test_a_run_stopped_midway_leaves_its_rows_and_resumes(tmp_path, monkeypatch):
    def stop_at_third(params, calls=[]):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return toy_trial(params)
    with pytest.raises(KeyboardInterrupt):
        run_campaign(Campaign("toy", toy_draw, stop_at_third), 5, 1, tmp_path, backend="local", progress=False)
    assert pq.read_table(tmp_path / "toy.parquet").num_rows == 2
    CALLS.clear()
    rows = run_campaign(TOY, 5, 1, tmp_path, backend="local", progress=False)
    assert len(CALLS) == 3 and len(rows) == 5


def test_another_seed_or_setting_in_the_same_folder_is_refused(tmp_path):
    run_campaign(TOY, 1, 5, tmp_path, backend="local", progress=False)
    with pytest.raises(ValueError, match=r"toy.parquet holds another campaign .*\"seed\": 5.*not .*\"seed\": 6"):
        run_campaign(TOY, 1, 6, tmp_path, backend="local", progress=False)
    other = Campaign("toy", toy_draw, toy_trial, settings={"duration_s": 3.0})
    with pytest.raises(ValueError, match="holds another campaign"):
        run_campaign(other, 1, 5, tmp_path, backend="local", progress=False)


def test_a_failing_trial_is_a_row_with_its_error(tmp_path):
    draw = lambda seed: {**toy_draw(seed), "fail": True}  # noqa: E731
    rows = run_campaign(Campaign("toy", draw, toy_trial), 8, 0, tmp_path, backend="local", progress=False)
    bad = [r for r in rows if r["b"] == 2]
    assert bad, "no trial drew b == 2: pick another seed"
    for r in bad:
        assert r["success"] is False and r["failure_mode"] == "error" and r["error"] == "RuntimeError: boom"
        assert r["score"] is None
    assert all(r["error"] == "" for r in rows if r["b"] != 2)
    s = summarize(rows)
    assert s["trials"] == 8 and s["failure_modes"]["error"] == len(bad)


def test_summary_counts_reachable_trials_and_nans():
    rows = [{"success": True, "failure_mode": "", "fell": False, "reachable": True, "v": 1.0},
            {"success": False, "failure_mode": "dropped", "fell": False, "reachable": True, "v": math.nan},
            {"success": False, "failure_mode": "unreachable_object", "fell": True, "reachable": False, "v": 0.0}]
    s = summarize(rows)
    assert s["success_rate"] == pytest.approx(1 / 3) and s["success_rate_reachable"] == 0.5
    assert s["failure_modes"] == {"dropped": 1, "unreachable_object": 1} and s["fell"] == 1
    assert s["trials_with_nan"] == 1
    assert "feasible" not in s


def test_summary_counts_feasible_trials_apart_from_reachable_ones():
    rows = [{"success": True, "failure_mode": "", "fell": False, "reachable": True, "feasible": True},
            {"success": False, "failure_mode": "handed_over", "fell": False, "reachable": True, "feasible": False},
            {"success": False, "failure_mode": "dropped", "fell": False, "reachable": True, "feasible": True},
            {"success": False, "failure_mode": "not_lifted", "fell": False, "reachable": True, "feasible": None}]
    s = summarize(rows)
    assert s["reachable"] == 4 and s["success_rate_reachable"] == 0.25
    assert s["feasible"] == 2 and s["success_rate_feasible"] == 0.5


@pytest.mark.parametrize("kw,message", [
    ({"trials": 0}, "trials must be a whole number >= 1, got 0"),
    ({"seed": -1}, "seed must be a whole number >= 0, got -1"),
    ({"workers": 0}, "workers must be a whole number >= 1, got 0"),
    ({"backend": "dask"}, "backend must be 'ray' or 'local', got 'dask'"),
    ({"backend": "local", "address": "auto"}, "address is for the ray backend"),
])
def test_bad_runner_arguments(kw, message, tmp_path):
    args = {"trials": 1, "seed": 0, **kw}
    with pytest.raises(ValueError, match=message):
        run_campaign(TOY, args.pop("trials"), args.pop("seed"), tmp_path, progress=False, **args)


def test_a_missing_ray_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if ray were not installed
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'dshumanoid\[campaign\]'"):
        run_campaign(TOY, 1, 0, tmp_path, backend="ray", progress=False)
