"""Seeded campaigns: many trials of a scenario, each a seeded draw of its parameters, run on Ray.

A campaign is a draw (trial seed -> parameters, a flat dict of numbers, booleans and strings)
and a trial (parameters -> metrics, a flat dict holding at least `success`, `failure_mode` and
`fell`). The runner draws trial i from its own seed (trial_seed(campaign seed, i)), runs the
trials on a Ray cluster (a local one by default, or an existing one) or in-process, and writes
one row per trial to `DIR/<name>.parquet` as each ends: trial, seed, success, failure_mode, fell,
wall_s, cpu_s, error, every parameter and every metric in its own column. A second run into the same
folder skips the trials already there (a resumed run), then draws success over the parameter
space to `DIR/<name>_success.png`.

    from dshumanoid.campaign import run_campaign
    from dshumanoid.campaign.grasp import make_campaign
    table = run_campaign(make_campaign(duration=10.0), trials=20, seed=0, out="out/campaign", workers=2)

Needs the `campaign` extra (ray, pyarrow): pip install 'dshumanoid[campaign]'.
"""
from __future__ import annotations

from .runner import (  # noqa: F401
    CAMPAIGNS, Campaign, EXTRA_HINT, load_campaign, read_results, run_campaign, summarize,
    trial_seed,
)

from .._public import public_dir as _public_dir

__all__ = ["CAMPAIGNS", "Campaign", "EXTRA_HINT", "load_campaign", "read_results", "run_campaign", "summarize",
           "trial_seed"]
__dir__ = _public_dir(__all__)
