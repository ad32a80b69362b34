"""Walking demonstrations like the original project's, made from its learned navigation models
(../shared/data/icub-assistant-models/nav-target1-{left,right}.yml, read, never copied): base (x, y)
[m] of a robot walked to the target from each stored start (x0_all) and from starts offset from
them, sampled at the models' dt, standing still (with sensor noise) for a while at the start and
at the end, as a real recording has it.

Run as a script (PYTHONPATH=python:tests/python) it prints the numbers of docs/usage.md's table:
K, leave-one-out DTW and path distance, e_dot and rollout convergence before (trimming and
merging off) and with the new options.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from dshumanoid.ds import LpvDS

TARGETS = ("nav-target1-left", "nav-target1-right")
STILL_SECONDS = (2.5, 3.0)      # standing still before walking off and after arriving [s]
NOISE = 0.0005                # base position noise [m] (odometry jitter at 100 Hz)
START_OFFSETS = ((0.3, -0.2), (-0.3, 0.2))  # extra starts beside the first stored one [m]


def original_model(models_dir: Path, target: str) -> LpvDS:
    """The original's learned model (the left one is not certified with P = I: loaded unchecked)."""
    return LpvDS.load(models_dir / f"{target}.yml", check_stability=False)


def walking_demos(models_dir: Path, target: str, seed: int = 0) -> tuple[list[np.ndarray], float, np.ndarray]:
    """(demos [(N_i, 2)] [m], dt [s], attractor (2,) [m]) of one target: the original model walked from
    its stored starts and two offset ones, to 1 cm of the target, then standing still."""
    ds = original_model(models_dir, target)
    rng = np.random.default_rng(seed)
    starts = [s for s in ds.starts] + [ds.starts[0] + np.array(o) for o in START_OFFSETS]
    demos = []
    for x0 in starts:
        path = ds.rollout(x0, ds.dt, 40000, 0.01)
        before = np.repeat(path[:1], int(STILL_SECONDS[0] / ds.dt), axis=0)
        after = np.repeat(path[-1:], int(STILL_SECONDS[1] / ds.dt), axis=0)
        walk = np.vstack([before, path, after])
        demos.append(walk + rng.normal(scale=NOISE, size=walk.shape))
    return demos, float(ds.dt), ds.attractor.copy()


def by_arc_length(path: np.ndarray, n: int = 200) -> np.ndarray:
    """n points evenly spaced along the path (its shape without its timing)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    if s[-1] <= 0:
        return np.repeat(path[:1], n, axis=0)
    u = np.linspace(0, s[-1], n)
    return np.column_stack([np.interp(u, s, path[:, j]) for j in range(path.shape[1])])


def leave_one_out(demos: list[np.ndarray], dt: float, attractor: np.ndarray, **options) -> dict:
    """Each demo left out in turn: K of each fit, the held-out demo's DTW [m] (rollout from its first
    moving point against its moving part), final distance [m], and e_dot on all / moving samples of
    the training demos."""
    from dshumanoid import learn

    out = {"K": [], "dtw": [], "path_distance": [], "final": [], "e_dot_all": [], "e_dot_moving": [], "fit_s": []}
    for i in range(len(demos)):
        train = [d for j, d in enumerate(demos) if j != i]
        fit = learn.fit_lpvds(train, attractor, dt=dt, seed=0, **options)
        held = learn.trim_still(demos[i], dt)
        held = held + (attractor - held[-1])
        ro = learn.evaluate_rollouts(fit.ds, [held], start_index=0, **learn.rollout_settings(train, dt))
        out["K"].append(fit.K)
        out["dtw"].append(float(ro["dtw"][0]))
        # DTW's sum grows with the samples a slow stretch adds; per point of 200 by arc length it is
        # the mean distance between the two paths [m]
        out["path_distance"].append(learn.dtw_distance(by_arc_length(ro["rollouts"][0]), by_arc_length(held)) / 200)
        out["final"].append(float(ro["final_distance"][0]))
        out["e_dot_all"].append(fit.e_dot["all"])
        out["e_dot_moving"].append(fit.e_dot["moving"])
        out["fit_s"].append(fit.timings["total"])
    return out


BEFORE = dict(trim=False, merge=False)   # the pipeline as it was: every sample, no merge pass
WALKING = dict(clustering={"prior_spread": 1.0})  # wider expected clusters for a walk's gentle curves


def main(models_dir: Path) -> None:
    import warnings

    warnings.simplefilter("ignore")
    for target in TARGETS:
        demos, dt, att = walking_demos(models_dir, target)
        K0 = original_model(models_dir, target).K
        for label, options in (("before", BEFORE), ("trim (default)", {}), ("trim + merge", dict(merge=True)),
                               ("trim + prior_spread 1", WALKING)):
            r = leave_one_out(demos, dt, att, **options)
            print(f"{target} (original K = {K0}) {label}: K {r['K']}, held-out DTW [m] "
                  f"{np.round(r['dtw'], 1).tolist()} (mean {np.mean(r['dtw']):.1f}), path distance [m] "
                  f"{np.round(r['path_distance'], 3).tolist()} (mean {np.mean(r['path_distance']):.3f}), final distance [m] "
                  f"max {max(r['final']):.3f}, e_dot all {np.mean(r['e_dot_all']):.3f} moving "
                  f"{np.mean(r['e_dot_moving']):.3f}, fit {max(r['fit_s']):.2f} s max")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("/work/shared/data/icub-assistant-models"))
