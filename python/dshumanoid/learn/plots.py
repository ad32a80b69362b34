"""Figures of a learned LPV-DS in the style of the paper's Fig. 6: the demonstrations coloured by
cluster, the Gaussians as 2-sigma ellipses, and the streamlines of the DS with rollouts from the
demonstrations' starts. 2-D models only (a 3-D model is shown in its first two coordinates
through `dims`)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["plot_lpvds"]


def _with_unit(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def plot_lpvds(fit, ax=None, *, dims: Sequence[int] = (0, 1), grid: int = 60, margin: float = 0.15,
               rollouts: bool = True, title: str | None = None, units: str = "", colorbar: bool = True,
               legend: bool = True, density: float = 1.2, rollout_dt: float | None = None,
               rollout_steps: int | None = None, rollout_tolerance: float | None = None):
    """Draw `fit` (an LpvDsFit from fit_lpvds) on a matplotlib Axes (created when None); returns it.

    dims: the two coordinates shown (the others are held at the attractor's values for the
    streamlines). grid: streamline grid points per axis. margin: fraction of the data's extent
    added around it. units: the positions' unit for the axis labels, e.g. "mm" for LASA ("" for
    none); the speed's colour bar is then in units/s. colorbar: a colour bar of the streamlines'
    speed beside the Axes. legend: a legend of demonstrations, Gaussians, streamlines, rollouts
    and attractor. density: the streamlines' density (matplotlib's streamplot; fewer below 1).
    rollout_dt [s], rollout_steps, rollout_tolerance [L]: the rollouts' Euler step, step limit and stop
    distance; None: metrics.rollout_settings of the fit's demos (the model's dt when known, else 0.01 s;
    steps for 5x the longest demo at its median speed; 1e-3 of the extent, at most 1e-3).
    The demonstration points and the ellipses share their cluster's colour.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Ellipse

    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 6), layout="constrained")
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
    greys = ListedColormap(plt.get_cmap("Greys")(np.linspace(0.3, 1.0, 256)))  # the slowest lines stay visible
    stream = ax.streamplot(xs, ys, vel[:, i].reshape(gx.shape), vel[:, j].reshape(gx.shape), color=speed,
                           cmap=greys, density=density, linewidth=0.6, arrowsize=0.7)
    stream.lines.set_label("DS streamlines (shade: speed)")
    if colorbar:
        ax.figure.colorbar(stream.lines, ax=ax, label=_with_unit("speed", f"{units}/s" if units else ""),
                           fraction=0.046, pad=0.03)
    colours = plt.get_cmap("tab20")(np.arange(fit.ds.K) % 20)
    # one scatter for all demonstrations, so that they are one legend entry
    labels = np.concatenate([np.asarray(lab, dtype=int) for lab in fit.labels])
    ax.scatter(X[:, i], X[:, j], c=colours[labels], s=4, zorder=3, label="demonstrations (colour: cluster)")
    for k in range(fit.ds.K):
        S = fit.ds.sigma[k][np.ix_([i, j], [i, j])]
        w, V = np.linalg.eigh(S)
        angle = np.degrees(np.arctan2(V[1, 1], V[0, 1]))
        ax.add_patch(Ellipse(fit.ds.mu[k][[i, j]], 4 * np.sqrt(w[1]), 4 * np.sqrt(w[0]), angle=angle,
                             fill=False, color=colours[k], lw=1.2, zorder=4,
                             label=f"Gaussians (2-sigma, K = {fit.ds.K})" if k == 0 else "_nolegend_"))
    if rollouts:
        from .metrics import rollout_settings

        auto = rollout_settings(fit.positions, fit.ds.dt if fit.ds.dt > 0 else None, velocity=fit.ds)
        settings = (auto["dt"] if rollout_dt is None else rollout_dt,
                    auto["max_steps"] if rollout_steps is None else rollout_steps,
                    auto["tolerance"] if rollout_tolerance is None else rollout_tolerance)
        for n, p in enumerate(fit.positions):
            r = fit.ds.rollout(p[0], *settings)
            ax.plot(r[:, i], r[:, j], "r-", lw=1.2, zorder=5,
                    label="rollouts from the demo starts" if n == 0 else "_nolegend_")
    ax.plot(*fit.attractor[[i, j]], "k*", ms=12, zorder=6, label="attractor x*")
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(_with_unit(f"$x_{i + 1}$", units))
    ax.set_ylabel(_with_unit(f"$x_{j + 1}$", units))
    ax.set_title(title or f"{fit.ds.name}: K = {fit.ds.K}")
    if legend:
        # below the Axes: the streamlines fill the whole plot, so no place inside is free
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8, frameon=False)
    return ax
