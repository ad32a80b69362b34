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
         "follow_threshold", "release_time", "auto_grasp", "auto_lift", "collision_check",
         "approach_offset", "closing_rate", "sync_rate", "F_max", "k_F", "k_G", "max_offset")


def same(a, b):
    for k in ATTRS:
        assert getattr(a, k) == getattr(b, k), k
    np.testing.assert_array_equal(a.box_size, b.box_size)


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
    for k in ATTRS + ("box_size",):
        assert f"{k}:" in text, k
    same(GraspControllerSettings.from_yaml_string(text), d)
    same(GraspControllerSettings.from_yaml_string(""), d)  # empty document: the defaults
    # the defaults as documented in controller.hpp's YAML block and in the stub's docstrings
    block = [line[3:].split("#")[0] for line in
             (ROOT / "cpp/include/dshumanoid/control/controller.hpp").read_text().splitlines()
             if re.match(r"^///   \w+: ", line)]
    assert {line.split(":")[0].strip() for line in block} == set(ATTRS + ("box_size",))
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
    with pytest.raises(ValueError, match="cannot read"):
        GraspControllerSettings.from_yaml(str(tmp_path / "missing.yaml"))


def test_loaded_settings_drive_the_controller(icub, tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("dt: 0.01\nbox_size: [0.12, 0.20, 0.12]\ncollision_check: false\n")
    s = GraspControllerSettings.from_yaml(str(p))
    q0 = models.standing_configuration(icub)
    c = GraspController(icub, q0, models.foot_patches(icub), None, s)
    assert c.settings.dt == 0.01 and not c.settings.collision_check
    bad = GraspControllerSettings.from_yaml_string("dt: -1\n")  # ranges: checked by the controller
    with pytest.raises(ValueError):
        GraspController(icub, q0, models.foot_patches(icub), None, bad)
