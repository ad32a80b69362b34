# Whole-body IK (eqs. 16-18) and its QP solver (bindings/bind_ik.cpp).
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import RobotModel

def solve_qp(H: ArrayLike, g: ArrayLike, A: ArrayLike | None = None, b: ArrayLike | None = None,
             lower: ArrayLike | None = None, upper: ArrayLike | None = None,
             warm_start: Sequence[int] | None = None) -> dict[str, Any]:
    """min 1/2 x'Hx + g'x s.t. A x = b, lower <= x <= upper: x, status, active, iterations, objective.

    ValueError (naming the entry) for a non-symmetric or non-finite H, non-finite g, A or b, and
    bounds that are unordered, NaN or infinite the wrong way. status: 'optimal', 'infeasible',
    'not_convex' (H not positive definite on the null space of A), 'max_iterations',
    'numerical_error' (the result overflowed); on any status but 'optimal' x is NaN, active empty
    and objective +inf (infeasible) or NaN. Releases the GIL."""

class TaskSpec:
    """type: frame_pose, frame_position, frame_orientation, com, com_velocity, relative_pose, posture."""
    def __init__(self, name: str, type: str, frame: str = "", weight: ArrayLike = ..., hard: Sequence[bool] = ...,
                 tolerance: float = 1e-3, *, reference_frame: str = "", active: bool = True) -> None: ...
    name: str
    type: str
    frame: str
    reference_frame: str
    active: bool
    weight: NDArray[np.float64]
    hard: list[bool]
    tolerance: float

def default_humanoid_tasks(pelvis: str = "root_link", torso: str = "chest", head: str = "head", left_foot: str = "l_sole",
                           right_foot: str = "r_sole", left_hand: str = "l_hand", right_hand: str = "r_hand",
                           posture_weight: float = 1e-4) -> list[TaskSpec]: ...

class IkData:
    """The runtime task set and work memory; change it with WholeBodyIk's setters. copy.deepcopy gives an
    independent IkData of the same ik (e.g. one per thread)."""
    def __deepcopy__(self, memo: dict[int, Any]) -> IkData: ...
    target_positions: list[NDArray[np.float64]]
    target_orientations: list[NDArray[np.float64]]
    target_velocities: list[NDArray[np.float64]]
    weights: list[NDArray[np.float64]]
    hard: list[list[bool]]
    active: list[bool]
    base_task: int
    com_start: NDArray[np.float64]

class WholeBodyIk:
    def __init__(self, model: RobotModel, tasks: Sequence[TaskSpec] | None = None, *, damping: float = 0.01,
                 damping_min: float = 1e-6, max_iterations: int = 50, max_step: float = 0.2,
                 step_tolerance: float = 1e-10, velocity_limits: bool = False, dt: float = 0.01,
                 lower_limits: ArrayLike | None = None, upper_limits: ArrayLike | None = None) -> None: ...
    tasks: list[TaskSpec]
    task_names: list[str]
    def create_data(self) -> IkData: ...
    def set_target(self, data: IkData, task: str | int, *, position: ArrayLike | None = None,
                   quaternion: ArrayLike | None = None, posture: ArrayLike | None = None) -> None:
        """Target of a task: position (3,) [m] and/or quaternion (4,) (w,x,y,z), or posture (njoints,)
        for a posture task. ValueError when none is given or one does not apply to the task's type."""
    def set_targets_from_configuration(self, data: IkData, q: ArrayLike) -> None: ...
    def set_weight(self, data: IkData, task: str | int, weight: float | ArrayLike) -> None: ...
    def set_hard(self, data: IkData, task: str | int, hard: bool | Sequence[bool]) -> None: ...
    def set_active(self, data: IkData, task: str | int, active: bool) -> None: ...
    def set_velocity_target(self, data: IkData, task: str | int, velocity: ArrayLike) -> None:
        """Target of a com_velocity task (3,) [m/s]."""
    def base_elimination_task(self, data: IkData) -> int: ...
    def task_error_jacobian(self, data: IkData, task: str | int, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(error (rows,), Jacobian (rows, nv)): e(q (+) dq) = e(q) - J dq + O(dq^2)."""
    def start(self, data: IkData, q: ArrayLike) -> None: ...
    def solve(self, data: IkData, q: ArrayLike) -> dict[str, Any]:
        """q (nq,), status, iterations, qp_iterations, hard_met, residuals {task: norm}, unmet, active_limits.

        status: 'converged', 'stationary' (stopped with tasks unmet), 'max_iterations',
        'hard_tasks_relaxed', 'failed'. ValueError when an active task's target was never set."""
    def build_qp(self, data: IkData, q: ArrayLike, hard_as_soft: bool = False) -> dict[str, NDArray[np.float64] | bool]: ...

class ForceTrackingState:
    def __init__(self) -> None: ...
    g: float
    offsets: NDArray[np.float64]
    desired_forces: NDArray[np.float64]

class ForceTracking:
    def __init__(self, *, k_F: float = 0.005, F_max: float = 15.0, k_G: float = 2.0, max_offset: float = 0.2) -> None: ...
    F_max: float
    k_F: float
    k_G: float
    max_offset: float
    def reset(self, state: ForceTrackingState) -> None: ...
    def step(self, state: ForceTrackingState, desired: ArrayLike, measured_forces: ArrayLike, dt: float) -> NDArray[np.float64]: ...

class FeasibilityData:
    q: NDArray[np.float64]

class FeasibilityChecker:
    def __init__(self, ik: WholeBodyIk, feet: Sequence[tuple[str, ArrayLike]], *, position_tolerance: float = 0.02,
                 orientation_tolerance: float = 0.2, support_margin: float = 0.0, hard_tolerance: float = 1e-4,
                 collision: Any | None = None, left_hand_task: str = "left_hand", right_hand_task: str = "right_hand") -> None: ...
    def create_data(self, q_reference: ArrayLike) -> FeasibilityData: ...
    def com_margin(self, data: FeasibilityData, q: ArrayLike) -> float: ...
    def check(self, data: FeasibilityData, q: ArrayLike, left_position: ArrayLike, left_quaternion: ArrayLike,
              right_position: ArrayLike, right_quaternion: ArrayLike) -> dict[str, Any]:
        """feasible, reachable, balanced, collision_free, hand_position_errors (2,), hand_orientation_errors (2,), com_margin, ik_status, q"""
