"""Arguments no compiled overload takes: a ValueError/TypeError naming the argument and what it
expected, never pybind11's generic message that prints the whole input (issue 11)."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core import ik


@pytest.fixture(scope="module")
def icub():
    m = models.load_icub()
    return m, m.create_data(), models.standing_configuration(m)


def test_wrong_shapes_name_the_argument_and_do_not_print_it(icub):
    m, d, q0 = icub
    with pytest.raises(ValueError, match=r"forward_kinematics\(\): argument 'q' must have shape \(n,\), got shape \(1, 39\)") as e:
        dsh.forward_kinematics(m, d, q0[None, :])
    assert "array(" not in str(e.value) and "incompatible" not in str(e.value)
    with pytest.raises(ValueError, match=r"quat_log\(\): argument 'q' must have shape \(4,\), got shape \(\)"):
        dsh.quat_log(np.array(1.0))
    with pytest.raises(TypeError, match=r"quat_log\(\): argument 'q' must be a numeric array, got dtype <U3"):
        dsh.quat_log("abc")


def test_wrong_kinds_and_keywords_are_named(icub):
    m, d, q0 = icub
    solver = ik.WholeBodyIk(m)
    data = solver.create_data()
    with pytest.raises(TypeError, match=r"set_target\(\): unknown keyword argument\(s\) 'orientation'"):
        solver.set_target(data, "left_hand", orientation=np.array([1.0, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"set_target\(\): argument 'position' must have shape \(3,\), got shape \(4,\)"):
        solver.set_target(data, "left_hand", position=np.zeros(4))
    with pytest.raises(TypeError, match=r"solve\(\): argument 'data' must be an IkData, got RobotData"):
        solver.solve(d, q0)
    with pytest.raises(TypeError, match=r"__init__\(\): argument 'tolerance' must be a number, got str"):
        ik.TaskSpec("com", "com", tolerance="tight")


def test_good_calls_are_unchanged(icub):
    m, d, q0 = icub
    dsh.forward_kinematics(m, d, q0)
    assert np.all(np.isfinite(dsh.frame_placement(m, d, "l_sole")))
    np.testing.assert_array_equal(dsh.quat_log(np.array([1.0, 0, 0, 0])), np.zeros(3))
    assert ik.TaskSpec("com", "com").name == "com"
