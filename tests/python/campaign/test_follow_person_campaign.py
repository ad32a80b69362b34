"""The follow-person campaign (issue 15) on the runner, small and seeded: its draws are 3 m paths with two
90-degree turns either way, and a 2-trial run of 6 s each writes a row per trial with the contract columns and a
classified outcome (6 s ends before the person leads: the success claims are the scenario's tests,
tests/python/scenarios/test_follow_person.py)."""
import math

import numpy as np
import pytest

pq = pytest.importorskip("pyarrow.parquet")

from dshumanoid.campaign import follow_person as fp_campaign  # noqa: E402
from dshumanoid.campaign.runner import run_campaign, trial_seed  # noqa: E402
from dshumanoid.scenarios import follow_person  # noqa: E402


def test_the_draws_are_3_m_paths_with_two_right_angle_turns_either_way():
    draws = [fp_campaign.draw(trial_seed(5, i)) for i in range(100)]
    assert {d["turn1"] for d in draws} == {-1, 1} and {d["turn2"] for d in draws} == {-1, 1}
    assert all(0.08 <= d["speed_mps"] <= 0.12 for d in draws)
    for d in draws:
        p = np.asarray(fp_campaign.path_points(d))
        legs = np.diff(p, axis=0)
        length = np.linalg.norm(legs, axis=1)
        assert p.shape == (4, 2) and np.allclose(p[0], 0.0)
        assert length.sum() == pytest.approx(3.0) and length.min() >= 0.5 - 1e-9, d
        assert legs[0] @ legs[1] == pytest.approx(0.0, abs=1e-9) and legs[1] @ legs[2] == pytest.approx(0.0, abs=1e-9)
        cross = [a[0] * b[1] - a[1] * b[0] for a, b in ((legs[0], legs[1]), (legs[1], legs[2]))]
        assert np.sign(cross[0]) == d["turn1"] and np.sign(cross[1]) == d["turn2"], d
    assert fp_campaign.draw(trial_seed(5, 3)) == draws[3], "a trial's draw depends on its seed only"


def test_a_small_campaign_writes_a_classified_row_per_trial(tmp_path):
    rows = run_campaign(fp_campaign.make_campaign(duration=6.0), 2, 11, tmp_path, backend="local", progress=False)
    assert len(rows) == 2 and not any(r["error"] for r in rows), rows
    table = pq.read_table(tmp_path / "follow-person.parquet")
    assert {"trial", "seed", "success", "failure_mode", "fell", "leg1_m", "turn1", "lag_s", "progress_m",
            "box_held_at_end"} <= set(table.column_names)
    for r in table.to_pylist():
        assert r["success"] is False and r["failure_mode"] in follow_person.FAILURE_MODES, r
        assert r["duration_s"] == pytest.approx(6.0, abs=0.01) or r["fell"], r
        assert math.isfinite(r["progress_m"]), r


def test_make_campaign_rejects_a_bad_duration():
    with pytest.raises(ValueError, match="duration must be > 0 s"):
        fp_campaign.make_campaign(duration=0.0)
