"""dshumanoid: dynamical-system motion generation and whole-body control for humanoids (iCub).

Quaternions are (w, x, y, z) everywhere (see cpp/include/dshumanoid/math/quaternion.hpp).
NumPy arrays in and out; SI units.
"""
from . import _arguments, _core, _logging  # noqa: F401  (_logging: the NullHandler)

_arguments.install(_core)  # arguments no overload takes: errors naming the argument (before re-exporting)

from ._core.math import (  # noqa: E402
    quat_angular_velocity,
    quat_conjugate,
    quat_exp,
    quat_from_matrix,
    quat_identity,
    quat_integrate,
    quat_log,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
    rotation_log,
)
from ._core.model import (  # noqa: E402
    RobotData,
    RobotModel,
    center_of_mass,
    check_configuration,
    com_jacobian,
    forward_kinematics,
    frame_jacobian,
    frame_jacobians,
    frame_placement,
    integrate,
    static_joint_torques,
    update_frame_placements,
)
from . import _public  # noqa: E402
from ._core import math as _core_math, model as _core_model  # noqa: E402

_public.reexport(_core_math, __name__, [n for n in dir() if hasattr(_core_math, n) and not n.startswith("_")])
_public.reexport(_core_model, __name__, [n for n in dir() if hasattr(_core_model, n) and not n.startswith("_")])

from .conventions import (  # noqa: E402
    configuration_from_pinocchio,
    configuration_to_pinocchio,
    velocity_from_mujoco,
    velocity_from_pinocchio,
    velocity_to_mujoco,
    velocity_to_pinocchio,
)
from . import collision, control, conventions, ds, ik, learn, models, walking  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "RobotData",
    "RobotModel",
    "center_of_mass",
    "check_configuration",
    "collision",
    "com_jacobian",
    "control",
    "configuration_from_pinocchio",
    "configuration_to_pinocchio",
    "conventions",
    "forward_kinematics",
    "frame_jacobian",
    "frame_jacobians",
    "frame_placement",
    "ik",
    "integrate",
    "static_joint_torques",
    "ds",
    "learn",
    "models",
    "quat_angular_velocity",
    "quat_conjugate",
    "quat_exp",
    "quat_from_matrix",
    "quat_identity",
    "quat_integrate",
    "quat_log",
    "quat_multiply",
    "quat_normalize",
    "quat_to_matrix",
    "rotation_log",
    "update_frame_placements",
    "velocity_from_mujoco",
    "velocity_from_pinocchio",
    "velocity_to_mujoco",
    "velocity_to_pinocchio",
    "walking",
]
