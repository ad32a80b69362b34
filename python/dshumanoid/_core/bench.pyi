from collections.abc import Sequence
from typing import Any

from numpy.typing import ArrayLike

from .model import RobotModel

def time_kinematics(model: RobotModel, configurations: ArrayLike, frames: Sequence[str], repeats: int = 20) -> dict[str, Any]:
    """Per-configuration mean [us] of C++ FK and FK + frame Jacobians + CoM Jacobian."""
