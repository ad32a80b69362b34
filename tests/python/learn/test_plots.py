"""plot_lpvds follows the plot conventions (tests/python/figure_checks.py): labelled axes with the
positions' unit, a speed colour bar, a legend of every element; and the checker itself catches
a figure that lacks them."""
import numpy as np
import pytest

from figure_checks import figure_problems

matplotlib = pytest.importorskip("matplotlib", reason="matplotlib is a dependency")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from dshumanoid import learn  # noqa: E402
from dshumanoid.learn import example  # noqa: E402


@pytest.fixture(scope="module")
def fit():
    return example.learn_example_lpvds()  # planar demonstrations in [m], < 1 s


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_plot_lpvds_with_units_has_labels_colour_bar_and_legend(fit):
    fig, ax = plt.subplots()
    assert learn.plot_lpvds(fit, ax, units="m") is ax
    assert figure_problems(fig) == []
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("$x_1$ [m]", "$x_2$ [m]")
    (cbar_ax,) = [a for a in fig.axes if a is not ax]
    assert cbar_ax.get_ylabel() == "speed [m/s]"
    entries = legend_texts(ax)
    for part in ("streamlines", "demonstrations", "Gaussians", "rollouts", "attractor"):
        assert sum(part in e for e in entries) == 1, (part, entries)
    assert f"K = {fit.K}" in next(e for e in entries if "Gaussians" in e)


def test_plot_lpvds_keeps_its_old_calls(fit):
    ax = learn.plot_lpvds(fit)  # no Axes, no units: as before, the coordinates are named without a unit
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("$x_1$", "$x_2$")
    assert figure_problems(ax.figure, unitless={"$x_1$", "$x_2$", "speed"}) == []
    assert len(ax.lines) == len(fit.positions) + 1  # one line per rollout + the attractor
    fig, ax = plt.subplots()
    learn.plot_lpvds(fit, ax, dims=(1, 0), grid=20, margin=0.1, rollouts=False, title="t", units="mm")
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == ("$x_2$ [mm]", "$x_1$ [mm]", "t")
    assert not any("rollouts" in e for e in legend_texts(ax))
    assert figure_problems(fig) == []


def test_the_checker_flags_a_plot_without_colour_bar_legend_or_label(fit):
    fig, ax = plt.subplots()
    learn.plot_lpvds(fit, ax, units="m", colorbar=False, legend=False)
    problems = figure_problems(fig)
    assert any("without a colour bar" in p for p in problems), problems
    assert any("'demonstrations (colour: cluster)' (PathCollection) is not in a legend" in p for p in problems)
    fig, ax = plt.subplots()
    learn.plot_lpvds(fit, ax, units="m")
    ax.set_ylabel("")
    assert figure_problems(fig) == [f"'{ax.get_title()}': no y label"]


def test_the_checker_on_small_figures():
    fig, ax = plt.subplots()
    t = np.linspace(0.0, 1.0, 5)
    ax.plot(t, t, "r-", label="first")
    ax.plot(t, 2 * t, "r-", label="_nolegend_")  # continues "first" in its style: covered
    ax.plot(t, 3 * t, "b-", label="_nolegend_")  # another style, no entry: a gap
    ax.axvline(0.5, label="an event")
    ax.legend()
    ax.set(xlabel="t [s]", ylabel="position")
    problems = figure_problems(fig)
    assert problems == ["'position': y label 'position' has no [unit]",
                        "'position': the series '_nolegend_' (Line2D) is not in a legend"], problems
    assert figure_problems(fig, unitless={"position"}) == ["'position': the series '_nolegend_' (Line2D) is not in a legend"]

    fig, ax = plt.subplots()
    ax.plot(t, t, label="x")
    ax.axvline(0.5)  # an unlabelled event line
    ax.set(xlabel="t [s]", ylabel="x [m]")
    ax.legend()
    assert figure_problems(fig) == ["'x [m]': an event line at x = 0.5 has no legend entry"]

    fig, axes = plt.subplots(2, 1, sharex=True)  # the x label of the bottom Axes serves both
    axes[0].plot(t, t)
    axes[1].plot(t, t)
    axes[0].set_ylabel("a [m]")
    axes[1].set(ylabel="b [m]", xlabel="t [s]")
    twin = axes[1].twinx()
    twin.plot(t, -t, label="c")
    twin.set_ylabel("c [N]")
    assert figure_problems(fig) == ["'b [m]': the series '_child0' (Line2D) is not in a legend",
                                    "'c [N]': the series 'c' (Line2D) is not in a legend"]
    mesh = axes[0].pcolormesh(np.eye(3))
    assert figure_problems(fig)[-1] == "'a [m]': '_child1' is coloured by a value without a colour bar"
    fig.colorbar(mesh, ax=axes[0], label="density [1/m^2]")
    assert all("colour bar" not in p for p in figure_problems(fig))


def test_rollout_settings_of_the_plot_are_options(fit):
    def rollout_lines(ax):
        return [line for line in ax.get_lines() if line.get_color() == "r"]

    _, ax = plt.subplots()
    learn.plot_lpvds(fit, ax, rollout_dt=0.01, rollout_steps=10, colorbar=False)
    assert {len(line.get_xdata()) for line in rollout_lines(ax)} == {11}  # x0 and 10 steps
    _, ax = plt.subplots()
    learn.plot_lpvds(fit, ax, colorbar=False)  # scaled to the demos: every rollout reaches the attractor
    for line in rollout_lines(ax):
        end = np.array([line.get_xdata()[-1], line.get_ydata()[-1]])
        assert np.linalg.norm(end - fit.attractor) < 1e-3
