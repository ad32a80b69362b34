"""The campaign runner (see the package docstring): trials on Ray or in-process, rows to Parquet."""
from __future__ import annotations

import importlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

EXTRA_HINT = "pip install 'dshumanoid[campaign]'"

#: campaign name -> (module, factory, one-line description); the factory takes the campaign's settings.
CAMPAIGNS = {
    "grasp": ("dshumanoid.campaign.grasp", "make_campaign",
              "the grasp scenario over box pose (within and beyond reach), size, mass, yaw, friction"),
    "push": ("dshumanoid.campaign.push", "make_campaign",
             "pelvis pushes (8 directions x 4 phases, standing and walking): largest impulse survived, stepping "
             "against stance-only and the 3LP model (push.parquet, push_polar.png)"),
    "follow-person": ("dshumanoid.campaign.follow_person", "make_campaign",
                      "follow-person over the person's 3 m path (two 90-degree turns either way, leg lengths, speed)"),
    "walk-to-grasp": ("dshumanoid.campaign.walk_to_grasp", "make_campaign",
                      "walk-to-grasp over box distance (0.5-2.5 m) and bearing, drop point, a person's move of the box"),
}

#: columns every row has, in this order, with their Arrow types (pyarrow function names)
FIXED_COLUMNS = (("trial", "int64"), ("seed", "int64"), ("success", "bool_"), ("failure_mode", "string"),
                 ("fell", "bool_"), ("wall_s", "float64"), ("cpu_s", "float64"), ("error", "string"))
_METADATA_KEY = b"dshumanoid.campaign"


@dataclass(frozen=True)
class Campaign:
    """name: the Parquet file's stem. draw: trial seed -> parameters (flat dict of scalars).
    trial: parameters -> metrics (flat dict of scalars with success (bool), failure_mode (str,
    "" on success) and fell (bool)). settings: what the trial depends on besides its parameters
    (e.g. the simulated duration), stored in the file and checked on resume. timing: metrics that
    are wall-clock measurements (not reproducible; wall_s and cpu_s always are). plot_pairs: parameter pairs
    the success plot draws. finish: (all rows, the output folder) -> None, called at the end for a
    campaign's own files (e.g. push.parquet). Draw and trial must be picklable (module-level functions, or
    functools.partial of them) for Ray to send them to its workers."""

    name: str
    draw: Callable[[int], Mapping[str, Any]]
    trial: Callable[[Mapping[str, Any]], Mapping[str, Any]]
    settings: Mapping[str, Any] = field(default_factory=dict)
    timing: tuple[str, ...] = ()
    plot_pairs: tuple[tuple[str, str], ...] = ()
    finish: Callable[[Sequence[Mapping[str, Any]], Path], None] | None = None


def load_campaign(name: str, **settings) -> Campaign:
    """The registered campaign `name` (CAMPAIGNS) made with `settings`."""
    if name not in CAMPAIGNS:
        raise ValueError(f"unknown campaign {name!r}; available: {', '.join(CAMPAIGNS)}")
    module, factory, _ = CAMPAIGNS[name]
    return getattr(importlib.import_module(module), factory)(**settings)


def trial_seed(campaign_seed: int, trial: int) -> int:
    """The seed of trial `trial` of a campaign seeded `campaign_seed` (a 32-bit number, the same
    on every machine)."""
    import numpy as np

    return int(np.random.SeedSequence([int(campaign_seed), int(trial)]).generate_state(1)[0])


