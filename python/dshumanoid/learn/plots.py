"""Figures of a learned LPV-DS in the style of the paper's Fig. 6: the demonstrations coloured by
cluster, the Gaussians as 2-sigma ellipses, and the streamlines of the DS with rollouts from the
demonstrations' starts. 2-D models only (a 3-D model is shown in its first two coordinates
through `dims`)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["plot_lpvds"]


def plot_lpvds(fit, ax=None, *, dims: Sequence[int] = (0, 1), grid: int = 60, margin: float = 0.15,
               rollouts: bool = True, title: str | None = None):
    """Draw `fit` (an LpvDsFit from fit_lpvds) on a matplotlib Axes (created when None); returns it.

    dims: the two coordinates shown (the others are held at the attractor's values for the
    streamlines). grid: streamline grid points per axis. margin: fraction of the data's extent
    added around it.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5))
    i, j = int(dims[0]), int(dims[1])
    M = fit.ds.M
    if M < 2 or not (0 <= i < M and 0 <= j < M) or i == j:
        raise ValueError(f"plot_lpvds: dims must be two different coordinates of 0..{M - 1}, got {tuple(dims)}")
    X = np.vstack(fit.positions)
    lo, hi = X.min(0), X.max(0)
    pad = margin * (hi - lo + 1e-9)
    xs = np.linspace(lo[i] - pad[i], hi[i] + pad[i], grid)
    ys = np.linspace(lo[j] - pad[j], hi[j] + pad[j], grid)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.tile(fit.attractor, (gx.size, 1))
    pts[:, i], pts[:, j] = gx.ravel(), gy.ravel()
    vel = fit.ds.velocity(pts)
    speed = np.hypot(vel[:, i], vel[:, j]).reshape(gx.shape)
    ax.streamplot(xs, ys, vel[:, i].reshape(gx.shape), vel[:, j].reshape(gx.shape), color=speed, cmap="Greys",
                  density=1.2, linewidth=0.6, arrowsize=0.7)
    colours = plt.get_cmap("tab20")(np.arange(fit.ds.K) % 20)
    for p, lab in zip(fit.positions, fit.labels):
        ax.scatter(p[:, i], p[:, j], c=colours[lab], s=4, zorder=3)
    for k in range(fit.ds.K):
        S = fit.ds.sigma[k][np.ix_([i, j], [i, j])]
        w, V = np.linalg.eigh(S)
        angle = np.degrees(np.arctan2(V[1, 1], V[0, 1]))
        ax.add_patch(Ellipse(fit.ds.mu[k][[i, j]], 4 * np.sqrt(w[1]), 4 * np.sqrt(w[0]), angle=angle,
                             fill=False, color=colours[k], lw=1.2, zorder=4))
    if rollouts:
        for p in fit.positions:
            r = fit.ds.rollout(p[0], 0.01, 3000, 1e-3)
            ax.plot(r[:, i], r[:, j], "r-", lw=1.2, zorder=5)
    ax.plot(*fit.attractor[[i, j]], "k*", ms=12, zorder=6)
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_title(title or f"{fit.ds.name}: K = {fit.ds.K}")
    return ax
