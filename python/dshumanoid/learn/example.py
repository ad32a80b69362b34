"""The example LPV-DS shipped with the package (``dshumanoid.models.example_lpvds()``): learned by
this project from planar demonstrations it generates itself (no third-party data).

The demonstrations are a walking robot's base (x, y) [m] going around an obstacle to a target at
the origin: three starts 2-2.5 m away, each path bent sideways by a sine bump and timed by a
minimum-jerk profile (Flash & Hogan 1985: s = 10 tau^3 - 15 tau^4 + 6 tau^5), so that the speed is
bell-shaped, peaks near 0.4 m/s and is zero at both ends. Regenerate the shipped file with
``python -m dshumanoid.learn.example [path]``.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .._public import public_dir as _public_dir
from ..models import EXAMPLE_LPVDS_FILE

__all__ = ["EXAMPLE_LPVDS_FILE", "example_demonstrations", "learn_example_lpvds", "main"]
__dir__ = _public_dir(__all__)


# (start x [m], start y [m], sideways bump [m]): three ways round an obstacle near (-1.1, 0.2).
_STARTS = ((-2.0, 1.2, 0.35), (-2.3, 0.4, 0.45), (-1.6, 1.8, 0.30))
_DURATION = 10.0  # [s]


def example_demonstrations(dt: float = 0.05) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The three demonstrations: positions and velocities, each (N, 2) [m], [m/s], sample time dt [s]."""
    t = np.arange(0.0, _DURATION + 0.5 * dt, dt)
    tau = t / _DURATION
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    s_dot = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / _DURATION
    positions, velocities = [], []
    for x0, y0, bump in _STARTS:
        start = np.array([x0, y0])
        normal = np.array([y0, -x0]) / np.hypot(x0, y0)  # perpendicular to the straight line, to the right
        p = start * (1 - s)[:, None] + bump * np.sin(np.pi * s)[:, None] * normal
        dp_ds = -start + bump * np.pi * np.cos(np.pi * s)[:, None] * normal
        positions.append(p)
        velocities.append(dp_ds * s_dot[:, None])
    return positions, velocities


def learn_example_lpvds(seed: int = 0, dt: float = 0.05):
    """Fit the example model from ``example_demonstrations(dt)`` (an ``LpvDsFit``; ``.ds`` is the model)."""
    from .fit import fit_lpvds

    positions, velocities = example_demonstrations(dt)
    # the shipped file's pipeline: no rest to trim (exact velocities), no merge pass, dt not stored
    return fit_lpvds(positions, np.zeros(2), velocities=velocities, seed=seed, name="example-navigation",
                     trim=False, merge=False)


def main(argv: list[str] | None = None) -> int:
    """Learn the example model and write it to argv[0] (default: the shipped file); exit status 0."""
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0]) if argv else EXAMPLE_LPVDS_FILE
    fit = learn_example_lpvds()
    path.parent.mkdir(parents=True, exist_ok=True)
    fit.ds.save(path)
    print(f"example LPV-DS: K = {fit.K}, P = {np.round(fit.P, 3).tolist()}, written to {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
