"""Robot I/O: the `RobotBackend` contract and `RobotPort`, one robot of a simulated World.

`RobotBackend` is the contract the controller loop is written against, so that the same loop runs
on MuJoCo (a `RobotPort` of a `dshumanoid.sim.world.World`, or `MujocoBackend`, one robot in the
default scene), another simulator or the real robot:

    sensors = port.read_sensors()          # dict of numpy arrays, see below and SENSOR_KEYS
    q_des = controller.step(sensors)       # joint targets in port.joint_names order
    port.write_joint_targets(q_des)
    world.step(world.control_substeps)     # the world advances every robot (see sim.loop.run)

Sensor dictionary (all numpy float64 arrays; frames in the key's comment; quaternions w, x, y, z).
A port reads only its own robot's sensors (names `<prefix><sensor>` in the MuJoCo model):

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
    object_pos      (3,)    centre of the robot's target object (RobotPlacement.target_object,
                            SceneSettings.target_object; NaN without one) [m]
    object_quat     (4,)    its orientation
    object_lin_vel  (3,)    its velocity, world frame [m/s]
    object_ang_vel  (3,)    its angular velocity, world frame [rad/s]
    object_poses    (k, 7)  (pos, quat) of every object of the world, order `object_names`
"""
from __future__ import annotations

import abc
import math
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from .icub_mujoco import FT_SENSORS

if TYPE_CHECKING:  # the world imports this module
    from .world import World

FT_NAMES = tuple(FT_SENSORS)
SENSOR_KEYS = ("time", "q", "dq", "q_des", "tau", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel",
               "imu_quat", "imu_gyro", "imu_acc",
               *[f"{ft}_wrench" for ft in FT_NAMES], *[f"{ft}_wrench_world" for ft in FT_NAMES],
               "object_pos", "object_quat", "object_lin_vel", "object_ang_vel", "object_poses")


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