def _require(module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module:
            raise
        raise ModuleNotFoundError(f"No module named {module!r}: the campaign runner needs ray and pyarrow "
                                  f"({EXTRA_HINT})", name=module) from None


_SCALARS = (bool, int, float, str, type(None))


def execute_trial(campaign: Campaign, trial: int, seed: int, params: Mapping[str, Any]) -> dict:
    """One trial -> its row. An exception in the trial is a failed row (failure_mode "error", the
    message in `error`), not a failed campaign."""
    t0, c0 = time.perf_counter(), time.process_time()
    error = ""
    try:
        metrics = dict(campaign.trial(dict(params)))
    except Exception as e:  # the row records it; the campaign goes on
        metrics, error = {}, f"{type(e).__name__}: {e}"
    return make_row(campaign, trial, seed, params, metrics, error, time.perf_counter() - t0, time.process_time() - c0)


def make_row(campaign: Campaign, trial: int, seed: int, params: Mapping[str, Any], metrics: Mapping[str, Any],
             error: str = "", wall: float = math.nan, cpu: float = math.nan) -> dict:
    """A row: trial, seed, the parameters, the metrics, the fixed columns (error: the trial failed
    to run; its failure_mode is then "error")."""
    if error:
        metrics = {"success": False, "failure_mode": "error", "fell": False}
    row = {"trial": int(trial), "seed": int(seed)}
    for k, v in params.items():
        row[k] = _scalar(v, f"parameter {k!r}")
    for k, v in metrics.items():
        if k in row:
            raise ValueError(f"campaign {campaign.name!r}: metric {k!r} has the name of a parameter or a fixed column")
        row[k] = _scalar(v, f"metric {k!r}")
    row["success"] = bool(metrics.get("success", False))
    row["failure_mode"] = str(metrics.get("failure_mode", "missing_failure_mode"))
    row["fell"] = bool(metrics.get("fell", False))
    row["wall_s"] = wall
    row["cpu_s"] = cpu   # CPU time of the trial's process: below wall_s, the trial waited for a core
    row["error"] = error
    return row


def _scalar(v, what: str):
    if hasattr(v, "item") and not isinstance(v, _SCALARS):  # NumPy scalars
        v = v.item()
    if not isinstance(v, _SCALARS):
        raise TypeError(f"{what} is a {type(v).__name__}: a campaign row holds numbers, booleans and strings")
    return v


def _check_params(campaign: Campaign, params: Mapping) -> None:
    fixed = {name for name, _ in FIXED_COLUMNS}
    clash = sorted(set(params) & fixed)
    if clash:
        raise ValueError(f"campaign {campaign.name!r}: parameter(s) {clash} have the names of fixed columns")


# -- Parquet ------------------------------------------------------------------------------------

def _metadata(campaign: Campaign, seed: int) -> dict:
    # through JSON, as it is read back from a file (tuples become lists)
    return json.loads(json.dumps({"campaign": campaign.name, "seed": int(seed), "settings": dict(campaign.settings)}))


def read_results(path: str | os.PathLike):
    """(rows as a list of dicts, the file's campaign metadata dict or None) of a campaign Parquet file."""
    pq = _require("pyarrow.parquet")
    table = pq.read_table(os.fspath(path))
    meta = (table.schema.metadata or {}).get(_METADATA_KEY)
    return table.to_pylist(), (json.loads(meta) if meta else None)


def _write(path: Path, rows: list[dict], order: list[str], meta: dict) -> None:
    """All rows to `path` (written beside it, then moved over it: a killed run leaves a whole file)."""
    pa = _require("pyarrow")
    pq = _require("pyarrow.parquet")
    rows = sorted(rows, key=lambda r: r["trial"])
    names = list(order) + sorted({k for r in rows for k in r} - set(order))
    fixed = dict(FIXED_COLUMNS)
    columns = {}
    for n in names:
        values = [r.get(n) for r in rows]
        columns[n] = pa.array(values, type=getattr(pa, fixed[n])() if n in fixed else None)
    table = pa.table(columns).replace_schema_metadata({_METADATA_KEY: json.dumps(meta).encode()})
    tmp = path.with_name(path.name + ".partial")
    pq.write_table(table, os.fspath(tmp))
    os.replace(tmp, path)


# -- progress -----------------------------------------------------------------------------------

class _Progress:
    """A one-line progress bar on stderr: trials done, successes, elapsed and remaining time."""

    def __init__(self, total: int, done: int, enabled: bool, stream=None):
        self.total, self.done, self.enabled = total, done, enabled
        self.ok = 0
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.start_done = done
        self.draw()

    def update(self, row: dict) -> None:
        self.done += 1
        self.ok += bool(row["success"])
        self.draw()

    def draw(self) -> None:
        if not self.enabled:
            return
        frac = self.done / self.total if self.total else 1.0
        el = time.perf_counter() - self.t0
        new = self.done - self.start_done
        eta = f"{el / new * (self.total - self.done):.0f} s" if new else "?"
        bar = "#" * int(25 * frac)
        self.stream.write(f"\r[{bar:<25}] {self.done}/{self.total} trials, {self.ok} succeeded this run, "
                          f"{el:.0f} s, left ~{eta}  ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


# -- the runner ---------------------------------------------------------------------------------

def run_campaign(campaign: Campaign, trials: int, seed: int, out: str | os.PathLike, *, backend: str = "ray",
                 workers: int = 2, address: str | None = None, progress: bool = True, plot: bool = True,
                 ray_init: Mapping[str, Any] | None = None) -> list[dict]:
    """Runs trials 0..trials-1 of `campaign` seeded `seed` into `out/<name>.parquet` (the ones
    already in the file are kept and not run again) and draws `out/<name>_success.png`. Returns
    the rows of the file (all its trials, by trial; a column a row lacks is None there).

    backend "ray": the trials are Ray tasks, at most `workers` at a time; without a running Ray
    (ray.is_initialized()) the runner starts one, a local cluster of `workers` CPUs
    (ray.init(num_cpus=workers)), or joins the cluster at `address`, and shuts it down at the
    end. backend "local": one after the other in this process (debugging)."""
    if backend not in ("ray", "local"):
        raise ValueError(f"backend must be 'ray' or 'local', got {backend!r}")
    if int(trials) != trials or trials < 1:
        raise ValueError(f"trials must be a whole number >= 1, got {trials!r}")
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    if address is not None and backend != "ray":
        raise ValueError("address is for the ray backend")
    _require("pyarrow")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{campaign.name}.parquet"
    meta = _metadata(campaign, seed)
    rows: list[dict] = []
    if path.exists():
        rows, old = read_results(path)
        if old != meta:
            raise ValueError(f"{path} holds another campaign ({json.dumps(old)}), not {json.dumps(meta)}: "
                             "use another folder, or the same campaign, seed and settings to resume it")
    done = {r["trial"] for r in rows}
    todo = [i for i in range(int(trials)) if i not in done]
    jobs = []
    for i in todo:
        s = trial_seed(seed, i)
        params = dict(campaign.draw(s))
        _check_params(campaign, params)
        jobs.append((i, s, params))
    order = [n for n, _ in FIXED_COLUMNS] + (list(jobs[0][2]) if jobs else [])
    if rows and not jobs:
        order = [n for n, _ in FIXED_COLUMNS] + [k for k in rows[0] if k not in dict(FIXED_COLUMNS)]
    bar = _Progress(len(done) + len(jobs), len(done), progress)

    def finished(row: dict) -> None:
        rows.append(row)
        _write(path, rows, order, meta)
        bar.update(row)

    try:
        if backend == "local":
            for i, s, params in jobs:
                finished(execute_trial(campaign, i, s, params))
        elif jobs:
            _run_on_ray(campaign, jobs, workers, address, finished, ray_init or {})
    finally:
        bar.close()
    if rows:
        rows = read_results(path)[0]   # as written: every row with every column
    if plot and rows:
        from .plot import plot_success
        plot_success(campaign, rows, out / f"{campaign.name}_success.png")
    if campaign.finish is not None and rows:
        campaign.finish(rows, out)
    return rows


def _run_on_ray(campaign: Campaign, jobs: Sequence, workers: int, address: str | None, finished,
                ray_init: Mapping[str, Any]) -> None:
    ray = _require("ray")
    started = False
    if not ray.is_initialized():
        kwargs = {"include_dashboard": False, "logging_level": "warning", **ray_init}
        if address is not None:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=int(workers), **kwargs)
        started = True
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute_trial)
        ref = ray.put(campaign)
        pending = list(jobs)
        running = {}
        while pending or running:
            while pending and len(running) < workers:
                job = pending.pop(0)
                running[task.remote(ref, *job)] = job
            ready, _ = ray.wait(list(running), num_returns=1)
            for r in ready:
                i, s, params = running.pop(r)
                try:
                    row = ray.get(r)
                except ray.exceptions.RayError as e:  # the worker died (a crash in native code): a failed row
                    row = make_row(campaign, i, s, params, {}, f"{type(e).__name__}: {str(e).splitlines()[0]}")
                finished(row)
    finally:
        if started:
            ray.shutdown()


def summarize(rows: Sequence[Mapping]) -> dict:
    """Trials, successes, the success rate (also among the trials whose `reachable` / `feasible`
    column is True, when there is one), falls, failures per mode, and the rows with a NaN parameter
    or metric."""
    n = len(rows)
    ok = sum(bool(r["success"]) for r in rows)
    modes: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            modes[r["failure_mode"]] = modes.get(r["failure_mode"], 0) + 1
    out = {"trials": n, "successes": ok, "success_rate": ok / n if n else None,
           "fell": sum(bool(r["fell"]) for r in rows), "failure_modes": dict(sorted(modes.items())),
           "trials_with_nan": sum(any(isinstance(v, float) and math.isnan(v) for k, v in r.items()
                                      if k not in ("wall_s", "cpu_s")) for r in rows)}   # NaN times: a lost trial
    for column in ("reachable", "feasible"):     # a campaign's own notion of a trial that should succeed
        if rows and column in rows[0]:
            sub = [r for r in rows if r.get(column)]
            out[column] = len(sub)
            out[f"success_rate_{column}"] = sum(bool(r["success"]) for r in sub) / len(sub) if sub else None
    return out
