"""GraspControllerSettings from YAML (issue 5: "parameters in a typed settings object, loadable from YAML")."""
import re
from pathlib import Path

import numpy as np
import pytest

from dshumanoid import models
from dshumanoid._core.control import GraspController, GraspControllerSettings

ROOT = Path(__file__).resolve().parents[3]
ATTRS = ("dt", "ik_iterations", "feasibility_iterations", "check_period", "reach_tolerance",
         "reach_orientation_tolerance", "approach_tolerance", "grasp_time", "lift_height", "lift_duration",
         "release_time", "auto_grasp", "auto_lift", "collision_check", "collision_hold_chains", "ik_collision_distance",
         "ik_collision_margin",
         "approach_offset", "closing_rate", "sync_rate", "F_max", "k_F", "k_G", "max_offset", "hold_admittance",
         "hold_deadband", "max_pull", "pull_time", "follow_lag", "max_speed", "max_bow", "servo_stiffness", "slip_distance", "slip_gain", "max_squeeze", "slip_angle", "lost_distance",
         "lost_angle", "place_speed", "place_depth", "place_share", "place_reach", "place_level_rate", "servo_damping", "step_time", "swing_height", "sideways_lift", "com_lead", "trunk_tilt_gain", "swing_level_gain", "footstep_feedback", "max_footstep_adjustment",
         "feedback_after_steps", "walk_start_steps", "walk_stop_steps", "step_width", "swing_weight", "error_bias_rate",
         "feedback_deadband", "walk_compliance", "walk_compliance_deadband",
         "walk_landing_correction_rate")
VECTORS = ("box_size", "walk_speed_limits", "walk_velocity_rate")


def same(a, b):
    for k in ATTRS:
        assert getattr(a, k) == getattr(b, k), k
    for k in VECTORS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


def test_file_overrides_and_keeps_defaults(tmp_path):
    p = tmp_path / "grasp.yaml"
    p.write_text("# scenario settings\ndt: 0.01\nik_iterations: 5\nbox_size: [0.12, 0.2, 0.12]\n"
                 "reach_tolerance: 0.03\nauto_lift: false\nF_max: 12\n")
    s = GraspControllerSettings.from_yaml(str(p))
    assert s.dt == 0.01 and s.ik_iterations == 5 and s.reach_tolerance == 0.03
    assert s.auto_lift is False and s.F_max == 12.0
    np.testing.assert_allclose(s.box_size, [0.12, 0.2, 0.12])
    d = GraspControllerSettings()
    assert s.lift_height == d.lift_height and s.k_F == d.k_F


def test_defaults_documented_and_round_trip():
    d = GraspControllerSettings()
    text = d.to_yaml()
    for k in ATTRS + VECTORS:
        assert f"{k}:" in text, k
    same(GraspControllerSettings.from_yaml_string(text), d)
    same(GraspControllerSettings.from_yaml_string(""), d)  # empty document: the defaults
    # the defaults as documented in controller.hpp's YAML block and in the stub's docstrings
    block = [line[3:].split("#")[0] for line in
             (ROOT / "cpp/include/dshumanoid/control/controller.hpp").read_text().splitlines()
             if re.match(r"^///   \w+: ", line)]
    assert {line.split(":")[0].strip() for line in block} == set(ATTRS + VECTORS)
    same(GraspControllerSettings.from_yaml_string("\n".join(block)), d)
    stub = (ROOT / "python/dshumanoid/_core/control.pyi").read_text()
    stub = stub[stub.index("class GraspControllerSettings"):]
    documented = dict(re.findall(r"\n    (\w+): (?:int|float)\n    \"\"\"[^\"]*?\((-?[0-9.e-]+)[;)]", stub))
    assert {"dt", "ik_iterations", "feasibility_iterations", "check_period", "F_max", "k_F"} <= set(documented)
    for k, v in documented.items():
        assert getattr(d, k) == pytest.approx(float(v)), (k, getattr(d, k), v)
    s = GraspControllerSettings()
    s.dt, s.auto_grasp, s.box_size, s.k_G = 0.002, False, np.array([0.1, 0.3, 0.2]), 1.0 / 3.0
    same(GraspControllerSettings.from_yaml_string(s.to_yaml()), s)


@pytest.mark.parametrize("text,key", [
    ("dt: 0.005\nbogus_gain: 1\n", "bogus_gain"),
    ("box: {size: [0.1, 0.1, 0.1]}\n", "box"),
    ("dt: fast\n", "dt"),
    ("dt: '0.005'\n", "dt"),
    ("dt: true\n", "dt"),
    ("dt: [0.005]\n", "dt"),
    ("dt: .nan\n", "dt"),
    ("dt:\n", "dt"),
    ("ik_iterations: 2.5\n", "ik_iterations"),
    ("ik_iterations: three\n", "ik_iterations"),
    ("auto_grasp: 1\n", "auto_grasp"),
    ("auto_grasp: maybe\n", "auto_grasp"),
    ("left_hand_frame: l_hand\n", "left_hand_frame"),  # frames come from the robot description
    ("box_size: [0.1, 0.1]\n", "box_size"),
    ("box_size: [0.1, x, 0.1]\n", "box_size"),
    ("box_size: 0.1\n", "box_size"),
])
def test_unknown_key_or_wrong_type_raises_value_error_naming_the_key(text, key):
    with pytest.raises(ValueError, match=f"'{key}"):
        GraspControllerSettings.from_yaml_string(text)


