"""Walking driven by a source in the controller (issue 14 parts 4-5), success read from MuJoCo: the walk-DS
to a target (`dshumanoid run walk`: walk there, a push on the way, turn, stop) and guided walking (a person's
force-limited springs on the hands lead the robot along a path). Each has a twin that breaks the behaviour
and checks that the same check then fails."""
import functools
import json
import subprocess
import sys

import numpy as np
import pytest

from dshumanoid.scenarios import guided_walk, walk_to


@functools.lru_cache(maxsize=None)
def run_walk_cli(out):
    p = subprocess.run([sys.executable, "-m", "dshumanoid", "run", "walk", "--no-video", "--out", out],
                       capture_output=True, text=True, timeout=900)
    return p


def test_run_walk_reaches_the_target_through_the_walk_ds(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk")
    p = run_walk_cli(str(out))
    assert p.returncode == 0, p.stdout + p.stderr
    m = json.loads((out / "walk_metrics.json").read_text())
    assert {"success", "failure_mode", "fell", "steps", "mean_speed_mps", "rms_speed_error_mps"} <= set(m)
    assert m["success"] is True and m["failure_mode"] == "" and m["fell"] is False, m
    # from MuJoCo: the CoM at the target, facing the heading, standing at the end
    assert m["target_error_m"] <= walk_to.TARGET_TOL_M and m["heading_error_rad"] <= walk_to.HEADING_TOL_RAD, m
    assert m["stopped"] and m["steps"] >= 10, m
    assert (out / "walk_plots.png").stat().st_size > 0 and not (out / "walk.mp4").exists()


def test_without_walking_speed_the_walk_ds_does_not_reach_the_target():
    # the behaviour broken: the walking speed limits 0 (the walk-DS's request saturates to nothing)
    _, m = walk_to.run(duration=10.0, pushes=(), walk_speed_limits=np.array([0.0, 0.0, 1.0]))
    assert not m["success"] and m["target_error_m"] > walk_to.TARGET_TOL_M, m


SHORT_PATH = guided_walk.PersonPath(points=((0.0, 0.0), (0.6, 0.0), (0.6, 0.4)), start=3.0)


@functools.lru_cache(maxsize=None)
def guided(gain, arm_compliance=guided_walk.GUIDANCE["arm_compliance"]):
    return guided_walk.run(path=SHORT_PATH, guidance={"gain": gain, "arm_compliance": arm_compliance})[1]


def test_guided_walk_follows_the_person():
    m = guided(guided_walk.GUIDANCE["gain"])
    assert {"success", "failure_mode", "mean_speed_mps", "rms_speed_error_mps", "steps", "fell"} <= set(m)
    assert not m["fell"], m
    assert m["progress_m"] >= guided_walk.FOLLOW_SHARE * SHORT_PATH.length, m
    assert m["lag_s"] <= guided_walk.MAX_LAG_S and m["success"], m


def test_guided_walk_follows_the_person_along_the_issues_path():
    # measured: 2.93 of 3 m through both turns, lag 0.70 s, tilt <= 0.172 rad, no fall
    m = guided_walk.run()[1]
    assert not m["fell"] and m["success"] and m["lag_s"] <= guided_walk.MAX_LAG_S, m


def test_without_the_tilt_answers_it_falls_on_the_issues_path():
    # the behaviour broken: no CoM lead and neither trunk nor swing foot turned against the measured tilt
    # (session 15's walk); measured: falls at 32.9 s, 2.87 m along
    m = guided_walk.run(com_lead=0.0, trunk_tilt_gain=0.0, swing_level_gain=0.0)[1]
    assert m["fell"] or not m["success"], m


def test_guided_walk_with_gain_zero_does_not_follow():
    # the behaviour broken: guidance gain 0 (the hands' displacement is ignored)
    m = guided(0.0)
    assert m["fell"] or m["progress_m"] < guided_walk.FOLLOW_SHARE * SHORT_PATH.length, m


def test_guided_walk_with_stiff_arms_does_not_follow():
    # the behaviour broken: no arm admittance, the servos' own deflection (0.2-0.4 mm/N) is all the
    # displacement there is; the robot leans into the pull instead of walking (as before the admittance)
    m = guided(guided_walk.GUIDANCE["gain"], 0.0)
    assert m["fell"] or m["progress_m"] < guided_walk.FOLLOW_SHARE * SHORT_PATH.length, m


def test_bad_guidance_and_target_name_the_argument():
    code = ("from dshumanoid.scenarios import walk; from dshumanoid import models; m = models.load_icub(); "
            "c = walk.make_controller(m, models.standing_configuration(m), collision=False); ")
    for call, message in (("c.request_guided_walk(gain=-1.0)", "guided walk: gain must be >= 0 and finite, got -1"),
                          ("c.request_walk_to(1.0, float('nan'))", "walk_to: target must be finite"),
                          ("c.request_walk_to(1.0, 0.0, max_speed=0.0)", "walk_to: max_speed must be positive")):
        p = subprocess.run([sys.executable, "-c", code + call], capture_output=True, text=True, timeout=300)
        assert p.returncode != 0 and message in p.stderr, (call, p.stderr)
