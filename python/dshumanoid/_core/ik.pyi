# Whole-body IK (eqs. 16-18) and its QP solver (bindings/bind_ik.cpp).
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .collision import CollisionModel
from .model import RobotModel

def solve_qp(H: ArrayLike, g: ArrayLike, A: ArrayLike | None = None, b: ArrayLike | None = None,
             lower: ArrayLike | None = None, upper: ArrayLike | None = None,
             warm_start: Sequence[int] | None = None, C: ArrayLike | None = None,
             d: ArrayLike | None = None) -> dict[str, Any]:
    """min 1/2 x'Hx + g'x s.t. A x = b, C x >= d, lower <= x <= upper: x, status, active, iterations,
    objective. active ids: equality rows 0..m-1, bounds m+2i (lower) and m+2i+1 (upper), rows of C m+2n+j.

    ValueError (naming the entry) for a non-symmetric or non-finite H, non-finite g, A, b, C or d, and
    bounds that are unordered, NaN or infinite the wrong way. status: 'optimal', 'infeasible',
    'not_convex' (H not positive definite on the null space of A), 'max_iterations',
    'numerical_error' (the result overflowed); on any status but 'optimal' x is NaN, active empty
    and objective +inf (infeasible) or NaN. Releases the GIL."""

class TaskSpec:
    """type: frame_pose, frame_position, frame_orientation, com, com_velocity, relative_pose, posture."""
    def __init__(self, name: str, type: str, frame: str = "", weight: ArrayLike = ..., hard: Sequence[bool] = ...,
                 tolerance: float = 1e-3, *, reference_frame: str = "", active: bool = True) -> None:
        """name: task name (unique in a WholeBodyIk); type, frame, weight, hard, tolerance, reference_frame,
        active: as the class describes. ValueError on an unknown type or a weight/hard of the wrong kind (naming
        the task)."""
    name: str
    """task name (set_target and friends take it or the task index)"""
    type: str
    """frame_pose, frame_position, frame_orientation, com, com_velocity, relative_pose or posture"""
    frame: str
    """frame the task moves (frame and relative tasks; '' otherwise)"""
    reference_frame: str
    """frame the target is expressed in (relative_pose only; '' otherwise)"""
    active: bool
    """initial runtime flag: inactive tasks are left out of the QP and of the residuals"""
    weight: NDArray[np.float64]
    """weight per row, or one for all rows (ignored on hard rows)"""
    hard: list[bool]
    """hard (equality constraint) flag per row, or one for all rows; empty: all soft"""
    tolerance: float
    """residual above which the task is reported unmet [m or rad]"""

def default_humanoid_tasks(pelvis: str = "root_link", torso: str = "chest", head: str = "head", left_foot: str = "l_sole",
                           right_foot: str = "r_sole", left_hand: str = "l_hand", right_hand: str = "r_hand",
                           posture_weight: float = 1e-4) -> list[TaskSpec]: ...

class IkData:
    """The runtime task set and work memory; change it with WholeBodyIk's setters. copy.deepcopy gives an
    independent IkData of the same ik (e.g. one per thread)."""
    def __deepcopy__(self, memo: dict[int, Any]) -> IkData: ...
    target_positions: list[NDArray[np.float64]]
    """position target per task (3,) [m] (frame, com and relative tasks)"""
    target_orientations: list[NDArray[np.float64]]
    """orientation target per task (4,) (w,x,y,z) (frame and relative tasks)"""
    target_velocities: list[NDArray[np.float64]]
    """velocity target per task (3,) [m/s] (com_velocity tasks)"""
    weights: list[NDArray[np.float64]]
    hard: list[list[bool]]
    active: list[bool]
    base_task: int
    com_start: NDArray[np.float64]

class WholeBodyIk:
    def __init__(self, model: RobotModel, tasks: Sequence[TaskSpec] | None = None, *, damping: float = 0.01,
                 damping_min: float = 1e-6, max_iterations: int = 50, max_step: float = 0.2,
                 step_tolerance: float = 1e-10, velocity_limits: bool = False, dt: float = 0.01,
                 lower_limits: ArrayLike | None = None, upper_limits: ArrayLike | None = None,
                 collision: CollisionModel | None = None, collision_distance: float = 0.0,
                 collision_margin: float = 0.005, collision_rows: int = 8) -> None:
        """collision: a CollisionModel of the same robot; with collision_distance > 0 [m] each Gauss-Newton
        step keeps the collision_rows closest pairs nearer than it at least collision_margin [m] apart
        (linearised QP rows, left out when they cannot hold with the hard tasks and limits)."""
    tasks: list[TaskSpec]
    """the TaskSpecs it was built with, in task-index order"""
    task_names: list[str]
    """task names, in task-index order"""
    def create_data(self) -> IkData: ...
    def set_target(self, data: IkData, task: str | int, *, position: ArrayLike | None = None,
                   quaternion: ArrayLike | None = None, posture: ArrayLike | None = None) -> None:
        """Target of a task: position (3,) [m] and/or quaternion (4,) (w,x,y,z), or posture (njoints,)
        for a posture task. ValueError when none is given or one does not apply to the task's type."""
    def set_targets_from_configuration(self, data: IkData, q: ArrayLike) -> None: ...
    def set_weight(self, data: IkData, task: str | int, weight: float | ArrayLike) -> None: ...
    def set_hard(self, data: IkData, task: str | int, hard: bool | Sequence[bool]) -> None: ...
    def set_active(self, data: IkData, task: str | int, active: bool) -> None:
        """Switch a task (name or index) in or out of data; inactive tasks are left out of the QP and of the
        residuals."""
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
    def __init__(self) -> None:
        """The state at a grasp start: g = 1, zero offsets and desired forces."""
    g: float
    """g(t): 1 at a grasp start, decaying at k_G; the desired squeeze is (1 - g) F_max"""
    offsets: NDArray[np.float64]
    """accumulated shift of each hand's target (2, 3) [m], row 0 left, row 1 right"""
    desired_forces: NDArray[np.float64]
    """desired forces of the hands on the object F_d (2, 3) [N], row 0 left, row 1 right"""

class ForceTracking:
    def __init__(self, *, k_F: float = 0.005, F_max: float = 15.0, k_G: float = 2.0, max_offset: float = 0.2) -> None:
        """k_F [m/(N s)], F_max [N], k_G [1/s], max_offset [m], each positive; ValueError naming the one that is
        not."""
    F_max: float
    """maximum desired grasp force [N]"""
    k_F: float
    """force-tracking gain [m/(N s)]"""
    k_G: float
    """decay rate of g(t) [1/s]"""
    max_offset: float
    """bound on the accumulated shift of each hand [m]"""
    def reset(self, state: ForceTrackingState) -> None:
        """Restart state for a new grasp: g = 1, offsets and desired forces zero."""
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
