"""Robot back-ends: read sensors, write joint position targets, advance time.

`RobotBackend` (defined in `dshumanoid.sim.ports`, with the sensor dictionary every back-end
returns) is the contract the controller loop is written against, so that the same loop runs on
MuJoCo, another simulator or the real robot. `MujocoBackend` is the embedded default: one iCub in
the default scene (table, boxes), PD position-controlled:

    backend = MujocoBackend()
    while backend.time < 10.0:
        sensors = backend.read_sensors()          # dict of numpy arrays, see SENSOR_KEYS
        q_des = controller.step(sensors)          # joint targets in backend.joint_names order
        backend.write_joint_targets(q_des)
        backend.step()                            # one control period (backend.dt)

It is a one-robot `World` (dshumanoid.sim.world, robot "icub" under no name prefix, so the model's
names are the iCub's) plus that robot's `RobotPort`, with the scripted "person" and pushes of
dshumanoid.sim.actors kept in its own list of actors. Several robots: use the World, its ports
and `dshumanoid.sim.loop.run`.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from . import _gl

_gl.configure_gl()

from .actors import Actor, FollowPath, Grip, MinJerkPath, ObjectPath, Push  # noqa: E402
from .loop import run  # noqa: E402,F401  (re-exported: run(backend, duration, controller, callbacks))
from .ports import FT_NAMES, SENSOR_KEYS, RobotBackend, RobotPort, step_count  # noqa: E402,F401
from .scene import SceneInfo, SceneSettings  # noqa: E402
from .world import SimulationError, World, WorldSettings  # noqa: E402,F401

__all__ = ["FT_NAMES", "MinJerkPath", "MujocoBackend", "ObjectPath", "RobotBackend", "SENSOR_KEYS", "run"]


class MujocoBackend(RobotBackend):
    """The iCub in the MuJoCo scene, PD position-controlled (see icub_mujoco for the model).

    Parameters
    ----------
    scene : scene settings (robot, table, boxes); default SceneSettings().
    joint_names : joint order of q/dq/targets (default: all actuated joints, RobotModel order).
        Actuated joints left out (e.g. locked in the controller's model) keep their initial target.
    control_substeps : physics steps per control period (dt = control_substeps * timestep).

    `model` and `data` (mujoco.MjModel / MjData) are public for rendering and inspection; `world`
    is the one-robot World (robot `robot_name`), `port` its RobotPort, `actors` the scripted
    actors in force (pushes, the person's paths), updated every physics step by `step`.
    """

    robot_name = "icub"

    def __init__(self, scene: SceneSettings | None = None, *, joint_names: Sequence[str] | None = None,
                 control_substeps: int = 1):
        """Build the scene's MuJoCo world with the iCub standing (the parameters are in the class docstring)."""
        self.settings = (scene or SceneSettings()).validated()
        if int(control_substeps) != control_substeps or control_substeps < 1:
            raise ValueError(f"control_substeps must be a positive integer, got {control_substeps!r}")
        self.control_substeps = int(control_substeps)
        self.world = World(WorldSettings.from_scene(self.settings, control_substeps=self.control_substeps))
        self.model, self.data = self.world.model, self.world.data
        name = self.robot_name
        self.info = SceneInfo(self.world.robot_info(name), self.world.info.boxes, self.world.target_object(name),
                              self.settings.table)
        self.port = RobotPort(self.world, name, joint_names=joint_names)
        self._robot_bodies = set(int(b) for b in self.world.robot_body_ids(name))
        self.actors: list[Actor] = []
        self.reset()

    # -- RobotBackend -------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joint order of q, dq and the joint targets."""
        return self.port.joint_names

    @property
    def object_names(self) -> tuple[str, ...]:
        """The boxes' body names."""
        return self.world.object_names

    @property
    def dt(self) -> float:
        """The control period: one `step()` advances this much [s]."""
        return self.world.control_dt

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.world.time

    def reset(self, joints: Mapping[str, float] | None = None) -> None:
        """Back to t = 0: the robot at `joints` (default: standing posture) on the floor, targets
        equal to that posture, objects at their initial poses, pushes and paths cleared."""
        self.actors.clear()
        self.world.reset(None if joints is None else {self.robot_name: joints})

    def write_joint_targets(self, q_des) -> None:
        """The PD controllers' position targets (n,) [rad], in `joint_names` order."""
        self.port.write_joint_targets(q_des)

    def step(self, n: int = 1) -> None:
        """n control periods (an integer >= 0); SimulationError when MuJoCo's state diverged."""
        self.world.step(step_count(n) * self.control_substeps, self.actors)

    def read_sensors(self) -> dict[str, np.ndarray]:
        """The sensor snapshot MuJoCo computed at the start of the last physics step (`time` is that
        instant: one physics step before `self.time`, as a real robot's sensors are read before the
        command of the tick is applied). All channels are sampled at that same instant."""
        return self.port.read_sensors()

    # -- ground truth and helpers ----------------------------------------------------------

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,)) of root_link in the world."""
        return self.world.base_pose(self.robot_name)

    def base_tilt(self) -> float:
        """Angle between root_link's z axis and the world's z axis [rad] (0 upright)."""
        return self.world.base_tilt(self.robot_name)

    def robot_com(self) -> np.ndarray:
        """Centre of mass of the robot in the world [m] (3,)."""
        return self.world.robot_com(self.robot_name)

    def robot_mass(self) -> float:
        """The simulated robot's total mass [kg]."""
        return self.world.robot_mass(self.robot_name)

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of object `name`."""
        return self.world.object_pose(name)

    def set_object_pose(self, name: str, pos: Sequence[float], quat: Sequence[float] | None = None) -> None:
        """Teleport object `name` (velocity zeroed), e.g. to place a box before a run."""
        self.world.set_object_pose(name, pos, quat)

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation matrix 3x3) of a site (URDF frames such as l_sole, l_hand_dh_frame)."""
        return self.world.site_pose(name)

    def push(self, body: str, force: Sequence[float], duration: float, *, start: float | None = None,
             torque: Sequence[float] | None = None) -> Push:
        """Apply a constant world-frame force [N] (and torque [N.m]) at the CoM of `body` from
        `start` (default: now) for `duration` seconds. Impulse = force * duration."""
        try:
            self.world.body_id(body)
        except ValueError:
            raise ValueError(f"unknown body {body!r} for push") from None
        push = Push(body, force, duration, start=self.time if start is None else start, torque=torque)
        self._add(push)
        return push

    def set_object_path(self, name: str, path: ObjectPath, *, grip: Grip | None = None) -> FollowPath:
        """A "person" grips object `name` and pulls it along `path(t) -> (pos, quat or None)` through
        a force-limited spring-damper (`grip`, default actors.Grip()) until `release_object`."""
        self.world.object_pose(name)          # unknown object -> ValueError
        actor = FollowPath(name, path, hold=True, grip=grip)
        self._drop_object_actors(name)
        self._add(actor)
        return path

    def move_object(self, name: str, target_pos: Sequence[float], duration: float,
                    start: float | None = None, *, hold: bool = False, grip: Grip | None = None,
                    keep_if_free: bool = False, watch_relative_to: Sequence[str] = ()) -> MinJerkPath:
        """A person grips object `name` where it is and moves it to `target_pos` in `duration` s
        (min-jerk, through the spring-damper `grip`, default actors.Grip()), then lets go (from then
        on only the robot, the table or the floor act on it), unless `hold`: then the person keeps
        gripping it at the target until `release_object` (e.g. takes it away). keep_if_free: the
        person lets go at the end but catches it and keeps it if it falls (the robot had let go;
        actors.FollowPath), watching its fall against the bodies `watch_relative_to` (e.g. the
        robot's hands: a push jolting both down is no fall). Returns the path."""
        pos, quat = self.object_pose(name)
        path = MinJerkPath(pos, target_pos, self.time if start is None else start, duration, quat)
        actor = FollowPath(name, path, until=None if hold else path.t_end, hold=hold, grip=grip,
                           keep_if_free=keep_if_free, watch_relative_to=watch_relative_to)
        self._drop_object_actors(name)
        self._add(actor)
        return path

    def release_object(self, name: str) -> None:
        """The person lets go of object `name`."""
        self._drop_object_actors(name)
        self.world.release_object(name)

    def self_contacts(self) -> list[tuple[str, str]]:
        """Robot-robot body pairs in contact now (sorted, unique); empty without self-collision."""
        return self.world.self_contacts(self.robot_name)

    def contact_wrench(self, body: str, other: str | None = None) -> np.ndarray:
        """Total contact force [N] and torque about the body's origin [N.m] (world axes, (6,)) that
        other bodies (or only `other`) exert on `body`: ground truth for the F/T readings."""
        return self.world.contact_wrench(body, other)

    def add_actor(self, actor: Actor) -> Actor:
        """A scripted actor (sim.actors, e.g. a SpringPull on a hand) in force from now on; returns it."""
        if not isinstance(actor, Actor):
            raise TypeError(f"add_actor takes a sim.actors.Actor, got {type(actor).__name__}")
        self._add(actor)
        return actor

    def _add(self, actor: Actor) -> None:
        self.actors.append(actor)
        self.world.apply_actors(self.actors)        # in force now, as before the next step

    def _drop_object_actors(self, name: str) -> None:
        for a in self.actors:
            if isinstance(a, FollowPath) and a.obj == name:
                a.stop(self.world)
        self.actors[:] = [a for a in self.actors if not a.done]

