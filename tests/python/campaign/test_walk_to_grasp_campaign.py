"""The walk-to-grasp campaign (issue 15) on the runner, small and seeded: its draws cover the issue's layouts
(the box 0.5-2.5 m away at any bearing, moved once by up to 1 m), and a 2-trial run of 6 s each writes a row per
trial with the contract columns and a classified outcome (6 s is too short to pick anything: the success
claims are the scenario's tests, tests/python/scenarios/test_walk_to_grasp.py)."""
import math

import pytest

pq = pytest.importorskip("pyarrow.parquet")

from dshumanoid.campaign import walk_to_grasp as wtg_campaign  # noqa: E402
from dshumanoid.campaign.runner import run_campaign, trial_seed  # noqa: E402
from dshumanoid.scenarios import walk_to_grasp  # noqa: E402


def test_the_draws_cover_the_issues_layouts():
    draws = [wtg_campaign.draw(trial_seed(5, i)) for i in range(200)]
    d = [p["distance"] for p in draws]
    b = [p["bearing"] for p in draws]
    assert 0.5 <= min(d) < 0.6 and 2.4 < max(d) <= 2.5
    assert min(b) < -3.0 and max(b) > 3.0
    assert all(abs(p["move_along"]) <= 1.0 and 2.0 <= p["move_t"] <= 20.0 for p in draws)
    still = wtg_campaign.draw(trial_seed(5, 0), moves=False)
    assert still["move_t"] == -1.0 and still["move_along"] == 0.0
    assert wtg_campaign.draw(trial_seed(5, 3)) == draws[3], "a trial's draw depends on its seed only"


def test_a_small_campaign_writes_a_classified_row_per_trial(tmp_path):
    rows = run_campaign(wtg_campaign.make_campaign(duration=6.0), 2, 11, tmp_path, backend="local", progress=False)
    assert len(rows) == 2 and not any(r["error"] for r in rows), rows
    table = pq.read_table(tmp_path / "walk-to-grasp.parquet")
    assert {"trial", "seed", "success", "failure_mode", "fell", "distance", "bearing", "grasped_s",
            "place_error_m"} <= set(table.column_names)
    for r in table.to_pylist():
        assert r["success"] is False and r["failure_mode"] in walk_to_grasp.FAILURE_MODES, r
        assert r["duration_s"] == pytest.approx(6.0, abs=0.01) or r["fell"], r
        assert math.isfinite(r["place_error_m"]), r


def test_make_campaign_rejects_a_bad_duration():
    with pytest.raises(ValueError, match="duration must be > 0 s"):
        wtg_campaign.make_campaign(duration=0.0)
