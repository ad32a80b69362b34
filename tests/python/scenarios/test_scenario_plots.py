"""The scenarios' figures follow the plot conventions (tests/python/figure_checks.py): grasp.draw on
a 1 s run with one event, model_summary.draw_standing on the standing iCub."""
import pytest

from figure_checks import figure_problems

pytest.importorskip("matplotlib", reason="matplotlib is a dependency")

from dshumanoid import models  # noqa: E402
from dshumanoid.scenarios import grasp, model_summary  # noqa: E402


@pytest.fixture(scope="module")
def short_run():
    # a person nudges the box 1 cm at 0.3 s and lets go at 0.5 s: two events in 1 s of simulation
    return grasp.run(1.0, script=False, moves=(("idle", 0.3, (0.0, 0.01, 0.0), 0.2),))


def test_grasp_figure_is_labelled_and_names_its_events(short_run, tmp_path):
    log, metrics = short_run
    metrics = dict(metrics, events=metrics["events"] + [{"t": 0.8, "what": "a second event"}])
    fig = grasp.draw(log, metrics)
    assert figure_problems(fig, unitless={"controller phase"}) == []
    panels = [a for a in fig.axes if a.get_ylabel()]
    units = sorted({label[label.index("[") + 1:label.index("]")] for label in (a.get_ylabel() for a in panels)
                    if "[" in label})
    assert units == ["-", "N", "m", "rad"], units  # hand/CoM/lift [m], force [N], sync [-], orientation [rad]
    assert fig.axes[4].get_xlabel() == "time [s]"  # the bottom panel's, shared by all
    (legend,) = fig.legends
    entries = [t.get_text() for t in legend.get_texts()]
    assert len(entries) == 3 and entries[0].startswith("E1 at 0.30 s: person moves the box")
    assert entries[1] == "E2 at 0.50 s: person lets go of the box"
    assert entries[2] == "E3 at 0.80 s: a second event"
    numbers = [t.get_text() for a in fig.axes for t in a.texts]
    assert numbers == ["E1", "E2", "E3"]  # each event line is numbered on the top panel
    event_lines = [ln for a in fig.axes for ln in a.lines if ln.get_label().startswith("E")]
    assert len(event_lines) == 3 * 5  # each event on the 5 panels
    grasp.plot(log, metrics, tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_grasp_figure_without_events_has_no_event_legend(short_run):
    log, metrics = short_run
    fig = grasp.draw(log, dict(metrics, events=[]))
    assert fig.legends == []
    assert figure_problems(fig, unitless={"controller phase"}) == []


def test_standing_figure_is_labelled(icub, tmp_path):
    q = models.standing_configuration(icub)
    fig = model_summary.draw_standing(icub, q)
    assert figure_problems(fig) == []
    ax3d = next(a for a in fig.axes if hasattr(a, "get_zlabel"))
    assert (ax3d.get_xlabel(), ax3d.get_ylabel(), ax3d.get_zlabel()) == ("x [m]", "y [m]", "z [m]")
    (legend,) = fig.legends
    entries = [t.get_text() for t in legend.get_texts()]
    assert entries == ["kinematic tree (body to parent)", "body origins", "key frames' x axis", "key frames' y axis",
                       "key frames' z axis", "centre of mass", "CoM projection on the ground"]
    names = {t.get_text().strip() for t in ax3d.texts}
    assert names == {f for f in model_summary.KEY_FRAMES if f in icub.frame_names}
    assert len([c for c in ax3d.collections if c.get_label() == "key frames' x axis"]) == 1  # one quiver per axis
    model_summary.plot_standing(icub, q, tmp_path / "s.png")
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
