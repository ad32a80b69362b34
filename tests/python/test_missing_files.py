"""A missing file or folder is FileNotFoundError (as open() raises) from every loader, C++ or Python,
naming the path; the C++ core's other bad-input errors stay ValueError, in Python spelling."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid._core.control import GraspControllerSettings, RobotDescription
from dshumanoid.learn import lasa_shape_names, load_demonstrations, load_lasa_shape

LOADERS = {
    "RobotModel.from_urdf": lambda p: dsh.RobotModel.from_urdf(p / "robot.urdf"),
    "LpvDS.load (file)": lambda p: dsh.ds.LpvDS.load(p / "model.yml"),
    "LpvDS.load (folder)": lambda p: dsh.ds.LpvDS.load(p / "folder"),
    "LpvDS.from_text_folder": lambda p: dsh.ds.LpvDS.from_text_folder(p / "folder"),
    "LpvDS.from_ds_opt_yaml": lambda p: dsh.ds.LpvDS.from_ds_opt_yaml(p / "model.yml"),
    "RobotDescription.from_yaml": lambda p: RobotDescription.from_yaml(str(p / "robot.yaml")),
    "GraspControllerSettings.from_yaml": lambda p: GraspControllerSettings.from_yaml(str(p / "settings.yaml")),
    "load_lasa_shape": lambda p: load_lasa_shape("Angle", p / "lasa"),
    "lasa_shape_names": lambda p: lasa_shape_names(p / "lasa"),
    "load_demonstrations": lambda p: load_demonstrations([p / "demo.csv"]),
}


@pytest.mark.parametrize("name", LOADERS)
def test_a_missing_path_is_file_not_found_naming_it(name, tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError) as error:
        LOADERS[name](missing)
    assert str(missing) in str(error.value), error.value


def test_a_missing_file_inside_a_model_folder_is_file_not_found(tmp_path):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "dimensions").write_text("1 2\n")
    with pytest.raises(FileNotFoundError, match=r"missing file 'Priors'"):
        dsh.ds.LpvDS.from_text_folder(tmp_path / "m")


def test_other_bad_input_stays_value_error_in_python_spelling():
    with pytest.raises(ValueError, match=r"pass check_stability=False to accept") as error:
        dsh.ds.LpvDS(priors=[1.0], mu=[[0.0, 0.0]], sigma=[np.eye(2)], A=[np.diag([1.0, -1.0])], attractor=[0.0, 0.0])
    assert "check_stability = false" not in str(error.value)
    assert not isinstance(error.value, FileNotFoundError)
