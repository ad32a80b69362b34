# The grasp controller of issue 5 (bindings/bind_control.cpp, cpp/include/dshumanoid/control/controller.hpp).
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .collision import CollisionModel
from .model import RobotModel

class GraspControllerSettings:
    """Parameters of GraspController; defaults in controller.hpp."""
    def __init__(self) -> None: ...
    dt: float
    """control period [s] (0.005)"""
    ik_iterations: int
    """Gauss-Newton iterations of the control IK per tick, from the last command (1)"""
    feasibility_iterations: int
    """reachability IK iterations per check, warm-started from the last check's posture (1)"""
    check_period: float
    """reachability check period [s] (0.02; 0: every 2nd tick); the tick after a check evaluates its posture"""
    reach_tolerance: float
    """hand position error still reachable [m] (0.02; x2 while reachable: hysteresis)"""
    reach_orientation_tolerance: float
    """[rad] (0.3)"""
    approach_tolerance: float
    """hands this close to the offset grasp points: start closing [m] (0.03)"""
    grasp_time: float
    """squeeze this long before lifting [s] (2)"""
    lift_height: float
    """[m] (0.10)"""
    lift_duration: float
    """[s] (2)"""
    follow_threshold: float
    """HOLD: the object further than this from the hold pose drags it along [m] (0.03)"""
    release_time: float
    """[s] (1)"""
    auto_grasp: bool
    auto_lift: bool
    collision_check: bool
    box_size: NDArray[np.float64]
    """edge lengths of the grasped box [m]"""
    approach_offset: float
    """[m] (0.05)"""
    closing_rate: float
    """[1/s] (5)"""
    sync_rate: float
    """natural frequency of tau_x [1/s] (4)"""
    F_max: float
    """desired squeeze [N] (15)"""
    k_F: float
    """force-tracking gain [m/(N s)] (0.005)"""
    k_G: float
    """[1/s] (2)"""
    max_offset: float
    """[m] (0.2)"""
    @staticmethod
    def from_yaml(path: str) -> GraspControllerSettings:
        """Settings from a YAML file: one flat mapping whose keys are these attribute names (box_size a
        list of 3 numbers); missing keys keep the defaults above; an empty file gives the defaults.
        ValueError naming the key on an unknown key, a wrong type or a non-finite number."""
    @staticmethod
    def from_yaml_string(text: str) -> GraspControllerSettings:
        """As from_yaml, from a YAML string."""
    def to_yaml(self) -> str:
        """All the settings as YAML (GraspControllerSettings().to_yaml(): the documented defaults)."""

class LimbDescription:
    frame: str
    ft_sensor: str
    ft_frame: str

class RobotDescription:
    """Frames and sensors the controller uses (YAML: dshumanoid/data/robots/icub.yaml); default: the iCub."""
    def __init__(self) -> None: ...
    @staticmethod
    def from_yaml(path: str) -> RobotDescription: ...
    @staticmethod
    def from_yaml_string(text: str) -> RobotDescription: ...
    def check(self, model: RobotModel) -> None: ...
    name: str
    base_frame: str
    base_forward: NDArray[np.float64]
    imu_frame: str
    pelvis_frame: str
    torso_frame: str
    head_frame: str
    feet: tuple[LimbDescription, LimbDescription]
    hands: tuple[LimbDescription, LimbDescription]

class GraspController:
    """The controller: one staged tick per step(sensors) (validate, estimate, feasibility, supervise,
    behaviours, ik, gate, command); supervisor regions locomotion {stand, walk} x manipulation
    {idle, approach, grasp, lift, hold, release}."""
    def __init__(self, model: RobotModel, q_standing: ArrayLike, feet: Sequence[tuple[str, ArrayLike]],
                 collision: CollisionModel | None = None, settings: GraspControllerSettings | None = None,
                 description: RobotDescription | None = None) -> None: ...
    @property
    def settings(self) -> GraspControllerSettings: ...
    @property
    def description(self) -> RobotDescription: ...
    def step(self, sensors: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """sensors: time, q, dq (njoints), imu_quat (w,x,y,z), imu_gyro, <ft_sensor>_wrench of the
        description's feet and hands (sensor frame), base_pos, base_quat (first tick: the localisation
        fix), object_pos, object_quat, object_lin_vel (as a sim RobotPort's read_sensors()).
        Returns the joint targets (njoints,), never NaN. ValueError on bad input."""
    def reset(self) -> None: ...
    def request_grasp(self) -> None: ...
    def request_lift(self) -> None: ...
    def request_release(self) -> None: ...
    @property
    def phase(self) -> str:
        """manipulation state: idle, approach, grasp, lift, hold or release"""
    @property
    def locomotion(self) -> str:
        """stand or walk"""
    @property
    def transitions(self) -> list[tuple[str, str, str, str]]:
        """the supervisor's tables: (region, from, guard name, to)"""
    @property
    def command(self) -> NDArray[np.float64]:
        """commanded configuration (nq), controller world"""
    @property
    def standing(self) -> NDArray[np.float64]: ...
    @property
    def world_transform(self) -> NDArray[np.float64]:
        """(4, 4) sensor world -> controller world"""
    def info(self) -> dict[str, Any]:
        """ControllerData of the last tick: phase, locomotion, reachable, collision, ik_failed, tau_x,
        tau_x_dot, tau_q, desired_hand_pos, grasp_points, hand_target, commanded_hand_pos,
        desired_force, measured_force ((2, 3), rows left/right), hand_orientation_error (2,), forward,
        com, com_margin, measured_com, measured_com_margin, estimated_base_pos, estimated_base_quat,
        estimated_com_velocity, contact, virtual_object, object ({pos, quat}), reach_position_error,
        reach_balanced, reach_collision_free, seconds (the tick [s]), stage_seconds ({stage: [s]},
        each on its own clock), error."""


class EstimatorSettings:
    """Settings of StateEstimator (defaults: the iCub)."""
    def __init__(self) -> None: ...
    imu_frame: str
    foot_frames: tuple[str, str]
    foot_ft_frames: tuple[str, str]
    contact_on: float   # [N]
    contact_off: float  # [N]


class StateEstimator:
    """Floating-base estimate from stance-leg kinematics (contacts from the ankle F/T sensors) and the IMU."""
    def __init__(self, model: Any, settings: EstimatorSettings | None = None) -> None: ...
    def reset(self, q: ArrayLike) -> None:
        """Start over from configuration q (nq,): the localisation fix."""
    def update(self, sensors: dict[str, Any]) -> dict[str, Any]:
        """q (nq,), v (nv,), base_pos, base_quat, base_lin_vel, base_ang_vel, com, com_velocity, contact,
        normal_force, anchors (2, 3), contact_switches."""
