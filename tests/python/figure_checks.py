"""The project's plot conventions, checked on a drawn matplotlib Figure (used by the plot tests and,
as source injected into the kernel, by the notebook test):

- every Axes has an x label (its own or one of an Axes sharing its x axis), a y label (and a z
  label in 3-D), each with a unit in brackets unless the test names it unitless;
- an Axes (with its twins) drawing more than one series has every series in a legend; a series
  labelled "_nolegend_" counts when it has the style of a line in the legend (a continuation,
  e.g. the second rollout);
- every vertical line across an Axes (an event, axvline) has its own label in a legend;
- every artist whose colour encodes a value (a colour array) has a colour bar with a label (and
  a [unit], unless unitless).

`figure_problems(fig)` returns the list of what is missing (empty: the figure follows them).
"""
from __future__ import annotations

import re

UNIT = re.compile(r"\[[^\]]+\]")


def _colorbar_axes(fig):
    return [ax for ax in fig.axes if hasattr(ax, "_colorbar")]


def _series(ax):
    """Lines and collections with data (legend proxies are not added to the Axes)."""
    out = [ln for ln in ax.lines if len(ln.get_xdata()) > 0]
    for c in ax.collections:
        if len(c.get_paths()) > 0 or len(c.get_offsets()) > 0:
            out.append(c)
    return out


def _is_event(line, ax):
    """A vertical line across the Axes (axvline): x in data, y in Axes coordinates."""
    x = list(line.get_xdata())
    return len(x) == 2 and x[0] == x[1] and line.get_transform() == ax.get_xaxis_transform()


def _style(artist):
    from matplotlib.colors import to_rgba
    from matplotlib.lines import Line2D

    if isinstance(artist, Line2D):
        return ("line", to_rgba(artist.get_color()), artist.get_linestyle(), artist.get_marker())
    return None


def _legend_entries(legends):
    """(texts, styles) of the given legends' entries."""
    texts, styles = set(), set()
    for lg in legends:
        handles = lg.legend_handles if hasattr(lg, "legend_handles") else lg.legendHandles  # renamed in 3.7
        for text, handle in zip(lg.get_texts(), handles):
            texts.add(text.get_text())
            styles.add(_style(handle))
    return texts, styles


def _name(ax):
    return repr(ax.get_title() or ax.get_ylabel() or ax.get_label() or "untitled Axes")


def figure_problems(fig, unitless=()) -> list[str]:
    """What `fig` lacks of the conventions above; labels listed in `unitless` need no [unit]."""
    problems: list[str] = []
    cbar_axes = _colorbar_axes(fig)
    plot_axes = [ax for ax in fig.axes if ax not in cbar_axes]

    def check_label(ax, which, text):
        if not text.strip():
            problems.append(f"{_name(ax)}: no {which} label")
        elif text not in unitless and not UNIT.search(text):
            problems.append(f"{_name(ax)}: {which} label {text!r} has no [unit]")

    for ax in plot_axes:
        siblings = ax.get_shared_x_axes().get_siblings(ax)
        xlabel = ax.get_xlabel() or next((s.get_xlabel() for s in siblings if s.get_xlabel()), "")
        check_label(ax, "x", xlabel)
        check_label(ax, "y", ax.get_ylabel())
        if hasattr(ax, "get_zlabel"):
            check_label(ax, "z", ax.get_zlabel())

    # twins (same place on the figure) share their legends
    groups: dict = {}
    for ax in plot_axes:
        groups.setdefault(tuple(round(v, 6) for v in ax.get_position().bounds), []).append(ax)
    for group in groups.values():
        series = [(s, ax) for ax in group for s in _series(ax)]
        legends = [ax.get_legend() for ax in group if ax.get_legend() is not None] + list(fig.legends)
        texts, styles = _legend_entries(legends)
        for s, ax in series:
            label, name = s.get_label(), _name(ax)
            if hasattr(s, "get_xdata") and _is_event(s, ax):
                if label.startswith("_") or label not in texts:
                    problems.append(f"{name}: an event line at x = {s.get_xdata()[0]} has no legend entry")
            elif len(series) > 1 and label not in texts:
                if not (label == "_nolegend_" and _style(s) is not None and _style(s) in styles):
                    problems.append(f"{name}: the series {label!r} ({type(s).__name__}) is not in a legend")

    for ax in plot_axes:
        for mappable in list(ax.collections) + list(ax.images):
            if mappable.get_array() is None:
                continue  # colours given directly, not a value through a colour map
            cb = getattr(mappable, "colorbar", None)
            if cb is None:
                problems.append(f"{_name(ax)}: {mappable.get_label()!r} is coloured by a value without a colour bar")
            else:
                check_label(ax, f"colour bar ({mappable.get_label()!r})", cb.ax.get_ylabel() or cb.ax.get_xlabel())
    return problems
