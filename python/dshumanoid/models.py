"""Models: the robots shipped by other packages (the official iCub URDF from `icub-models`) and
the example LPV-DS shipped with this package."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._core.model import RobotModel, forward_kinematics, frame_placement
from ._public import public_dir as _public_dir

__all__ = ["DEFAULT_ICUB", "EXAMPLE_LPVDS_FILE", "ICUB_DESCRIPTION", "ICUB_STANDING_JOINTS", "example_lpvds",
           "foot_patches", "icub_names", "icub_package_dirs", "icub_urdf", "load_icub", "random_configuration",
           "standing_configuration"]
__dir__ = _public_dir(__all__)  # RobotModel, forward_kinematics, ... are dshumanoid's, imported here for use

DEFAULT_ICUB = "iCubGazeboV2_5"

#: The iCub's robot description (frames and F/T sensors the controller uses), shipped with the package.
ICUB_DESCRIPTION = Path(__file__).resolve().parent / "data" / "robots" / "icub.yaml"

#: The example LPV-DS, learned by dshumanoid.learn.example from demonstrations it generates.
EXAMPLE_LPVDS_FILE = Path(__file__).resolve().parent / "data" / "models" / "example_lpvds.yml"

# Standing posture of the reference facts: knees bent so the iCub stands on PD position control
# (hip pitch 0.35, knee -0.7, ankle pitch -0.35 [rad]); elbows bent to keep hands off the thighs.
ICUB_STANDING_JOINTS = {
    "l_hip_pitch": 0.35, "r_hip_pitch": 0.35,
    "l_knee": -0.7, "r_knee": -0.7,
    "l_ankle_pitch": -0.35, "r_ankle_pitch": -0.35,
    "l_shoulder_pitch": -0.3, "r_shoulder_pitch": -0.3,
    "l_shoulder_roll": 0.4, "r_shoulder_roll": 0.4,
    "l_elbow": 0.8, "r_elbow": 0.8,
}


def icub_names() -> list[str]:
    """Robot names available in the installed icub-models package."""
    import icub_models

    return sorted(icub_models.get_robot_names())


def icub_urdf(name: str = DEFAULT_ICUB) -> Path:
    """Path of the official URDF of iCub model `name` from the `icub-models` package."""
    import icub_models

    names = icub_models.get_robot_names()
    if name not in names:
        raise ValueError(f"unknown iCub model {name!r}; icub-models has: {', '.join(sorted(names))}")
    path = Path(icub_models.get_model_file(name))
    if not path.is_file():
        raise FileNotFoundError(f"icub-models lists {name!r} but {path} does not exist")
    return path


def icub_package_dirs() -> list[str]:
    """Folders in which package://iCub/... resolves (icub-models' share folder)."""
    import icub_models

    robots = Path(icub_models.get_models_path())  # .../share/iCub/robots
    return [os.fspath(robots.parent.parent)]


def load_icub(name: str = DEFAULT_ICUB, *, locked_joints=None) -> RobotModel:
    """The iCub RobotModel from icub-models, with package:// meshes resolvable."""
    return RobotModel.from_urdf(icub_urdf(name), locked_joints=locked_joints,
                                package_dirs=icub_package_dirs())


def standing_configuration(model: RobotModel, joints: dict | None = None,
                           sole_frames=("l_sole", "r_sole")) -> np.ndarray:
    """Configuration (nq,) with the given joint angles (default: ICUB_STANDING_JOINTS, clamped
    into limits), the robot facing +x (iCub's root_link x axis points backwards, so the base is
    yawed by pi) and the base height set so the lower sole touches z = 0."""
    joints = ICUB_STANDING_JOINTS if joints is None else joints
    q = model.neutral()
    q[3:7] = [0.0, 0.0, 0.0, 1.0]  # yaw pi about z
    for name, value in joints.items():
        if name in model.joint_names:
            i = model.joint_id(name)
            q[7 + i] = np.clip(value, model.lower_limits[i], model.upper_limits[i])
    data = model.create_data()
    forward_kinematics(model, data, q)
    z = min(frame_placement(model, data, f)[2, 3] for f in sole_frames if f in model.frame_names)
    q[2] -= z
    return q


def random_configuration(model: RobotModel, rng: np.random.Generator, *,
                         base_range: float = 1.0) -> np.ndarray:
    """Random configuration (nq,): base position uniform in [-base_range, base_range]^3 [m],
    uniformly random unit base quaternion, joints uniform within their limits (finite ones;
    unbounded joints in [-pi, pi])."""
    q = np.empty(model.nq)
    q[:3] = rng.uniform(-base_range, base_range, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -np.pi)
    hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, np.pi)
    q[7:] = rng.uniform(lo, hi)
    return q


def foot_patches(model: RobotModel, feet=(("l_sole", "l_foot"), ("r_sole", "r_foot"))) -> list:
    """Contact patch of each foot for the support polygon: the corners of the foot link's box
    collision element (iCub: 0.16 x 0.072 m soles) in the sole frame, as [(sole_frame, (4, 3))]."""
    data = model.create_data()
    forward_kinematics(model, data, model.neutral())
    boxes = {g["link"]: g for g in model.collision_geometry() if g["type"] == "box"}
    patches = []
    for sole, foot in feet:
        if foot not in boxes:
            raise ValueError(f"foot link {foot!r} has no box collision element to take the sole size from")
        box = boxes[foot]
        sole_T_foot = np.linalg.inv(frame_placement(model, data, sole)) @ frame_placement(model, data, foot)
        half = 0.5 * np.asarray(box["size"])
        corners = [box["origin"] @ np.array([sx * half[0], sy * half[1], 0.0, 1.0]) for sx in (-1, 1) for sy in (-1, 1)]
        in_sole = np.array([(sole_T_foot @ c)[:3] for c in corners])
        in_sole[:, 2] = 0.0  # on the sole plane
        patches.append((sole, in_sole))
    return patches


def example_lpvds():
    """The example LPV-DS (eq. 19) shipped with the package, as an ``LpvDS`` (stability checked for its P).

    A planar navigation flow: a walking robot's base (x, y) [m] goes around an obstacle to the origin
    at up to ~0.4 m/s; learned by ``dshumanoid.learn.example`` from three demonstrations that module
    generates (their starts are ``.starts``), so no third-party data is involved.
    """
    from ._core.ds import LpvDS

    return LpvDS.load(EXAMPLE_LPVDS_FILE)
