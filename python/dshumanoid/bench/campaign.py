"""`dshumanoid bench campaign`: the campaign runner's throughput on Ray, 2 workers against 1.

One local Ray cluster of 2 CPUs runs the same grasp trials (campaign seed `seed`, `samples`
trials, default 4, each 4 simulated seconds without video) twice: at most 1 trial at a time, then
at most 2. Both workers are started and have imported the scenario before the clock starts (a
campaign's first trials pay that once). Throughput = trials / wall time from the first submitted
trial to the last row written; the ratio is the speed-up (goal >= 1.7x on 2 cores). "cores used"
is the trials' CPU time over the wall time: on a machine shared with other work the two workers
get less than two cores, and the speed-up cannot exceed what they got (the 1-minute load average
is reported before and after), and a control measures what the machine gives two processes now:
the same pure-Python task 4 times, 1 then 2 at a time, on the same cluster, before and after
(2.0 on two free cores). The two runs must give the same rows (timing columns aside): that
is checked and reported too.
"""
from __future__ import annotations

import json
import os
import platform
import tempfile
import time

GOAL_SPEEDUP = 1.7
TRIAL_S = 4.0


def _warm(_: int) -> int:
    """A task that imports what a grasp trial needs and holds its worker for a moment (so that the
    two warm-up tasks land on two workers)."""
    from ..scenarios import grasp  # noqa: F401
    from ..sim import backend  # noqa: F401

    time.sleep(1.0)
    return os.getpid()


def _spin(n: int) -> float:
    """A fixed amount of pure-Python work; returns its wall time [s]."""
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i
    return time.perf_counter() - t0


def _machine_speedup(ray, tasks: int = 4, n: int = 3_000_000) -> float:
    """Throughput of `tasks` equal CPU-bound tasks 2 at a time over 1 at a time on the same cluster:
    what two processes can gain on this machine now (2.0 on two free cores)."""
    spin = ray.remote(num_cpus=1)(_spin)
    walls = {}
    for k in (1, 2):
        t0 = time.perf_counter()
        for start in range(0, tasks, k):
            ray.get([spin.remote(n) for _ in range(min(k, tasks - start))])
        walls[k] = time.perf_counter() - t0
    return walls[1] / walls[2]


def run(samples: int = 4, seed: int = 0, trial_s: float = TRIAL_S) -> dict:
    import ray

    from ..campaign import run_campaign
    from ..campaign.grasp import make_campaign

    campaign = make_campaign(duration=trial_s)
    load_before = os.getloadavg()[0]
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
    try:
        warm = ray.remote(num_cpus=1)(_warm)
        pids = sorted(set(ray.get([warm.remote(k) for k in range(2)])))
        machine_before = _machine_speedup(ray)
        runs = {}
        rows = {}
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                rows[workers] = run_campaign(campaign, samples, seed, out, backend="ray", workers=workers,
                                             progress=False, plot=False)
                wall = time.perf_counter() - t0
            cpu = sum(r["cpu_s"] for r in rows[workers])
            runs[workers] = {"wall_s": wall, "trials_per_s": samples / wall,
                             "trial_wall_s_mean": sum(r["wall_s"] for r in rows[workers]) / samples,
                             "trial_cpu_s_mean": cpu / samples,
                             # CPU the trials got per core they could use: < 1 when other processes took the cores
                             "cores_used": cpu / wall, "cpu_share": cpu / (wall * workers)}
        machine_after = _machine_speedup(ray)
    finally:
        if started:
            ray.shutdown()
    skip = {"wall_s", "cpu_s", *campaign.timing}
    same = [{k: v for k, v in r.items() if k not in skip} for r in rows[1]] == \
           [{k: v for k, v in r.items() if k not in skip} for r in rows[2]]
    speedup = runs[2]["trials_per_s"] / runs[1]["trials_per_s"]
    return {"benchmark": "campaign", "machine": platform.machine(), "cpus": os.cpu_count(),
            "python": platform.python_version(), "ray": ray.__version__, "seed": seed, "trials": samples,
            "trial_simulated_s": trial_s, "warm_workers": len(pids), "one_worker": runs[1], "two_workers": runs[2],
            "speedup": speedup, "goal_speedup": GOAL_SPEEDUP, "goal_met": speedup >= GOAL_SPEEDUP,
            "same_rows": same, "successes": sum(bool(r["success"]) for r in rows[2]),
            "load_average_1min": [load_before, os.getloadavg()[0]],
            "machine_speedup": [machine_before, machine_after],
            "runner_efficiency": speedup / max(1e-9, (machine_before + machine_after) / 2)}


def format_table(r: dict) -> str:
    one, two = r["one_worker"], r["two_workers"]
    return "\n".join([
        f"campaign runner benchmark: {r['trials']} grasp trials of {r['trial_simulated_s']:g} s simulated (no video), "
        f"local Ray cluster of 2 CPUs ({r['warm_workers']} warm workers), {r['cpus']} cores",
        f"{'':<12}{'wall [s]':>10}{'trials/s':>10}{'wall/trial':>11}{'CPU/trial':>10}{'cores used':>11}",
        *(f"{label:<12}{x['wall_s']:10.2f}{x['trials_per_s']:10.3f}{x['trial_wall_s_mean']:11.2f}"
          f"{x['trial_cpu_s_mean']:10.2f}{x['cores_used']:11.2f}" for label, x in (("1 worker", one), ("2 workers", two))),
        f"load average (1 min) before / after: {r['load_average_1min'][0]:.1f} / {r['load_average_1min'][1]:.1f} "
        f"on {r['cpus']} cores (other processes take cores from the workers: see 'cores used')",
        f"the machine now: 2 CPU-bound tasks at a time give {r['machine_speedup'][0]:.2f}x / "
        f"{r['machine_speedup'][1]:.2f}x (before / after; 2.0 on two free cores)",
        f"speed-up {r['speedup']:.2f}x (goal >= {r['goal_speedup']}x: {'met' if r['goal_met'] else 'NOT met'}; "
        f"{100 * r['runner_efficiency']:.0f} % of what the machine gave); "
        f"the two runs give the same rows: {'yes' if r['same_rows'] else 'NO'}"])


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 4, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0
