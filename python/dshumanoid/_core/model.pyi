# Robot model from URDF and its kinematics. q (nq,) = [base xyz [m], base quaternion (w,x,y,z),
# joints]; v (nv,) = [base linear velocity, base angular velocity (both world axes), joint rates].
import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

Frame = str | int

class RobotData:
    def __deepcopy__(self, memo: dict[int, Any]) -> RobotData: ...
    @property
    def q(self) -> NDArray[np.float64]: ...
    @property
    def kinematics_valid(self) -> bool:
        """True once forward_kinematics has run on this data (the placements are those of q)."""
    @property
    def body_positions(self) -> NDArray[np.float64]:
        """(nbodies, 3) [m]"""

class RobotModel:
    """Picklable (state: the URDF text, urdf_path, package_dirs, locked_joints; rebuilt on unpickling)
    and deep-copyable."""
    def __getstate__(self) -> dict[str, Any]: ...
    def __setstate__(self, state: dict[str, Any]) -> None: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> RobotModel: ...
    @staticmethod
    def from_urdf(path: str | os.PathLike[str], *, locked_joints: Mapping[str, float] | Iterable[str] | None = None,
                  package_dirs: Sequence[str] = ...) -> RobotModel: ...
    @staticmethod
    def from_urdf_string(xml: str, *, locked_joints: Mapping[str, float] | None = None) -> RobotModel: ...
    nq: int
    nv: int
    njoints: int
    nbodies: int
    name: str
    """Robot name (<robot name=...> of the URDF)."""
    urdf_path: str
    """File the model was loaded from ("" when built from a string)."""
    root_link: str
    """URDF root link: the floating base."""
    package_dirs: list[str]
    """Folders searched for package://PKG/... mesh URIs."""
    joint_names: list[str]
    joint_types: list[str]
    """'revolute' or 'prismatic' per actuated joint (njoints)."""
    frame_names: list[str]
    body_names: list[str]
    body_parents: list[int]
    total_mass: float
    lower_limits: NDArray[np.float64]
    upper_limits: NDArray[np.float64]
    velocity_limits: NDArray[np.float64]
    effort_limits: NDArray[np.float64]
    locked_joints: dict[str, float]
    body_masses: list[float]
    def neutral(self) -> NDArray[np.float64]: ...
    def create_data(self) -> RobotData: ...
    def frame_id(self, name: str) -> int:
        """Frame index by name; ValueError naming the frame (and the closest match) when absent."""
    def joint_id(self, name: str) -> int:
        """Joint index (into joint_names; q[7+i], v[6+i]) by name; ValueError naming the joint (locked, or
        the closest match) when absent."""
    def frame_body(self, frame: Frame) -> int: ...
    def jacobian_columns(self, frame: Frame) -> list[int]: ...
    def collision_geometry(self) -> list[dict[str, Any]]: ...
    def visual_geometry(self) -> list[dict[str, Any]]: ...

def check_configuration(model: RobotModel, q: ArrayLike) -> None: ...
def forward_kinematics(model: RobotModel, data: RobotData, q: ArrayLike) -> None: ...
def update_frame_placements(model: RobotModel, data: RobotData) -> None: ...
def frame_placement(model: RobotModel, data: RobotData, frame: Frame) -> NDArray[np.float64]:
    """world_T_frame (4, 4) [m]"""
Reference = Literal["local_world_aligned", "world", "local"]

def frame_jacobian(model: RobotModel, data: RobotData, frame: Frame, *,
                   reference: Reference = "local_world_aligned") -> NDArray[np.float64]:
    """(6, nv): J @ v = the frame's twist [linear [m/s]; angular [rad/s]] for our v (base twist in world
    axes), as Pinocchio's ReferenceFrame: "local_world_aligned" (velocity of the frame origin and angular
    velocity, world axes), "world" (velocity of the body point at the world origin, world axes), "local"
    (frame origin, frame axes). ValueError naming `reference` and the accepted values for another string."""
def frame_jacobians(model: RobotModel, data: RobotData, frames: Sequence[Frame], *,
                    reference: Reference = "local_world_aligned") -> NDArray[np.float64]:
    """(len(frames), 6, nv), each as frame_jacobian"""
def center_of_mass(model: RobotModel, data: RobotData) -> NDArray[np.float64]:
    """(3,) [m]"""
def com_jacobian(model: RobotModel, data: RobotData) -> NDArray[np.float64]:
    """(3, nv)"""
def integrate(model: RobotModel, q: ArrayLike, v: ArrayLike, dt: float = 1.0) -> NDArray[np.float64]: ...
def static_joint_torques(model: RobotModel, data: RobotData,
                         wrenches: Sequence[tuple[Frame, ArrayLike] | tuple[Frame, ArrayLike, ArrayLike]] = (), *,
                         g: float = 9.81) -> NDArray[np.float64]:
    """(njoints,) [N.m]: the joint torques holding data's configuration (after forward_kinematics) static under
    gravity g [m/s^2] along world -z and the wrenches, each (frame, force (3,) [N] at the frame's origin[,
    moment (3,) [N.m]]) in world axes; each joint carries the bodies distal of it (the base's own wrench is
    not returned): Pinocchio's rnea(q, 0, 0, fext)[6:]."""