def test_bad_documents(tmp_path):
    with pytest.raises(ValueError, match="mapping"):
        GraspControllerSettings.from_yaml_string("- dt\n- 0.005\n")
    with pytest.raises(ValueError, match="parse"):
        GraspControllerSettings.from_yaml_string("dt: [0.005\n")
    with pytest.raises(FileNotFoundError, match="no such file"):
        GraspControllerSettings.from_yaml(str(tmp_path / "missing.yaml"))
    with pytest.raises(ValueError, match="is a directory"):
        GraspControllerSettings.from_yaml(str(tmp_path))
    # a repeated key is an error, not first- or last-wins
    with pytest.raises(ValueError, match=r"key 'dt' appears twice \(lines 1 and 3\)"):
        GraspControllerSettings.from_yaml_string("dt: 0.01\nlift_height: 0.1\ndt: 0.02\n")
    # a quoted number says it is a string
    with pytest.raises(ValueError, match=r"expected a number, got '0.01' \(a quoted string\)"):
        GraspControllerSettings.from_yaml_string("dt: '0.01'\n")
    p = tmp_path / "bad.yaml"
    p.write_text("closing_rate: -5\n")
    with pytest.raises(ValueError, match=r"bad.yaml.*closing_rate must be in \(0, 1000\] \[1/s\], got -5"):
        GraspControllerSettings.from_yaml(str(p))


# The values a user found accepted (issue 11): each is refused by the loader and by the
# controller constructor, with the field, its range and the value in the message.
OUT_OF_RANGE = [("closing_rate", -5.0), ("approach_offset", -0.01), ("approach_tolerance", -0.03),
                ("hold_deadband", -3.0), ("slip_gain", 0.5), ("max_pull", 0.0), ("check_period", -0.01), ("grasp_time", 0.0), ("grasp_time", -1.0),
                ("lift_duration", 0.0), ("release_time", -1.0), ("dt", 0.0), ("sync_rate", 0.0), ("k_G", -2.0),
                ("F_max", -15.0), ("max_offset", -0.1), ("reach_tolerance", 0.0), ("feasibility_iterations", -1),
                ("feasibility_iterations", 0), ("ik_iterations", 0)]


@pytest.mark.parametrize("key,value", OUT_OF_RANGE)
def test_out_of_range_settings_are_refused(icub, key, value):
    with pytest.raises(ValueError, match=rf"{key} must be in .*, got {value:g}"):
        GraspControllerSettings.from_yaml_string(f"{key}: {value}\n")
    s = GraspControllerSettings()
    setattr(s, key, value)
    q0 = models.standing_configuration(icub)
    with pytest.raises(ValueError, match=rf"GraspControllerSettings.{key} must be in"):
        GraspController(icub, q0, models.foot_patches(icub), None, s)


@pytest.mark.parametrize("key", [k for k in ATTRS if isinstance(getattr(GraspControllerSettings(), k), float)])
def test_every_number_is_range_checked(icub, key):
    """No number escapes the one check: NaN and 1e300 are refused for every float field."""
    q0 = models.standing_configuration(icub)
    for v in (float("nan"), 1e300):
        s = GraspControllerSettings()
        setattr(s, key, v)
        with pytest.raises(ValueError, match=rf"GraspControllerSettings.{key} must be in"):
            GraspController(icub, q0, models.foot_patches(icub), None, s)
    s = GraspControllerSettings()
    s.box_size = np.array([0.1, -0.1, 0.1])
    with pytest.raises(ValueError, match=r"box_size\[1\] must be in \(0, 10\] \[m\], got -0.1"):
        GraspController(icub, q0, models.foot_patches(icub), None, s)


def test_loaded_settings_drive_the_controller(icub, tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("dt: 0.01\nbox_size: [0.12, 0.20, 0.12]\ncollision_check: false\n")
    s = GraspControllerSettings.from_yaml(str(p))
    q0 = models.standing_configuration(icub)
    c = GraspController(icub, q0, models.foot_patches(icub), None, s)
    assert c.settings.dt == 0.01 and not c.settings.collision_check
    bad = GraspControllerSettings()
    bad.dt = -1.0  # set as an attribute: the controller runs the same range check as the loader
    with pytest.raises(ValueError, match=r"dt must be in \(0, 1\] \[s\], got -1"):
        GraspController(icub, q0, models.foot_patches(icub), None, bad)


def test_an_ik_collision_margin_not_below_the_distance_is_refused_naming_both():
    with pytest.raises(ValueError, match=r"ik_collision_margin must be below ik_collision_distance = 0\.02"):
        GraspControllerSettings.from_yaml_string("ik_collision_distance: 0.02\nik_collision_margin: 0.02\n")
    s = GraspControllerSettings.from_yaml_string("ik_collision_distance: 0.02\nik_collision_margin: 0.004\n")
    assert (s.ik_collision_distance, s.ik_collision_margin) == (0.02, 0.004)
