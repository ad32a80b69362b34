"""The push campaign (issue 14 part 6) on the runner, small and seeded: the contract columns of
push.parquet, the polar plot, and a break twin (the footstep feedback off) that must lower the impulse
the stepping controller survives. Right pushes (270 deg) standing at phases 0 and 0.75: 5 N.s survived with
the feedback and not without it (measured once: every one of them falls or stays tilted without it)."""
import math

import pytest

pq = pytest.importorskip("pyarrow.parquet")

from dshumanoid.campaign import push  # noqa: E402
from dshumanoid.campaign.runner import run_campaign  # noqa: E402

SMALL = dict(max_impulse=10.0, iterations=2, horizon_s=3.0, directions=(270.0,), phases=(0.0, 0.75),
             modes=("standing",))


@pytest.fixture(scope="module")
def small_campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("push")
    rows = run_campaign(push.make_campaign(**SMALL), 2, 3, out, backend="local", progress=False)
    return out, rows


def test_push_campaign_writes_the_contract_columns(small_campaign):
    out, rows = small_campaign
    assert len(rows) == 2 and not any(r["error"] for r in rows), rows
    table = pq.read_table(out / "push.parquet")
    assert set(push.CONTRACT) <= set(table.column_names)
    long = table.to_pylist()
    assert len(long) == 2 * 3
    assert {r["controller"] for r in long} == {"stepping", "stance_only", "3lp_model"}
    for r in long:
        assert r["mode"] == "standing" and r["direction_deg"] == 270.0 and r["phase"] in (0.0, 0.75)
        assert 0.0 <= r["max_impulse_Ns"] and math.isfinite(r["max_impulse_Ns"]), r
        assert r["recovery_steps"] is None or 0 <= r["recovery_steps"] <= push.MAX_RECOVERY_STEPS, r
    # with the feedback, 5 N.s is survived here (bisection 10 -> 5 -> 7.5: at least 5)
    assert all(r["max_impulse_Ns"] >= 5.0 for r in long if r["controller"] == "stepping"), long
    assert (out / "push_polar.png").stat().st_size > 1000


def test_push_campaign_without_the_footstep_feedback_survives_less(small_campaign):
    _, rows = small_campaign
    r = rows[0]
    broken = push.trial({"mode": r["mode"], "direction_deg": r["direction_deg"], "phase": r["phase"]},
                        max_impulse=SMALL["max_impulse"], iterations=SMALL["iterations"],
                        horizon_s=SMALL["horizon_s"], feedback=False, controllers=("stepping",))
    assert broken["max_impulse_Ns_stepping"] < r["max_impulse_Ns_stepping"], (broken, r)


def test_the_3lp_prediction_is_the_footstep_clip_over_the_gain():
    # linear: half the clip's room (a diagonal push shares it over both axes) -> 1/max(|cos|, |sin|)
    side, diag = push.model_max_impulse(90.0, 0.25), push.model_max_impulse(45.0, 0.25)
    assert side > 0 and diag == pytest.approx(side * math.sqrt(2.0), rel=1e-9)
    assert push.model_max_impulse(0.0, 0.25) == pytest.approx(side, rel=1e-9)


def test_push_run_rejects_bad_arguments():
    with pytest.raises(ValueError, match="phase must be in \\[0, 1\\), got 1.5"):
        push.push_run("standing", "stepping", 0.0, 1.5, 1.0)
    with pytest.raises(ValueError, match="impulse must be finite and >= 0 \\[N.s\\], got -1"):
        push.push_run("standing", "stepping", 0.0, 0.5, -1.0)
    with pytest.raises(ValueError, match="mode must be one of"):
        push.push_run("running", "stepping", 0.0, 0.5, 1.0)
    with pytest.raises(ValueError, match="push campaign: modes must be some of"):
        push.make_campaign(modes=("flying",))
