"""Scripted actors: a person moving or pulling an object, pushes on a robot.

An actor is updated before every physics step with the world and the time, acts through forces
on bodies (a person's grip on an object is a force-limited spring-damper, `Grip`: nothing in the
world is welded or constrained) and says when it is `done` (then the loop drops it):

    from dshumanoid.sim.actors import MoveObject, Push
    actors = [MoveObject("box", target_pos=(0.4, 0.1, 0.7), duration=2.0),   # then lets go
              Push("root_link", force=(30.0, 0.0, 0.0), duration=0.1, start=3.0, robot="a")]
    run(world, controllers, actors, duration=10.0)       # dshumanoid.sim.loop.run

Forces: while actors are stepped the world clears `xfrc_applied` before each physics step and
every actor adds its own (World.apply_actors), so overlapping pushes add up and an ended push or
grip leaves nothing behind. Times are simulated seconds (World.time); `start=None` means "from the
first update".
"""
from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from .._core.math import quat_angular_velocity

if TYPE_CHECKING:
    from .world import World

#: A path a person moves an object along: t [s] -> (position (3,) [m], quaternion (4,) or None to
#: keep the orientation).
ObjectPath = Callable[[float], tuple[Sequence[float], Sequence[float] | None]]

_EPS_T = 1e-12          # time comparisons: a step landing on an end time counts as past it


