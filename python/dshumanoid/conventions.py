"""Conversions between our configuration / velocity vectors and Pinocchio's and MuJoCo's.

Ours (see RobotModel): q (nq,) = [base xyz [m], base quaternion (w, x, y, z), joints];
v (nv = nq - 1,) = [base linear velocity of the base origin [m/s], base angular velocity [rad/s],
both in WORLD axes, joint rates].

- Pinocchio free-flyer: q_pin = [xyz, quaternion (x, y, z, w), joints]; v_pin = [linear velocity
  of the base origin, angular velocity, both in BASE axes, joint rates].
- MuJoCo free joint: qpos = [xyz, quaternion (w, x, y, z), joints] (ours as is); qvel = [linear
  velocity of the base origin in WORLD axes, angular velocity in BASE axes, joint rates].

The joints are passed through unchanged: their ORDER must be the same in both vectors
(RobotModel.joint_names). Pinocchio built from the same URDF has it; a MuJoCo model generally
has its own (map by joint name with model.jnt_qposadr / jnt_dofadr). Every function takes one
vector or a batch (N, n) of them; q and v may be one or N each (one q with N velocities is the
same configuration for all). Quaternions must be finite unit ones (within 1e-6).
"""
from __future__ import annotations

import numpy as np

from ._public import public_dir as _public_dir

__all__ = [
    "configuration_from_pinocchio",
    "configuration_to_pinocchio",
    "velocity_from_mujoco",
    "velocity_from_pinocchio",
    "velocity_to_mujoco",
    "velocity_to_pinocchio",
]
__dir__ = _public_dir(__all__)

_QUATERNION_TOLERANCE = 1e-6  # as check_configuration


def _array(name: str, value, function: str) -> np.ndarray:
    try:
        a = np.asarray(value)
    except Exception:  # noqa: BLE001 -- any conversion failure is the caller's input
        raise TypeError(f"{function}(): argument {name!r} must be array-like, got {type(value).__name__}") from None
    if a.dtype.kind not in "iuf":
        raise TypeError(f"{function}(): argument {name!r} must be a numeric array, got dtype {a.dtype}")
    if a.ndim not in (1, 2):
        raise ValueError(f"{function}(): argument {name!r} must have shape (n,) or (N, n), got shape {a.shape}")
    a = a.astype(float)
    if not np.isfinite(a).all():
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
        raise ValueError(f"{function}(): argument {name!r} has a non-finite entry {a[index]} at index "
                         f"{index[0] if a.ndim == 1 else index}")
    return a


def _configuration(q, function: str) -> np.ndarray:
    a = _array("q", q, function)
    if a.shape[-1] < 7:
        raise ValueError(f"{function}(): argument 'q' must have nq >= 7 entries (base xyz, quaternion, joints), "
                         f"got shape {a.shape}")
    norms = np.linalg.norm(np.atleast_2d(a)[:, 3:7], axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > _QUATERNION_TOLERANCE)
    if len(bad):
        row = "" if a.ndim == 1 else f" of row {bad[0]}"
        raise ValueError(f"{function}(): the base quaternion q[3:7]{row} has norm "
                         f"{norms[bad[0]]}, expected a unit quaternion within {_QUATERNION_TOLERANCE}")
    return a


def _pair(q, v, function: str, v_name: str):
    """q (nq,) or (N, nq) and v (nq - 1,) or (N, nq - 1), checked; (q, v, batched)."""
    qa = _configuration(q, function)
    va = _array(v_name, v, function)
    nq, nv = qa.shape[-1], va.shape[-1]
    if nv != nq - 1:
        raise ValueError(f"{function}(): argument {v_name!r} has {nv} entries per vector, expected nv = nq - 1 = "
                         f"{nq - 1} for 'q' of nq = {nq}")
    if qa.ndim == 2 and va.ndim == 2 and len(qa) != len(va):
        raise ValueError(f"{function}(): 'q' holds {len(qa)} configurations and {v_name!r} {len(va)} velocities: "
                         "give as many, or one q")
    return qa, va, qa.ndim == 2 or va.ndim == 2


