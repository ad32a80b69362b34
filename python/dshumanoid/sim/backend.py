"""Robot back-ends: read sensors, write joint position targets, advance time.

`RobotBackend` is the contract the controller loop is written against, so that the same loop runs
on MuJoCo (`MujocoBackend`, the embedded default), another simulator or the real robot:

    backend = MujocoBackend()
    while backend.time < 10.0:
        sensors = backend.read_sensors()          # dict of numpy arrays, see SENSOR_KEYS
        q_des = controller.step(sensors)          # joint targets in backend.joint_names order
        backend.write_joint_targets(q_des)
        backend.step()                            # one control period (backend.dt)

Sensor dictionary (all numpy float64 arrays; frames in the key's comment; quaternions w, x, y, z):

    time            ()      instant the readings were taken [s]: MuJoCo computes sensors at the
                            start of a physics step, so this is one step (1 ms) before
                            backend.time after a step, like a real robot read before its command
    q, dq           (n,)    joint positions [rad] and velocities [rad/s], order `joint_names`
    q_des           (n,)    joint targets in force (after clamping to the joint range)
    tau             (n,)    joint torques applied by the position controllers [N.m]
    base_pos        (3,)    root_link origin in the world [m]
    base_quat       (4,)    world_R_root_link (root_link x axis points backwards on the iCub)
    base_lin_vel    (3,)    root_link origin velocity, world frame [m/s]
    base_ang_vel    (3,)    root_link angular velocity, world frame [rad/s]
    imu_quat        (4,)    IMU orientation in the world (IMU frame = root_link frame)
    imu_gyro        (3,)    angular velocity, IMU frame [rad/s]
    imu_acc         (3,)    specific force (acceleration minus gravity), IMU frame [m/s^2];
                            at rest it points up with |g| = 9.81
    <ft>_wrench     (6,)    (force [N], torque [N.m]) in the F/T sensor frame, torque about its origin
    <ft>_wrench_world (6,)  the same wrench with world axes (still about the sensor origin)
      for ft in l_wrist, r_wrist (between l_wrist_1 and l_hand, at the l_hand frame),
      l_ankle, r_ankle (the iCub's foot F/T sensors, at the l_foot frame),
      l_arm, r_arm (upper-arm F/T), l_leg, r_leg (hip F/T).
      Sign: the wrench that the distal side (hand, foot) exerts on the proximal side; at rest this
      is the environment's wrench on the hand or foot minus the weight of the parts beyond the
      sensor (e.g. standing: the two ankle forces point up and add up to about m g).
    object_pos      (3,)    centre of the target object (SceneSettings.target_object) [m]
    object_quat     (4,)    its orientation
    object_lin_vel  (3,)    its velocity, world frame [m/s]
    object_poses    (k, 7)  (pos, quat) of every object, order `object_names`
"""
from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from . import _gl

_gl.configure_gl()
import mujoco  # noqa: E402

from .icub_mujoco import FT_SENSORS, IcubSimSettings, standing_qpos  # noqa: E402
from .scene import SceneSettings, build_scene  # noqa: E402

FT_NAMES = tuple(FT_SENSORS)
SENSOR_KEYS = ("time", "q", "dq", "q_des", "tau", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel",
               "imu_quat", "imu_gyro", "imu_acc",
               *[f"{ft}_wrench" for ft in FT_NAMES], *[f"{ft}_wrench_world" for ft in FT_NAMES],
               "object_pos", "object_quat", "object_lin_vel", "object_poses")


