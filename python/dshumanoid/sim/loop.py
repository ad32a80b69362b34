"""The one simulation loop: controllers ticked through their robots' ports, the world stepped once
for all robots, scripted actors updated every physics step.

    world = World(WorldSettings(robots=(RobotPlacement("a", "a/"), ...), control_substeps=5))
    stats = run(world, {"a": controller_a, "b": None}, [Push("root_link", (30, 0, 0), 0.1,
                start=2.0, robot="a")], duration=10.0, callbacks=[log])
    stats.summary()        # per-controller tick times, physics time, real-time factor

Each control period (World.control_dt): for every robot with a controller, its port's sensors
go to the controller (a callable sensors -> joint targets, or an object with `.step(sensors)`;
None from it keeps the last targets), the targets are written to that robot only; then the
world advances control_substeps physics steps with the actors updated before each, and each
callback is called with the world. A robot mapped to None is not controlled (its actuators keep
their targets). The wall time of each controller's tick is recorded separately from the physics
(and from the ports' reads and writes), per robot.

A GraspController itself (not its bound `.step` or a wrapper) is ticked without a sensor dict:
RobotPort.step_controller reads data.sensordata and writes data.ctrl through the port's
SensorLayout, the same tick at a fraction of the glue's cost (its reading and writing then count
as the controller's time, not io_s).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Iterable, Mapping

import numpy as np

from ..control import GraspController
from .ports import RobotBackend, RobotPort

if TYPE_CHECKING:
    from .actors import Actor
    from .world import World

Controller = Callable[[dict], object]


@dataclass
class RunStats:
    """What one run measured. Wall times [s] (time.perf_counter).

    Fields: sim_time (simulated time covered [s]), ticks (control periods), controller_s (robot -> wall
    time of each of its ticks (ticks,) [s]), io_s (ports: reading sensors and writing targets, all
    robots), physics_s (World.step: physics and actors), callbacks_s (the run's callbacks), wall_s (the
    whole loop).
    """

    sim_time: float = 0.0                     # simulated time covered [s]
    ticks: int = 0                            # control periods
    controller_s: dict[str, np.ndarray] = field(default_factory=dict)   # robot -> wall time of each tick (ticks,)
    io_s: float = 0.0                         # ports: reading sensors and writing targets, all robots
    physics_s: float = 0.0                    # World.step: physics and actors
    callbacks_s: float = 0.0
    wall_s: float = 0.0                       # the whole loop

    @property
    def real_time_factor(self) -> float:
        """Simulated time / wall time of the whole loop (inf for an empty run)."""
        return self.sim_time / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> dict:
        """Per controller mean / p95 / max tick [ms]; totals [s]; real-time factors."""
        out = {"sim_time_s": self.sim_time, "ticks": self.ticks, "wall_s": self.wall_s,
               "physics_s": self.physics_s, "io_s": self.io_s, "callbacks_s": self.callbacks_s,
               "real_time_factor": self.real_time_factor,
               "real_time_factor_physics_only": self.sim_time / self.physics_s if self.physics_s > 0 else math.inf}
        for name, t in self.controller_s.items():
            ms = 1e3 * t
            out[f"controller_{name}"] = {
                "total_s": float(t.sum()), "mean_ms": float(ms.mean()) if ms.size else math.nan,
                "p95_ms": float(np.percentile(ms, 95)) if ms.size else math.nan,
                "max_ms": float(ms.max()) if ms.size else math.nan}
        return out


def _as_callable(name, c) -> Controller | None:
    if c is None or callable(c):
        return c
    step = getattr(c, "step", None)
    if callable(step):
        return step
    raise ValueError(f"controller for {name!r} must be callable sensors -> targets, have a .step(sensors) "
                     f"method, or be None; got {type(c).__name__}")


def run(world: "World | RobotBackend", controllers: Mapping[str | RobotPort, object] | None = None,
        actors: Iterable["Actor"] = (), duration: float | None = None, *,
        callbacks: Iterable[Callable] = ()) -> RunStats:
    """Run `world` for `duration` simulated seconds (rounded to whole control periods).

    controllers: robot name (or a RobotPort of the world, e.g. one with a joint subset) ->
        controller or None. Robots not named are not controlled.
    actors: scripted actors (dshumanoid.sim.actors), updated before every physics step. A list is
        used live: actors a callback appends take part, done ones are removed from it.
    callbacks: called with the world after each control period.

    Also takes the one-robot form `run(backend, duration, controller=None, callbacks=())` for any
    RobotBackend: a MujocoBackend runs this same loop on its world (its actors included, callbacks
    called with the backend); another back-end (a real robot) is read, written and stepped.
    """
    if isinstance(world, RobotBackend):
        return _run_backend(world, controllers, None if actors == () else actors, callbacks)
    if duration is None or not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"run: duration must be a finite number of seconds >= 0, got {duration!r}")
    entries: list[tuple[str, RobotPort, Controller]] = []
    for key, c in dict(controllers or {}).items():
        if isinstance(key, RobotPort):
            if key.world is not world:
                raise ValueError(f"run: the port of robot {key.name!r} belongs to another world")
            port = key
        elif key in world.robot_names:
            port = world.robot(key)
        else:
            raise ValueError(f"run: unknown robot {key!r} in controllers; robots: {', '.join(world.robot_names)}")
        fn = _as_callable(port.name, c)
        if isinstance(c, GraspController):
            # the tick without a sensor dict: sensordata and ctrl through index arrays (the same tick)
            layout = port.sensor_layout(c.model, c.description)
            fn = _FlatTick(port, c, layout)
        if fn is not None:
            entries.append((port.name, port, fn))
    names = [n for n, _, _ in entries]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"run: robot(s) {dup} have more than one controller")
    actor_list = actors if isinstance(actors, list) else list(actors)
    cbs = list(callbacks)
    n = int(round(duration / world.control_dt))
    stats = RunStats(controller_s={name: np.zeros(n) for name in names})
    substeps = world.control_substeps
    clock = time.perf_counter
    wall0 = clock()
    t_start = world.time
    for k in range(n):
        for name, port, fn in entries:
            _tick(port, fn, stats, name, k)
        t0 = clock()
        world.step(substeps, actor_list)
        t1 = clock()
        stats.physics_s += t1 - t0
        if cbs:
            for cb in cbs:
                cb(world)
            stats.callbacks_s += clock() - t1
        stats.ticks += 1
    stats.wall_s = clock() - wall0
    stats.sim_time = world.time - t_start
    return stats


class _FlatTick:
    """A GraspController ticked through its port's SensorLayout (as RobotPort.step_controller, with the
    world's sensordata and ctrl arrays bound once: views of MuJoCo's memory, valid as long as its data)."""

    def __init__(self, port: RobotPort, controller, layout):
        d = port.world.data
        self.world, self.layout = port.world, layout
        self.readings, self.commands, self.step = d.sensordata, d.ctrl, controller.step_flat

    def tick(self) -> None:
        self.step(self.readings, self.world.sample_time, self.layout, self.commands)


def _tick(port: RobotBackend, fn, stats: RunStats, name: str, k: int) -> None:
    """One control period of one robot: read, controller, write; the controller's wall time into
    stats.controller_s[name][k], the reading and writing into stats.io_s."""
    clock = time.perf_counter
    if isinstance(fn, _FlatTick):      # reading and writing are inside the tick: all of it is the controller's
        t0 = clock()
        fn.tick()
        stats.controller_s[name][k] = clock() - t0
        return
    t0 = clock()
    sensors = port.read_sensors()
    t1 = clock()
    target = fn(sensors)
    t2 = clock()
    if target is not None:
        port.write_joint_targets(target)
    stats.controller_s[name][k] = t2 - t1
    stats.io_s += (t1 - t0) + (clock() - t2)


def _run_backend(backend: RobotBackend, duration, controller, callbacks) -> RunStats:
    """run(backend, duration, controller, callbacks): the one-robot form."""
    if duration is None or not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"run: duration must be a finite number of seconds >= 0, got {duration!r}")
    cbs = list(callbacks)
    world = getattr(backend, "world", None)
    port = getattr(backend, "port", None)
    if world is not None and isinstance(port, RobotPort):
        # A MujocoBackend: the world loop, with the backend's own actors.
        return run(world, {port: controller}, backend.actors, duration,
                   callbacks=[lambda _w, cb=cb: cb(backend) for cb in cbs])
    fn = _as_callable("robot", controller)
    n = int(round(duration / backend.dt))
    stats = RunStats(controller_s={"robot": np.zeros(n)})
    clock = time.perf_counter
    wall0 = clock()
    t_start = backend.time
    for k in range(n):
        if fn is not None:
            _tick(backend, fn, stats, "robot", k)
        t0 = clock()
        backend.step()
        t1 = clock()
        stats.physics_s += t1 - t0
        for cb in cbs:
            cb(backend)
        stats.callbacks_s += clock() - t1
        stats.ticks += 1
    stats.wall_s = clock() - wall0
    stats.sim_time = backend.time - t_start
    return stats
