"""The success plot of a campaign: each trial a point in a plane of two of its parameters, a green
circle when it succeeded, else a marker of its failure mode."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

_MARKERS = ("x", "s", "^", "v", "D", "P", "*", "<", ">", "h")


def plot_success(campaign, rows: Sequence[Mapping], path: str | Path) -> None:
    """One panel per pair of campaign.plot_pairs (default: the first two numeric parameters)."""
    from matplotlib.figure import Figure

    pairs = list(campaign.plot_pairs)
    if not pairs:
        numeric = [k for k, v in rows[0].items() if isinstance(v, (int, float)) and not isinstance(v, bool)
                   and k not in ("trial", "seed", "wall_s")]
        pairs = [tuple(numeric[:2])] if len(numeric) >= 2 else []
    modes = sorted({r["failure_mode"] for r in rows if not r["success"]})
    n = max(1, len(pairs))
    fig = Figure(figsize=(5.2 * n, 4.6))
    axes = fig.subplots(1, n, squeeze=False)[0]
    ok = [r for r in rows if r["success"]]
    for ax, (a, b) in zip(axes, pairs):
        ax.scatter([r[a] for r in ok], [r[b] for r in ok], marker="o", facecolors="none", edgecolors="tab:green",
                   label=f"success ({len(ok)})")
        for k, mode in enumerate(modes):
            sel = [r for r in rows if not r["success"] and r["failure_mode"] == mode]
            ax.scatter([r[a] for r in sel], [r[b] for r in sel], marker=_MARKERS[k % len(_MARKERS)],
                       color=f"C{(k + 3) % 10}", label=f"{mode} ({len(sel)})")
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.grid(alpha=0.3)
    if pairs:
        axes[0].legend(fontsize=8)
    rate = len(ok) / len(rows) if rows else 0.0
    fig.suptitle(f"campaign {campaign.name}: {len(ok)}/{len(rows)} trials succeeded ({100 * rate:.0f} %)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