class RobotBackend(abc.ABC):
    """A robot (simulated or real) driven by joint position targets at a fixed control period."""

    @property
    @abc.abstractmethod
    def joint_names(self) -> tuple[str, ...]:
        """Joint order of q, dq, tau and of the targets."""

    @property
    @abc.abstractmethod
    def dt(self) -> float:
        """Control period [s]: the time one `step()` advances."""

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Current time [s]."""

    @abc.abstractmethod
    def read_sensors(self) -> dict[str, np.ndarray]:
        """Sensor readings (fresh arrays, see the module docstring)."""

    @abc.abstractmethod
    def write_joint_targets(self, q_des) -> None:
        """Joint position targets: an array in `joint_names` order, or a mapping name -> target.

        Raises ValueError naming the problem for an unknown joint name, a wrong size or a
        non-finite target; nothing is written then.
        """

    @abc.abstractmethod
    def step(self, n: int = 1) -> None:
        """Advance n control periods with the targets last written."""


@dataclass
class _Push:
    body_id: int
    force: np.ndarray       # world [N]
    torque: np.ndarray      # world [N.m] (about the body CoM)
    t_start: float
    t_end: float


ObjectPath = Callable[[float], tuple[Sequence[float], Sequence[float] | None]]


class MinJerkPath:
    """A minimum-jerk straight-line path from `start` to `end` (world, [m]) between t0 and t0 + duration.

    Calling it with a time returns (position (3,), quaternion (4,) or None to keep orientation).
    """

    def __init__(self, start: Sequence[float], end: Sequence[float], t0: float, duration: float,
                 quat: Sequence[float] | None = None):
        self.start = np.asarray(start, float).reshape(3)
        self.end = np.asarray(end, float).reshape(3)
        if not (np.all(np.isfinite(self.start)) and np.all(np.isfinite(self.end))):
            raise ValueError("MinJerkPath: start and end must be finite")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"MinJerkPath: duration must be > 0, got {duration!r}")
        self.t0, self.duration = float(t0), float(duration)
        self.quat = None if quat is None else np.asarray(quat, float).reshape(4)

    def __call__(self, t: float):
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        a = s ** 3 * (10 - 15 * s + 6 * s ** 2)
        return self.start + a * (self.end - self.start), self.quat


class MujocoBackend(RobotBackend):
    """The iCub in the MuJoCo scene, PD position-controlled (see icub_mujoco for the model).

    Parameters
    ----------
    scene : scene settings (robot, table, boxes); default SceneSettings().
    joint_names : joint order of q/dq/targets (default: all actuated joints, RobotModel order).
        Actuated joints left out (e.g. locked in the controller's model) keep their initial target.
    control_substeps : physics steps per control period (dt = control_substeps * timestep).

    `model` and `data` (mujoco.MjModel / MjData) are public for rendering and inspection.
    """

    def __init__(self, scene: SceneSettings | None = None, *, joint_names: Sequence[str] | None = None,
                 control_substeps: int = 1):
        self.settings = (scene or SceneSettings()).validated()
        if int(control_substeps) != control_substeps or control_substeps < 1:
            raise ValueError(f"control_substeps must be a positive integer, got {control_substeps!r}")
        self.control_substeps = int(control_substeps)
        self.model, self.info = build_scene(self.settings)
        self.data = mujoco.MjData(self.model)
        m = self.model
        all_joints = list(self.info.robot.joint_names)
        names = all_joints if joint_names is None else list(joint_names)
        unknown = [n for n in names if n not in all_joints]
        if unknown:
            raise ValueError(f"unknown joint name(s) {unknown}; the iCub has: {', '.join(all_joints)}")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"repeated joint name(s) in joint_names: {dup}")
        self._joint_names = tuple(names)
        self._index = {n: i for i, n in enumerate(names)}
        self._act = np.array([m.actuator(n).id for n in names], dtype=int)
        self._ctrl_lo = m.actuator_ctrlrange[self._act, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[self._act, 1].copy()

        def sidx(*sensors: str) -> np.ndarray:
            """sensordata indices of the named sensors, concatenated."""
            parts = []
            for n in sensors:
                sensor = m.sensor(n)
                parts.append(np.arange(sensor.adr[0], sensor.adr[0] + sensor.dim[0]))
            return np.concatenate(parts)

        # read_sensors gathers sensordata once through one index array, then slices views of it.
        fts = list(self.info.robot.ft_sensors)
        boxes = [b.name for b in self.info.boxes]
        tgt = self.info.target_object
        groups = [
            ("q", [f"jpos_{n}" for n in names]), ("dq", [f"jvel_{n}" for n in names]),
            ("tau", [f"tau_{n}" for n in names]),
            ("base_pos", ["base_pos"]), ("base_quat", ["base_quat"]),
            ("base_lin_vel", ["base_linvel"]), ("base_ang_vel", ["base_angvel"]),
            ("imu_quat", ["imu_quat"]), ("imu_gyro", ["imu_gyro"]), ("imu_acc", ["imu_acc"]),
            ("_ft_f", [f"{ft}_force" for ft in fts]), ("_ft_t", [f"{ft}_torque" for ft in fts]),
            ("_ft_q", [f"{ft}_quat" for ft in fts]),
            ("object_poses", [n for b in boxes for n in (f"{b}_pos", f"{b}_quat")]),
        ]
        if tgt is not None:
            groups += [("object_pos", [f"{tgt}_pos"]), ("object_quat", [f"{tgt}_quat"]),
                       ("object_lin_vel", [f"{tgt}_linvel"])]
        gather, self._slices = [], {}
        for key, sensors in groups:
            start = sum(len(g) for g in gather)
            idx = sidx(*sensors) if sensors else np.zeros(0, dtype=int)
            gather.append(idx)
            self._slices[key] = slice(start, start + len(idx))
        self._gather = np.concatenate(gather)
        self._n_ft = len(fts)
        self._n_obj = len(boxes)
        self._ft_keys = [(f"{ft}_wrench", f"{ft}_wrench_world") for ft in fts]
        self._public_keys = [k for k, _ in groups if not k.startswith("_") and k != "object_poses"]
        self._sample_time = 0.0

        self._root = m.body(self.info.robot.body_names[0]).id
        free = m.joint("root")
        self._base_q = int(free.qposadr[0])
        self._objects = tuple(boxes)
        self._obj = {}
        for name in self._objects:
            j = m.joint(f"{name}_free")
            self._obj[name] = (m.body(name).id, int(j.qposadr[0]), int(j.dofadr[0]),
                               int(m.body(f"{name}_handle").mocapid[0]), m.equality(f"{name}_carry").id)
        self._robot_bodies = set(m.body(n).id for n in self.info.robot.body_names)
        self._pushes: list[_Push] = []
        self._paths: dict[str, ObjectPath] = {}
        self.reset()

    # -- RobotBackend -------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._joint_names

    @property
    def object_names(self) -> tuple[str, ...]:
        return self._objects

    @property
    def dt(self) -> float:
        return self.control_substeps * float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, joints: Mapping[str, float] | None = None) -> None:
        """Back to t = 0: the robot at `joints` (default: standing posture) on the floor, targets
        equal to that posture, objects at their initial poses, pushes and paths cleared."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        robot_settings: IcubSimSettings = self.settings.robot
        d.qpos[:] = standing_qpos(m, robot_settings, joints)
        all_act = np.arange(m.nu)
        d.ctrl[:] = d.qpos[m.jnt_qposadr[m.actuator_trnid[all_act, 0]]]
        for name in self._objects:
            bid, qa, va, mocap, eq = self._obj[name]
            d.mocap_pos[mocap] = d.qpos[qa:qa + 3]
            d.mocap_quat[mocap] = d.qpos[qa + 3:qa + 7]
            d.eq_active[eq] = 0
        self._pushes.clear()
        self._paths.clear()
        mujoco.mj_forward(m, d)
        self._sample_time = float(d.time)

    def write_joint_targets(self, q_des) -> None:
        ctrl = self.data.ctrl
        if isinstance(q_des, Mapping):
            idx, vals = [], []
            for name, value in q_des.items():
                if name not in self._index:
                    hint = (" (an actuated joint not in this backend's joint_names)"
                            if name in self.info.robot.joint_names else "")
                    raise ValueError(f"unknown joint {name!r} in joint targets{hint}; "
                                     f"joints: {', '.join(self._joint_names)}")
                v = float(value)
                if not math.isfinite(v):
                    raise ValueError(f"joint target for {name!r} is not finite: {value!r}")
                idx.append(self._index[name])
                vals.append(v)
            if idx:
                i = np.asarray(idx)
                ctrl[self._act[i]] = np.clip(vals, self._ctrl_lo[i], self._ctrl_hi[i])
            return
        q = np.asarray(q_des, dtype=float)
        n = len(self._joint_names)
        if q.shape != (n,):
            raise ValueError(f"joint targets have shape {q.shape}, expected ({n},) in the order "
                             f"{', '.join(self._joint_names)}")
        bad = ~np.isfinite(q)
        if bad.any():
            names = [self._joint_names[i] for i in np.flatnonzero(bad)]
            raise ValueError(f"non-finite joint target(s) for {', '.join(names)}: {q[bad].tolist()}")
        ctrl[self._act] = np.clip(q, self._ctrl_lo, self._ctrl_hi)

    def step(self, n: int = 1) -> None:
        m, d = self.model, self.data
        for _ in range(int(n) * self.control_substeps):
            if self._pushes or self._paths:
                self._apply_scripted(d.time)
            self._sample_time = float(d.time)      # mj_step computes the sensors, then integrates
            mujoco.mj_step(m, d)
        if self._pushes:
            self._apply_scripted(d.time)

    def read_sensors(self) -> dict[str, np.ndarray]:
        """The sensor snapshot MuJoCo computed at the start of the last physics step (`time` is that
        instant: one physics step before `self.time`, as a real robot's sensors are read before the
        command of the tick is applied). All channels are sampled at that same instant."""
        v = self.data.sensordata[self._gather]            # one copy; the entries below are views of it
        sl = self._slices
        out: dict[str, np.ndarray] = {"time": np.array(self._sample_time)}
        for key in self._public_keys:
            out[key] = v[sl[key]]
        out["q_des"] = self.data.ctrl[self._act]
        out["object_poses"] = v[sl["object_poses"]].reshape(self._n_obj, 7)
        if "object_pos" not in sl:
            out["object_pos"], out["object_quat"], out["object_lin_vel"] = (np.full(3, np.nan), np.full(4, np.nan),
                                                                             np.full(3, np.nan))
        # MuJoCo's force/torque sensors give the parent's wrench on the child (the site's body) in
        # the site frame; negated here: the distal side's wrench on the proximal side.
        n = self._n_ft
        w = np.empty((n, 6))
        w[:, :3] = v[sl["_ft_f"]].reshape(n, 3)
        w[:, 3:] = v[sl["_ft_t"]].reshape(n, 3)
        np.negative(w, out=w)
        R = _quats_to_matrices(v[sl["_ft_q"]].reshape(n, 4))                     # (n_ft, 3, 3)
        ww = np.matmul(R, w.reshape(n, 2, 3).transpose(0, 2, 1)).transpose(0, 2, 1).reshape(n, 6)
        for k, (key, key_world) in enumerate(self._ft_keys):
            out[key] = w[k]
            out[key_world] = ww[k]
        return out

    # -- ground truth and helpers ----------------------------------------------------------

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,)) of root_link in the world."""
        b = self._base_q
        return self.data.qpos[b:b + 3].copy(), self.data.qpos[b + 3:b + 7].copy()

    def base_tilt(self) -> float:
        """Angle between root_link's z axis and the world's z axis [rad] (0 upright)."""
        zz = float(self.data.xmat[self._root][8])
        return math.acos(max(-1.0, min(1.0, zz)))

    def robot_com(self) -> np.ndarray:
        """Centre of mass of the robot in the world [m] (3,)."""
        return self.data.subtree_com[self._root].copy()

    def robot_mass(self) -> float:
        return float(self.model.body_subtreemass[self._root])

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of object `name`."""
        qa = self._object(name)[1]
        return self.data.qpos[qa:qa + 3].copy(), self.data.qpos[qa + 3:qa + 7].copy()

    def set_object_pose(self, name: str, pos: Sequence[float], quat: Sequence[float] | None = None) -> None:
        """Teleport object `name` (velocity zeroed), e.g. to place a box before a run."""
        bid, qa, va, mocap, eq = self._object(name)
        p = np.asarray(pos, float).reshape(3)
        q = self.data.qpos[qa + 3:qa + 7].copy() if quat is None else np.asarray(quat, float).reshape(4)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise ValueError(f"object {name!r}: pose must be finite")
        self.data.qpos[qa:qa + 3] = p
        self.data.qpos[qa + 3:qa + 7] = q / np.linalg.norm(q)
        self.data.qvel[va:va + 6] = 0
        mujoco.mj_forward(self.model, self.data)
        self._sample_time = float(self.data.time)

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation matrix 3x3) of a site (URDF frames such as l_sole, l_hand_dh_frame)."""
        try:
            s = self.model.site(name).id
        except KeyError:
            raise ValueError(f"unknown site {name!r}") from None
        return self.data.site_xpos[s].copy(), self.data.site_xmat[s].reshape(3, 3).copy()

    def push(self, body: str, force: Sequence[float], duration: float, *, start: float | None = None,
             torque: Sequence[float] | None = None) -> None:
        """Apply a constant world-frame force [N] (and torque [N.m]) at the CoM of `body` from
        `start` (default: now) for `duration` seconds. Impulse = force * duration."""
        try:
            bid = self.model.body(body).id
        except KeyError:
            raise ValueError(f"unknown body {body!r} for push") from None
        f = np.asarray(force, float).reshape(3)
        t = np.zeros(3) if torque is None else np.asarray(torque, float).reshape(3)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(t))):
            raise ValueError(f"push on {body!r}: force/torque must be finite")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"push on {body!r}: duration must be > 0, got {duration!r}")
        t0 = self.time if start is None else float(start)
        self._pushes.append(_Push(bid, f, t, t0, t0 + float(duration)))
        self._apply_scripted(self.data.time)

    def set_object_path(self, name: str, path: ObjectPath) -> None:
        """Move object `name` along `path(t) -> (pos, quat or None)` through its handle weld (a
        "person" holding it). The weld pulls the box to the path with a stiff spring-damper."""
        bid, qa, va, mocap, eq = self._object(name)
        if not callable(path):
            raise ValueError(f"path for {name!r} must be callable t -> (pos, quat)")
        self._paths[name] = path
        self.data.mocap_pos[mocap] = self.data.qpos[qa:qa + 3]
        self.data.mocap_quat[mocap] = self.data.qpos[qa + 3:qa + 7]
        self.data.eq_active[eq] = 1
        self._apply_scripted(self.data.time)

    def move_object(self, name: str, target_pos: Sequence[float], duration: float,
                    start: float | None = None) -> MinJerkPath:
        """A person moves object `name` from where it is to `target_pos` in `duration` s (min-jerk),
        then keeps holding it there until `release_object`."""
        pos, quat = self.object_pose(name)
        path = MinJerkPath(pos, target_pos, self.time if start is None else start, duration, quat)
        self.set_object_path(name, path)
        return path

    def release_object(self, name: str) -> None:
        """The person lets go of object `name`."""
        eq = self._object(name)[4]
        self._paths.pop(name, None)
        self.data.eq_active[eq] = 0

    def self_contacts(self) -> list[tuple[str, str]]:
        """Robot-robot body pairs in contact now (sorted, unique); empty without self-collision."""
        m, d = self.model, self.data
        out = set()
        for c in d.contact[: d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if b1 in self._robot_bodies and b2 in self._robot_bodies:
                out.add(tuple(sorted((m.body(b1).name, m.body(b2).name))))
        return sorted(out)

    def contact_wrench(self, body: str, other: str | None = None) -> np.ndarray:
        """Total contact force [N] and torque about the body's origin [N.m] (world axes, (6,)) that
        other bodies (or only `other`) exert on `body`: ground truth for the F/T readings."""
        m, d = self.model, self.data
        try:
            bid = m.body(body).id
            oid = None if other is None else m.body(other).id
        except KeyError as e:
            raise ValueError(f"unknown body in contact_wrench: {e}") from None
        origin = d.xpos[bid]
        total = np.zeros(6)
        f6 = np.zeros(6)
        for i, c in enumerate(d.contact[: d.ncon]):
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if bid not in (b1, b2) or b1 == b2:
                continue
            if oid is not None and oid not in (b1, b2):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            frame = c.frame.reshape(3, 3)          # rows: normal (from geom1 to geom2), tangents
            f = frame.T @ f6[:3]                   # force on geom2 by geom1, world
            if b1 == bid:
                f = -f
            total[:3] += f
            total[3:] += np.cross(c.pos - origin, f)
        return total

    def _object(self, name: str):
        try:
            return self._obj[name]
        except KeyError:
            raise ValueError(f"unknown object {name!r}; objects: {', '.join(self._objects) or 'none'}") from None

    def _apply_scripted(self, t: float) -> None:
        d = self.data
        if self._pushes:
            d.xfrc_applied[:] = 0
            keep = []
            for p in self._pushes:
                if t < p.t_end - 1e-12:
                    keep.append(p)
                    if t >= p.t_start - 1e-12:
                        d.xfrc_applied[p.body_id, :3] += p.force
                        d.xfrc_applied[p.body_id, 3:] += p.torque
            self._pushes = keep
            if not keep:
                d.xfrc_applied[:] = 0
        for name, path in self._paths.items():
            mocap = self._obj[name][3]
            pos, quat = path(t)
            d.mocap_pos[mocap] = pos
            if quat is not None:
                d.mocap_quat[mocap] = quat


def _quat_outer_to_matrix() -> np.ndarray:
    """C (16, 9) with R(q).ravel() = kron(q, q) @ C for a unit quaternion q = (w, x, y, z)."""
    C = np.zeros((4, 4, 3, 3))
    w, x, y, z = range(4)

    def add(i, j, r, c, coef):
        C[i, j, r, c] += coef

    # R = (w^2 + x^2 - y^2 - z^2 ...) written with the products q_i q_j
    for (r, c), terms in {
        (0, 0): [(w, w, 1), (x, x, 1), (y, y, -1), (z, z, -1)],
        (1, 1): [(w, w, 1), (x, x, -1), (y, y, 1), (z, z, -1)],
        (2, 2): [(w, w, 1), (x, x, -1), (y, y, -1), (z, z, 1)],
        (0, 1): [(x, y, 2), (w, z, -2)], (1, 0): [(x, y, 2), (w, z, 2)],
        (0, 2): [(x, z, 2), (w, y, 2)], (2, 0): [(x, z, 2), (w, y, -2)],
        (1, 2): [(y, z, 2), (w, x, -2)], (2, 1): [(y, z, 2), (w, x, 2)],
    }.items():
        for i, j, coef in terms:
            add(i, j, r, c, coef)
    return C.reshape(16, 9)


_QUAT_TO_MAT = _quat_outer_to_matrix()


def _quats_to_matrices(q: np.ndarray) -> np.ndarray:
    """(k, 4) unit quaternions (w, x, y, z) -> (k, 3, 3) rotation matrices (two numpy calls)."""
    return ((q[:, :, None] * q[:, None, :]).reshape(-1, 16) @ _QUAT_TO_MAT).reshape(-1, 3, 3)


def run(backend: RobotBackend, duration: float, controller: Callable[[dict], object] | None = None,
        callbacks: Iterable[Callable[[RobotBackend], None]] = ()) -> None:
    """Run `backend` for `duration` seconds: each period read sensors, ask `controller(sensors)`
    for joint targets (None: keep the last ones), write them, step, then call each callback."""
    cbs = list(callbacks)
    n = int(round(duration / backend.dt))
    for _ in range(n):
        if controller is not None:
            target = controller(backend.read_sensors())
            if target is not None:
                backend.write_joint_targets(target)
        backend.step()
        for cb in cbs:
            cb(backend)