def _base_rotations(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4) (w, x, y, z): world_R_base."""
    w, x, y, z = (quaternions[:, i] for i in range(4))
    R = np.empty((len(quaternions), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _rotate_base(q: np.ndarray, v: np.ndarray, batched: bool, *, linear: bool, to_base: bool) -> np.ndarray:
    """v with its angular part (and linear part when `linear`) rotated world -> base (to_base) or back."""
    parts = [slice(0, 3), slice(3, 6)] if linear else [slice(3, 6)]
    quat = np.atleast_2d(q)[:, 3:7]
    R = _base_rotations(quat / np.linalg.norm(quat, axis=1, keepdims=True))
    v2 = np.atleast_2d(v)
    n = max(len(R), len(v2))
    R = np.broadcast_to(R, (n, 3, 3))
    out = np.broadcast_to(v2, (n, v2.shape[1])).copy()
    for part in parts:
        # to_base: R^T x (row form x @ R); back: R x (row form x @ R^T)
        out[:, part] = np.einsum("nj,nji->ni", out[:, part], R) if to_base else np.einsum("nij,nj->ni", R, out[:, part])
    return out if batched else out[0]  # one path for both: a batch equals its rows bit for bit


def configuration_to_pinocchio(q) -> np.ndarray:
    """Our q (nq,) or (N, nq) -> Pinocchio's free-flyer configuration: the base quaternion
    reordered (w, x, y, z) -> (x, y, z, w); position and joints unchanged (same joint order)."""
    a = _configuration(q, "configuration_to_pinocchio").copy()
    a[..., 3:7] = a[..., [4, 5, 6, 3]]
    return a


def configuration_from_pinocchio(q_pin) -> np.ndarray:
    """Pinocchio's free-flyer configuration (nq,) or (N, nq), quaternion (x, y, z, w) -> our q
    with (w, x, y, z); position and joints unchanged (same joint order)."""
    a = _configuration(q_pin, "configuration_from_pinocchio").copy()
    a[..., 3:7] = a[..., [6, 3, 4, 5]]
    return a


def velocity_to_pinocchio(q, v) -> np.ndarray:
    """Our v (nv,) or (N, nv) at our q (nq,) or (N, nq) -> Pinocchio's free-flyer velocity:
    base linear and angular velocity rotated from world into base axes (R^T, R = world_R_base of
    q's quaternion); joint rates unchanged (same joint order). So J_pin(q_pin) @ v_pin = J_ours @ v
    for every ReferenceFrame."""
    qa, va, batched = _pair(q, v, "velocity_to_pinocchio", "v")
    return _rotate_base(qa, va, batched, linear=True, to_base=True)


def velocity_from_pinocchio(q, v_pin) -> np.ndarray:
    """Pinocchio's free-flyer velocity (nv,) or (N, nv) at our q -> our v: base linear and
    angular velocity rotated from base into world axes; joint rates unchanged. q is OUR
    configuration (quaternion (w, x, y, z)); convert Pinocchio's with configuration_from_pinocchio."""
    qa, va, batched = _pair(q, v_pin, "velocity_from_pinocchio", "v_pin")
    return _rotate_base(qa, va, batched, linear=True, to_base=False)


def velocity_to_mujoco(q, v) -> np.ndarray:
    """Our v (nv,) or (N, nv) at our q -> MuJoCo's free-joint qvel layout: the base linear velocity
    as is (world axes), the angular velocity rotated into base axes; joint rates unchanged (same
    joint order: place them at the model's jnt_dofadr by joint name). qpos is our q as is."""
    qa, va, batched = _pair(q, v, "velocity_to_mujoco", "v")
    return _rotate_base(qa, va, batched, linear=False, to_base=True)


def velocity_from_mujoco(q, qvel) -> np.ndarray:
    """MuJoCo's free-joint velocity (nv,) or (N, nv) (linear world, angular base axes, joints in
    our order) at our q -> our v: the angular velocity rotated into world axes."""
    qa, va, batched = _pair(q, qvel, "velocity_from_mujoco", "qvel")
    return _rotate_base(qa, va, batched, linear=False, to_base=False)