def step_count(n) -> int:
    """n as a number of steps: an integer >= 0 (int or NumPy integer; not bool, not 2.7)."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"number of steps must be an integer >= 0, got {n!r} ({type(n).__name__})")
    if n < 0:
        raise ValueError(f"number of steps must be an integer >= 0, got {n}")
    return int(n)


class RobotPort(RobotBackend):
    """One robot of a World seen as a RobotBackend: reads only its sensors, writes only its actuators.

    Parameters
    ----------
    world : the World holding the robot.
    robot : the robot's name (RobotPlacement.name).
    joint_names : joint order of q/dq/targets (default: all actuated joints, RobotModel order).
        Actuated joints left out (e.g. locked in the controller's model) keep their last target.
    target_object : the box reported as object_pos/quat/lin_vel/ang_vel (default: the placement's).

    `dt` is the world's control period (World.control_dt). A port does not advance a world of
    several robots: `step()` works only when the robot is alone in its world; otherwise the run
    loop (dshumanoid.sim.loop.run) or the caller steps the World, once for every robot.
    """

    def __init__(self, world: "World", robot: str, *, joint_names: Sequence[str] | None = None,
                 target_object: str | None = None):
        """The arguments as the class describes; ValueError for an unknown robot, an unknown or repeated joint
        name, or a target_object that is not an object of the world."""
        self.world = world
        self.name = robot
        info = world.robot_info(robot)            # raises ValueError for an unknown robot
        self.prefix = p = world.prefix(robot)
        m = world.model
        all_joints = list(info.joint_names)
        names = all_joints if joint_names is None else list(joint_names)
        unknown = [n for n in names if n not in all_joints]
        if unknown:
            raise ValueError(f"unknown joint name(s) {unknown}; the iCub has: {', '.join(all_joints)}")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"repeated joint name(s) in joint_names: {dup}")
        self._all_joints = frozenset(all_joints)
        self._joint_names = tuple(names)
        self._index = {n: i for i, n in enumerate(names)}
        self._act = np.array([m.actuator(f"{p}{n}").id for n in names], dtype=int)
        self._ctrl_lo = m.actuator_ctrlrange[self._act, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[self._act, 1].copy()
        objects = list(world.object_names)
        tgt = world.target_object(robot) if target_object is None else target_object
        if tgt is not None and tgt not in objects:
            raise ValueError(f"target_object {tgt!r} is not an object of the world; objects: "
                             f"{', '.join(objects) or 'none'}")
        self.target_object = tgt

        def sidx(*sensors: str) -> np.ndarray:
            """sensordata indices of the named sensors, concatenated."""
            parts = []
            for n in sensors:
                sensor = m.sensor(n)
                parts.append(np.arange(sensor.adr[0], sensor.adr[0] + sensor.dim[0]))
            return np.concatenate(parts)

        # read_sensors gathers sensordata once through one index array, then slices views of it.
        fts = list(info.ft_sensors)
        groups = [
            ("q", [f"{p}jpos_{n}" for n in names]), ("dq", [f"{p}jvel_{n}" for n in names]),
            ("tau", [f"{p}tau_{n}" for n in names]),
            ("base_pos", [f"{p}base_pos"]), ("base_quat", [f"{p}base_quat"]),
            ("base_lin_vel", [f"{p}base_linvel"]), ("base_ang_vel", [f"{p}base_angvel"]),
            ("imu_quat", [f"{p}imu_quat"]), ("imu_gyro", [f"{p}imu_gyro"]), ("imu_acc", [f"{p}imu_acc"]),
            ("_ft_f", [f"{p}{ft}_force" for ft in fts]), ("_ft_t", [f"{p}{ft}_torque" for ft in fts]),
            ("_ft_q", [f"{p}{ft}_quat" for ft in fts]),
            ("object_poses", [n for b in objects for n in (f"{b}_pos", f"{b}_quat")]),
        ]
        if tgt is not None:
            groups += [("object_pos", [f"{tgt}_pos"]), ("object_quat", [f"{tgt}_quat"]),
                       ("object_lin_vel", [f"{tgt}_linvel"]), ("object_ang_vel", [f"{tgt}_angvel"])]
        gather, self._slices = [], {}
        for key, sensors in groups:
            start = sum(len(g) for g in gather)
            idx = sidx(*sensors) if sensors else np.zeros(0, dtype=int)
            gather.append(idx)
            self._slices[key] = slice(start, start + len(idx))
        self._gather = np.concatenate(gather)
        self._n_ft = len(fts)
        self._n_obj = len(objects)
        self._ft_keys = [(f"{ft}_wrench", f"{ft}_wrench_world") for ft in fts]
        self._public_keys = [k for k, _ in groups if not k.startswith("_") and k != "object_poses"]

    # -- RobotBackend -------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint order of q, dq, tau and of the targets (the constructor's joint_names)."""
        return self._joint_names

    @property
    def dt(self) -> float:
        """Control period [s]: the world's control_dt."""
        return self.world.control_dt

    @property
    def time(self) -> float:
        """Current simulated time of the world [s]."""
        return self.world.time

    @property
    def actuator_ids(self) -> np.ndarray:
        """MuJoCo actuator ids of `joint_names` (a copy)."""
        return self._act.copy()

    def step(self, n: int = 1) -> None:
        """n control periods of the world, when this robot is alone in it (else RuntimeError)."""
        if len(self.world.robot_names) > 1:
            raise RuntimeError(f"robot {self.name!r} shares its world with {len(self.world.robot_names) - 1} "
                               "other robot(s): step the World (world.step) or use dshumanoid.sim.loop.run, "
                               "which steps it once for every robot")
        self.world.step(step_count(n) * self.world.control_substeps)

    def write_joint_targets(self, q_des) -> None:
        """Joint position targets [rad]: an array (len(joint_names),) in joint_names order, or a mapping
        name -> target; clipped to the actuators' control range. ValueError naming the problem for an
        unknown joint name, a wrong size or a non-finite target; nothing is written then."""
        ctrl = self.world.data.ctrl
        if isinstance(q_des, Mapping):
            idx, vals = [], []
            for name, value in q_des.items():
                if name not in self._index:
                    hint = (" (an actuated joint not in this backend's joint_names)"
                            if name in self._all_joints else "")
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

    def sensor_layout(self, model, description=None):
        """The SensorLayout (dshumanoid.control) of this port for a controller on `model` (its joint order)
        and `description` (a RobotDescription, default the iCub's: its feet's and hands' F/T sensors):
        indices into the world's data.sensordata and data.ctrl, for GraspController.step_flat (the tick
        without a sensor dict; see step_controller). ValueError for a model joint this port does not
        read, or an F/T sensor the robot does not have."""
        from .. import control
        desc = control.RobotDescription() if description is None else description
        missing = [n for n in model.joint_names if n not in self._index]
        if missing:
            raise ValueError(f"robot {self.name!r}: the port does not read model joint(s) {missing}; build the port "
                             "with joint_names=None or the model's joints")
        order = np.array([self._index[n] for n in model.joint_names], dtype=int)

        def at(key):
            return self._gather[self._slices[key]] if key in self._slices else None

        fts = list(self.world.robot_info(self.name).ft_sensors)

        def ft(name):
            if name not in fts:
                raise ValueError(f"robot {self.name!r} has no F/T sensor {name!r}; it has: {', '.join(fts)}")
            k = fts.index(name)
            return [int(i) for i in (*at("_ft_f")[3 * k:3 * k + 3], *at("_ft_t")[3 * k:3 * k + 3])]

        lay = control.SensorLayout()
        lay.q, lay.dq = at("q")[order].tolist(), at("dq")[order].tolist()
        lay.imu_quat, lay.imu_gyro = at("imu_quat").tolist(), at("imu_gyro").tolist()
        lay.foot_ft = [ft(desc.feet[f].ft_sensor) for f in range(2)]
        lay.hand_ft = [ft(desc.hands[f].ft_sensor) for f in range(2)]
        lay.wrench_sign = -1.0     # as read_sensors: the distal side's wrench on the proximal side
        lay.base_pos, lay.base_quat = at("base_pos").tolist(), at("base_quat").tolist()
        for key in ("object_pos", "object_quat", "object_lin_vel", "object_ang_vel"):
            idx = at(key)
            setattr(lay, key, idx.tolist() if idx is not None else [-1] * (4 if key == "object_quat" else 3))
        lay.command_index = self._act[order].tolist()
        lay.command_lo, lay.command_hi = self._ctrl_lo[order], self._ctrl_hi[order]
        lay.validate(model.njoints, self.world.data.sensordata.size, self.world.data.ctrl.size)
        return lay

    def step_controller(self, controller, layout=None) -> str:
        """One tick of a GraspController on this port without a sensor dict: the world's sensordata
        through `layout` (default: sensor_layout(controller.model, controller.description), built per
        call: build it once for a loop) to the tick, its targets into data.ctrl (clipped as
        write_joint_targets). The same tick as write_joint_targets(controller.step(read_sensors())).
        Returns the command status."""
        if layout is None:
            layout = self.sensor_layout(controller.model, controller.description)
        d = self.world.data
        return controller.step_flat(d.sensordata, self.world.sample_time, layout, d.ctrl)

    def read_sensors(self) -> dict[str, np.ndarray]:
        """The sensor snapshot MuJoCo computed at the start of the last physics step (`time` is that
        instant: one physics step before `self.time`, as a real robot's sensors are read before the
        command of the tick is applied). All channels are sampled at that same instant."""
        d = self.world.data
        v = d.sensordata[self._gather]            # one copy; the entries below are views of it
        sl = self._slices
        out: dict[str, np.ndarray] = {"time": np.array(self.world.sample_time)}
        for key in self._public_keys:
            out[key] = v[sl[key]]
        out["q_des"] = d.ctrl[self._act]
        out["object_poses"] = v[sl["object_poses"]].reshape(self._n_obj, 7)
        if "object_pos" not in sl:
            out["object_pos"], out["object_quat"] = np.full(3, np.nan), np.full(4, np.nan)
            out["object_lin_vel"], out["object_ang_vel"] = np.full(3, np.nan), np.full(3, np.nan)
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