def _slerp(q0: np.ndarray, q1: np.ndarray, a: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (w, x, y, z) at fraction a in [0, 1]."""
    d = float(np.dot(q0, q1))
    if d < 0.0:                       # the shorter way round
        q1, d = -q1, -d
    if d > 1.0 - 1e-9:
        q = q0 + a * (q1 - q0)
        return q / np.linalg.norm(q)
    th = math.acos(d)
    return (math.sin((1 - a) * th) * q0 + math.sin(a * th) * q1) / math.sin(th)


class MinJerkPath:
    """A minimum-jerk straight-line path from `start` to `end` (world, [m]) between t0 and t0 + duration.

    Calling it with a time returns (position (3,), quaternion (4,) or None to keep orientation).
    `quat` is held along the path; with `end_quat` as well, the orientation turns from `quat` to
    `end_quat` (slerp) with the same min-jerk timing.
    """

    def __init__(self, start: Sequence[float], end: Sequence[float], t0: float, duration: float,
                 quat: Sequence[float] | None = None, end_quat: Sequence[float] | None = None):
        """start, end (3,) [m], t0 and duration > 0 [s], quat / end_quat (4,) (w, x, y, z) or None; ValueError
        naming the argument when one is not finite, duration <= 0, or end_quat comes without quat."""
        self.start = np.asarray(start, float).reshape(3)
        self.end = np.asarray(end, float).reshape(3)
        if not (np.all(np.isfinite(self.start)) and np.all(np.isfinite(self.end))):
            raise ValueError("MinJerkPath: start and end must be finite")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"MinJerkPath: duration must be > 0, got {duration!r}")
        if not math.isfinite(t0):
            raise ValueError(f"MinJerkPath: t0 must be finite, got {t0!r}")
        self.t0, self.duration = float(t0), float(duration)
        self.quat = None if quat is None else _unit_quat(quat, "MinJerkPath: quat")
        self.end_quat = None if end_quat is None else _unit_quat(end_quat, "MinJerkPath: end_quat")
        if self.end_quat is not None and self.quat is None:
            raise ValueError("MinJerkPath: end_quat needs the start orientation quat")

    @property
    def t_end(self) -> float:
        """Time the path reaches `end`: t0 + duration [s]."""
        return self.t0 + self.duration

    def __call__(self, t: float):
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        a = s ** 3 * (10 - 15 * s + 6 * s ** 2)
        quat = self.quat if self.end_quat is None else _slerp(self.quat, self.end_quat, a)
        return self.start + a * (self.end - self.start), quat


def _unit_quat(q: Sequence[float], what: str) -> np.ndarray:
    v = np.asarray(q, float).reshape(4)
    n = float(np.linalg.norm(v))
    if not (np.all(np.isfinite(v)) and n > 0):
        raise ValueError(f"{what} must be a finite non-zero (w, x, y, z), got {q!r}")
    return v / n


def _vec3(v: Sequence[float] | None, what: str) -> np.ndarray:
    a = np.zeros(3) if v is None else np.asarray(v, float).reshape(3)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {v!r}")
    return a


def _start_time(start: float | None, what: str) -> float | None:
    if start is not None and not math.isfinite(start):
        raise ValueError(f"{what}: start must be finite or None, got {start!r}")
    return None if start is None else float(start)


class Actor(abc.ABC):
    """Something scripted acting on a World. `update` is called before every physics step (and
    once after a batch of steps, so the world's data show the acts of its current time); it must
    give the same result when called twice at the same time. `done` True: it has finished and
    left nothing behind (the loop drops it)."""

    done: bool = False

    @abc.abstractmethod
    def update(self, world: "World", t: float) -> None:
        """Act on `world` at simulated time t [s]."""

    def stop(self, world: "World") -> None:
        """End now, undoing what lasts beyond a step (e.g. let go of a held object)."""
        self.done = True


class Push(Actor):
    """A constant world-frame force [N] (and torque [N.m]) at the CoM of a body from `start` for
    `duration` seconds (impulse = force * duration): a push on a robot, a nudge of an object.

    body: a body name of the world; with `robot` it is that robot's link (its prefix is added).
    """

    def __init__(self, body: str, force: Sequence[float], duration: float, *, start: float | None = None,
                 torque: Sequence[float] | None = None, robot: str | None = None):
        """force, torque (3,) [N, N.m] world frame, duration > 0 [s], start [s] or None (the first update);
        ValueError naming the body and the argument that is not finite or positive."""
        self.body, self.robot = str(body), robot
        self.force = _vec3(force, f"push on {body!r}: force")
        self.torque = _vec3(torque, f"push on {body!r}: torque")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"push on {body!r}: duration must be > 0, got {duration!r}")
        self.duration = float(duration)
        self.start = _start_time(start, f"push on {body!r}")
        self._bid: int | None = None
        self.done = False

    @property
    def end(self) -> float | None:
        """Time the push ends: start + duration [s] (None until the start is known)."""
        return None if self.start is None else self.start + self.duration

    def update(self, world: "World", t: float) -> None:
        """Add the force and torque to the body while start <= t < end; done from end on."""
        if self.done:
            return
        if self._bid is None:
            self._bid = world.body_id(self.body, self.robot)
        if self.start is None:
            self.start = float(t)
        if t >= self.start + self.duration - _EPS_T:
            self.done = True
            return
        if t >= self.start - _EPS_T:
            world.add_body_force(self._bid, self.force, self.torque)


@dataclass(frozen=True)
class Grip:
    """A person's hand on an object: a force-limited spring-damper in position and orientation
    between the object's body frame and the path's pose, plus the object's weight:

        f   = clip(stiffness (p_path - p) + damping (v_path - v) - m g,  |f|   <= max_force)
        tau = clip(rot_stiffness log(q_path q^-1) + rot_damping (w_path - w), |tau| <= max_torque)

    (world frame, f at the body's origin; log is the rotation vector). No constraint: the robot's
    hands and the table act on the object as on any free body, and a grip that would need more
    than max_force / max_torque (a robot holding on) lets the object lag the path.

    Defaults: a person moving a box of up to ~1 kg that a robot holds: 400 N/m with 40 N.s/m
    (about critically damped at 1 kg) reaches the 40 N limit 10 cm off the path, a firm but
    human hand; 4 N.m/rad, 0.08 N.m.s/rad, 2 N.m turn it (stable at 1 ms for the smallest
    campaign box, 2e-4 kg.m^2). carry_weight: the hand carries the object's weight (feed-forward
    m g, inside the force limit), so the spring's equilibrium does not sag under it.
    """

    stiffness: float = 400.0          # [N/m]
    damping: float = 40.0             # [N.s/m]
    max_force: float = 40.0           # [N]: a firm one-hand pull
    rot_stiffness: float = 4.0        # [N.m/rad]
    rot_damping: float = 0.08         # [N.m.s/rad]
    max_torque: float = 2.0           # [N.m]: a wrist turning a box
    carry_weight: bool = True

    def validated(self, what: str = "Grip") -> "Grip":
        """self; ValueError naming `what` and the field that is negative or not finite."""
        for f in ("stiffness", "damping", "max_force", "rot_stiffness", "rot_damping", "max_torque"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{what}: grip {f} must be finite and >= 0, got {v!r}")
        return self


def _rotation_from(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """Rotation vector (angle in [0, pi]) turning unit quaternion q_from onto q_to, world axes."""
    return quat_angular_velocity(q_to, q_from, 1.0, shortest_path=True)  # the rotation of one second


def _clip(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v * (limit / n) if n > limit else v


_PATH_DT = 1e-4     # [s] finite difference of the path for its velocity (any callable path)
# keep_if_free: a let-go object sinking this much [m] this fast [m/s] is falling (free fall passes both
# within 30 ms; a box a robot takes over settles slower, 1-2 cm in 0.2-0.3 s): the person catches it
CATCH_DROP_M = 0.005
CATCH_SPEED_MPS = 0.25
CATCH_WINDOW_S = 0.5   # keep_if_free: how long the person watches it after letting go [s]


class FollowPath(Actor):
    """A person holds object `obj` and moves it along `path(t) -> (pos, quat or None)` through a
    force-limited spring-damper grip (`Grip`: no weld, the robot's hands and the table still act
    on the object; the person carries its weight while gripping).

    until: time [s] the path ends (None: never); at `until` the person lets go (no force from
    then on, done) unless `hold`, then the grip stays at the path's last pose until
    `release`/`stop`. quat None keeps the orientation the object had when taken. The grip takes
    the object where it is at the first update (its pose should be the path's there).
    `force` / `torque`: what the hand applied at the last update (world [N], [N.m]; zero when not
    gripping); `holding`: the person grips the object.
    keep_if_free: at `until` the person lets go as usual but watches the object for CATCH_WINDOW_S:
    when it falls (sinks more than CATCH_DROP_M faster than CATCH_SPEED_MPS, e.g. a robot let go of
    it during the move and its retracting hands only touched it; not a box settling into a robot's
    hands as they take its weight), the person catches it and keeps gripping it as with `hold`;
    `kept` says so. A person handing an object over feels whether the other side took it; asking
    the contacts' geometry instead (a touch under an edge "supports" it) let boxes fall.
    watch_relative_to: bodies (e.g. the robot's hands) whose mean height the fall is measured
    against: a push that jolts the robot and the box in its hands down together is no fall.
    """

    def __init__(self, obj: str, path: ObjectPath, *, until: float | None = None, hold: bool = False,
                 grip: Grip | None = None, keep_if_free: bool = False, watch_relative_to: Sequence[str] = ()):
        """obj: object name; path: t [s] -> (position (3,) [m], quaternion (4,) or None); until [s] or None;
        grip: the hand's spring-damper (default Grip()). ValueError when path is not callable, until is not
        finite or a grip value is negative or not finite."""
        if not callable(path):
            raise ValueError(f"path for {obj!r} must be callable t -> (pos, quat)")
        if until is not None and not math.isfinite(until):
            raise ValueError(f"path for {obj!r}: until must be finite or None, got {until!r}")
        self.obj, self.path = str(obj), path
        self.until = None if until is None else float(until)
        self.hold = bool(hold)
        self.keep_if_free = bool(keep_if_free)
        self.kept = False              # caught after until (keep_if_free): nothing else held the object
        self._watch_from: float | None = None   # keep_if_free: let go at this time, watching for a fall
        self._watch_z = 0.0
        self.watch_relative_to = tuple(str(b) for b in watch_relative_to)
        self.grip = (Grip() if grip is None else grip).validated(f"path for {obj!r}")
        self.holding = False           # the person grips the object
        self.force, self.torque = np.zeros(3), np.zeros(3)
        self._bid: int | None = None
        self._weight = np.zeros(3)     # -m g: the hand carrying the object
        self._keep_quat: np.ndarray | None = None
        self.done = False

    def _relative_height(self, world: "World") -> tuple[float, float]:
        """The object's vertical velocity [m/s] and height [m], less the mean of watch_relative_to's."""
        vz = float(world.body_velocity(self._bid)[0][2])
        z = float(world.object_pose(self.obj)[0][2])
        if self.watch_relative_to:
            vz -= float(np.mean([world.body_velocity(b)[0][2] for b in self.watch_relative_to]))
            z -= float(np.mean([world.data.xpos[world.body_id(b)][2] for b in self.watch_relative_to]))
        return vz, z

    def _begin(self, world: "World", t: float) -> bool:
        """Called at every update before the grip is on: True when the person takes the object."""
        return True

    def _pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The path's pose at t, checked; the kept orientation where the path gives none."""
        pos, quat = self.path(t)
        pos = np.asarray(pos, float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"path of object {self.obj!r} at t = {t:.4f} s: position must be 3 finite numbers, "
                             f"got {pos!r}")
        if quat is None:
            return pos, self._keep_quat
        quat = np.asarray(quat, float)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or not np.linalg.norm(quat) > 0:
            raise ValueError(f"path of object {self.obj!r} at t = {t:.4f} s: quaternion must be 4 finite "
                             f"numbers, not all zero, got {quat!r}")
        return pos, quat / np.linalg.norm(quat)

    def update(self, world: "World", t: float) -> None:
        """Take the object (first update), pull it towards path(t) (path(until) after until) and let go at
        until unless `hold`; ValueError naming the object and time when the path gives a non-finite
        position or quaternion."""
        self.force, self.torque = np.zeros(3), np.zeros(3)
        if self.done:
            return
        if self._watch_from is not None:               # let go (keep_if_free): catch it if it falls
            vz, z = self._relative_height(world)
            if vz < -CATCH_SPEED_MPS and self._watch_z - z > CATCH_DROP_M:
                self._watch_from = None
                self.hold = self.kept = True
                world.grab_object(self.obj)
                self.holding = True
            elif t - self._watch_from >= CATCH_WINDOW_S - _EPS_T:
                self._watch_from = None
                self.done = True
                return
            else:
                return
        if not self.holding:
            if not self._begin(world, t):
                return
            self._bid = world.body_id(self.obj)
            self._keep_quat = world.object_pose(self.obj)[1]
            self._weight = -float(world.model.body_mass[self._bid]) * world.model.opt.gravity
            world.grab_object(self.obj)
            self.holding = True
        ended = self.until is not None and t >= self.until - _EPS_T
        t_path = min(t, self.until) if self.until is not None else t
        pos, quat = self._pose(t_path)
        world.move_handle(self.obj, pos, quat)          # the hand's target (a marker, no constraint)
        if ended and not self.hold and self.keep_if_free:
            world.release_object(self.obj)             # hands open, watching (above)
            self.holding = False
            self._watch_from, self._watch_z = t, self._relative_height(world)[1]
            return
        if ended and not self.hold:
            self.release(world)
            return
        if ended:
            vel, omega = np.zeros(3), np.zeros(3)
        else:
            pos0, quat0 = self._pose(t_path - _PATH_DT)
            vel = (pos - pos0) / _PATH_DT
            omega = _rotation_from(quat0, quat) / _PATH_DT
        g = self.grip
        p, q = world.object_pose(self.obj)
        v, w = world.body_velocity(self._bid)
        f = g.stiffness * (pos - p) + g.damping * (vel - v)
        if g.carry_weight:
            f = f + self._weight
        tau = g.rot_stiffness * _rotation_from(q, quat) + g.rot_damping * (omega - w)
        self.force, self.torque = _clip(f, g.max_force), _clip(tau, g.max_torque)
        world.add_body_force(self._bid, self.force, self.torque, point=p)

    def release(self, world: "World") -> None:
        """The person lets go now (no force from the next physics step on)."""
        if self.holding:
            world.release_object(self.obj)
            self.holding = False
        self.force, self.torque = np.zeros(3), np.zeros(3)
        self.done = True

    def stop(self, world: "World") -> None:
        """End now: the person lets go (as release)."""
        self.release(world)


class MoveObject(FollowPath):
    """A person takes object `obj` where it is at `start` (default: the first update) and moves it
    to `target_pos` [m] along a min-jerk straight line in `duration` s, turning it to `quat`
    (default: keeps its orientation), through the spring-damper `grip` (FollowPath), then lets go
    (no force: the object falls, or rests or stays where the robot holds it), unless `hold`: then
    it keeps gripping it at the target until `release`.
    `path` is the MinJerkPath once the person has taken the object (None before).
    """

    def __init__(self, obj: str, target_pos: Sequence[float], duration: float, *, start: float | None = None,
                 quat: Sequence[float] | None = None, hold: bool = False, grip: Grip | None = None,
                 keep_if_free: bool = False):
        """target_pos (3,) [m], duration > 0 [s], start [s] or None (the first update), quat (4,) (w, x, y, z)
        or None (keep the orientation), grip (default Grip()), keep_if_free (FollowPath); ValueError naming
        the object and the bad argument."""
        self.target = _vec3(target_pos, f"MoveObject {obj!r}: target_pos")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"MoveObject {obj!r}: duration must be > 0, got {duration!r}")
        self.duration = float(duration)
        self.start = _start_time(start, f"MoveObject {obj!r}")
        self.end_quat = None if quat is None else _unit_quat(quat, f"MoveObject {obj!r}: quat")
        super().__init__(obj, self._unset_path, hold=hold, grip=grip, keep_if_free=keep_if_free)
        self.path = None

    @staticmethod
    def _unset_path(t):
        raise RuntimeError("MoveObject: the path is made when the person takes the object")

    def _begin(self, world: "World", t: float) -> bool:
        if self.start is not None and t < self.start - _EPS_T:
            return False
        t0 = float(t) if self.start is None else self.start
        pos, q0 = world.object_pose(self.obj)
        self.path = MinJerkPath(pos, self.target, t0, self.duration, q0, self.end_quat)
        self.until = self.path.t_end
        return True


class SpringPull(Actor):
    """A person pulling a body towards an anchor through a force-limited spring-damper:

        f = clip(stiffness (anchor(t) - p) - damping v, |f| <= max_force)

    applied at a point of the body (`point`, in the body frame [m]; default its origin), where p
    and v are that point's world position and velocity. body: a body name (an object, or with
    `robot` that robot's link, e.g. a hand). anchor: a world point (3,) [m] or t -> (3,).
    stiffness [N/m], damping [N.s/m], max_force [N]; active from `start` for `duration` s (None:
    until stopped). `force` is the force of the last update (world, [N]).
    """

    def __init__(self, body: str, anchor: Sequence[float] | Callable[[float], Sequence[float]], *,
                 stiffness: float, max_force: float, damping: float = 0.0, start: float | None = None,
                 duration: float | None = None, point: Sequence[float] | None = None, robot: str | None = None):
        """The arguments as the class describes; ValueError naming the body and the argument when stiffness,
        max_force or damping is negative or not finite, duration <= 0, or anchor / point is not 3 finite numbers."""
        self.body, self.robot = str(body), robot
        for name, v in (("stiffness", stiffness), ("max_force", max_force), ("damping", damping)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SpringPull on {body!r}: {name} must be finite and >= 0, got {v!r}")
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"SpringPull on {body!r}: duration must be > 0 or None, got {duration!r}")
        self.anchor = anchor if callable(anchor) else _vec3(anchor, f"SpringPull on {body!r}: anchor")
        self.stiffness, self.max_force, self.damping = float(stiffness), float(max_force), float(damping)
        self.start = _start_time(start, f"SpringPull on {body!r}")
        self.duration = None if duration is None else float(duration)
        self.point = _vec3(point, f"SpringPull on {body!r}: point")
        self.force = np.zeros(3)
        self._bid: int | None = None
        self.done = False

    def update(self, world: "World", t: float) -> None:
        """Apply the spring-damper force at the point while start <= t < start + duration; done after."""
        self.force = np.zeros(3)
        if self.done:
            return
        if self._bid is None:
            self._bid = world.body_id(self.body, self.robot)
        if self.start is None:
            self.start = float(t)
        if self.duration is not None and t >= self.start + self.duration - _EPS_T:
            self.done = True
            return
        if t < self.start - _EPS_T:
            return
        p, v = world.body_point_state(self._bid, self.point)
        a = np.asarray(self.anchor(t) if callable(self.anchor) else self.anchor, float).reshape(3)
        self.force = _clip(self.stiffness * (a - p) - self.damping * v, self.max_force)
        world.add_body_force(self._bid, self.force, point=p)
