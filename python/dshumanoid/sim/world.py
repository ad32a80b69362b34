"""The simulated world: floor, tables, boxes and any number of iCubs, each under a name prefix.

    from dshumanoid.sim.world import RobotPlacement, World, WorldSettings
    world = World(WorldSettings(robots=(RobotPlacement("a", "a/", xy=(-0.6, 0.0), yaw=0.0),
                                        RobotPlacement("b", "b/", xy=(0.6, 0.0), yaw=math.pi)),
                                tables=(), boxes=()))
    a, b = world.robot("a"), world.robot("b")     # RobotPort: that robot's sensors and actuators
    a.write_joint_targets(a.read_sensors()["q"])
    world.step()                                  # one physics step for every robot and object

World frame: z up, floor at z = 0. A robot's placement is the floor point below its root_link
and the yaw of the direction it faces (0: +x). Its "robot frame" (x forward, y left, z up, origin
on the floor below root_link at the start) maps to the world with RobotPlacement.world_point, e.g.
to put a table in front of each robot.

Build (MjSpec). Each robot is built by icub_mujoco.build_icub_spec at the origin facing +x and
attached with MjSpec.attach under a frame at its placement, with its prefix on every name
(bodies, joints, actuators, sensors, sites, geoms, meshes): robot "a" with prefix "a/" has the
body "a/root_link", the joint "a/l_knee", the sensor "a/jpos_l_knee". Prefix "" (the default
single robot) keeps the iCub's own names. The world's elements (floor, tables, boxes, handles)
carry no prefix. Each robot gets its own collision bit, so two robots collide with each other
(see icub_mujoco's rule).

Objects. Boxes are free bodies with sensors `<box>_pos`, `<box>_quat`, `<box>_linvel`, `<box>_angvel`
(world frame); each has a mocap body `<box>_handle` with no geom and no constraint: a marker of where a "person" pulls it
(grab_object / move_handle / release_object, used by the grip actors of dshumanoid.sim.actors,
which act by forces only). Nothing in the world is welded to an object. Forces on bodies go through
`xfrc_applied` (add_body_force); while actors are stepped it belongs to them: it is cleared before
every physics step and each actor adds its forces (and once more after the last actor is gone).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from . import _gl

_gl.configure_gl()
import mujoco  # noqa: E402

from .icub_mujoco import (  # noqa: E402
    COLLISION_AFFINITY, COLLISION_GROUPS, MAX_ROBOTS, IcubModelInfo, IcubSimSettings, add_icub,
    build_icub_spec, configure_spec, robot_collision_bit, standing_qpos, unknown_fields,
)
from .ports import RobotPort, step_count  # noqa: E402
from .scene import CAMERAS, BoxSpec, SceneSettings, TableSpec, _lookat_xyaxes, default_boxes  # noqa: E402

if TYPE_CHECKING:
    from .actors import Actor

_ENV = dict(contype=COLLISION_GROUPS["ENV"], conaffinity=COLLISION_AFFINITY["ENV"])
# MuJoCo warnings after which its state is not the physics any more (it resets a diverged state)
_DIVERGENCE_WARNINGS = (int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQVEL),
                        int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADCTRL),
                        int(mujoco.mjtWarning.mjWARN_CONTACTFULL), int(mujoco.mjtWarning.mjWARN_CNSTRFULL))
_DIVERGENCE_INDEX = np.array(_DIVERGENCE_WARNINGS)
_WARNING_NAMES = {w: mujoco.mjtWarning(w).name.removeprefix("mjWARN_") for w in _DIVERGENCE_WARNINGS}
_BODY_EQUALITIES = (int(mujoco.mjtEq.mjEQ_WELD), int(mujoco.mjtEq.mjEQ_CONNECT))   # bind bodies or sites


class SimulationError(RuntimeError):
    """MuJoCo's state diverged (and was reset by MuJoCo): the run is not physics any more."""

_DEFAULT_ROBOT = IcubSimSettings()


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


@dataclass(frozen=True)
class RobotPlacement:
    """One robot of a world.

    name: what the world, the run loop and the controllers' mapping call it.
    prefix: prepended to every name of its model (bodies, joints, actuators, sensors, sites,
      geoms); "" keeps the iCub's own names (at most one robot of a world can have it).
    xy: the floor point below root_link at the start [m].
    yaw: the direction the robot faces [rad] (0: world +x). root_link's x axis points backwards on
      the iCub, so root_link itself is yawed by yaw + pi.
    settings: the simulated iCub; its base_xy/base_yaw stay at their defaults (the placement says
      where the robot is).
    target_object: the box its port reports as object_pos/quat/lin_vel/ang_vel (None: the first box).
    """

    name: str = "icub"
    prefix: str = ""
    xy: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    settings: IcubSimSettings = field(default_factory=IcubSimSettings)
    target_object: str | None = None

    def validated(self) -> "RobotPlacement":
        """self after checking it: ValueError naming the robot and the field for an empty name, a non-finite
        xy or yaw, bad settings, or settings.base_xy/base_yaw moved from their defaults."""
        if not self.name:
            raise ValueError("RobotPlacement.name is empty")
        if len(self.xy) != 2 or not all(math.isfinite(v) for v in self.xy):
            raise ValueError(f"robot {self.name!r}: xy must be 2 finite numbers, got {self.xy!r}")
        if not math.isfinite(self.yaw):
            raise ValueError(f"robot {self.name!r}: yaw must be finite, got {self.yaw!r}")
        self.settings.validated()
        if (tuple(self.settings.base_xy) != tuple(_DEFAULT_ROBOT.base_xy)
                or self.settings.base_yaw != _DEFAULT_ROBOT.base_yaw):
            raise ValueError(f"robot {self.name!r}: place it with RobotPlacement.xy/yaw; settings.base_xy "
                             f"{self.settings.base_xy!r} and settings.base_yaw {self.settings.base_yaw!r} must "
                             "keep their defaults")
        return self

    def robot_settings(self) -> IcubSimSettings:
        """The robot's IcubSimSettings with the base pose of this placement (for standing_qpos)."""
        return dataclasses.replace(self.settings, base_xy=tuple(self.xy), base_yaw=self.yaw + math.pi)

    def world_point(self, p_robot: Sequence[float]) -> np.ndarray:
        """A point of the robot frame (x forward, y left, z up [m]; 2 or 3 numbers) in the world (3,)."""
        p = np.zeros(3)
        v = np.asarray(p_robot, float).ravel()
        if v.shape not in ((2,), (3,)):
            raise ValueError(f"robot {self.name!r}: world_point needs 2 or 3 numbers, got {p_robot!r}")
        p[:len(v)] = v
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([self.xy[0] + c * p[0] - s * p[1], self.xy[1] + s * p[0] + c * p[1], p[2]])

    def world_yaw(self, yaw_robot: float = 0.0) -> float:
        """A yaw in the robot frame [rad] as a world yaw [rad]."""
        return self.yaw + float(yaw_robot)

    @classmethod
    def from_dict(cls, values: Mapping[str, object]) -> "RobotPlacement":
        """From a mapping (parsed YAML), settings as a mapping of IcubSimSettings fields; validated. ValueError
        naming unknown fields."""
        unknown, known = unknown_fields(cls, values)
        if unknown:
            raise ValueError(f"unknown RobotPlacement field(s): {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        v = dict(values)
        if isinstance(v.get("settings"), Mapping):
            v["settings"] = IcubSimSettings.from_dict(v["settings"])
        return cls(**v).validated()


@dataclass(frozen=True)
class WorldSettings:
    """The whole world.

    robots: the robots (default: one iCub at the origin facing +x, prefix "": today's names).
    tables: static tables (default: one in front of the default robot); () for none.
    boxes: graspable boxes; None: the three default boxes on the first table (or a default one).
    floor_friction: sliding friction of the floor.
    control_substeps: physics steps per control period (World.control_dt).
    offscreen_size: largest offscreen frame (width, height) [px].
    cameras: named cameras: name -> (position, point looked at) [m].
    """

    robots: tuple[RobotPlacement, ...] = (RobotPlacement(),)
    tables: tuple[TableSpec, ...] = (TableSpec(),)
    boxes: tuple[BoxSpec, ...] | None = None
    floor_friction: float = 1.0
    control_substeps: int = 1
    offscreen_size: tuple[int, int] = (1280, 720)
    cameras: Mapping[str, tuple[Sequence[float], Sequence[float]]] = field(default_factory=lambda: dict(CAMERAS))

    def resolved_boxes(self) -> tuple[BoxSpec, ...]:
        """The boxes of the world: `boxes`, or when None the default boxes on the first table (or on a default
        table when there is none)."""
        if self.boxes is not None:
            return tuple(self.boxes)
        return default_boxes(self.tables[0] if self.tables else TableSpec())

    def resolved_targets(self) -> dict[str, str | None]:
        """Robot name -> its target object (None when the world has no box)."""
        boxes = self.resolved_boxes()
        first = boxes[0].name if boxes else None
        return {r.name: (r.target_object if r.target_object is not None else first) for r in self.robots}

    def validated(self) -> "WorldSettings":
        """self after checking it (every robot, table and box too): ValueError naming the field for no robot
        or too many, repeated robot names/prefixes, table or box names, robots whose timestep or
        solver_iterations differ, a target_object that is not a box, and bad floor_friction or
        control_substeps."""
        robots = tuple(self.robots)
        if not robots:
            raise ValueError("WorldSettings.robots is empty: a world needs at least one robot")
        if len(robots) > MAX_ROBOTS:
            raise ValueError(f"WorldSettings.robots: {len(robots)} robots, at most {MAX_ROBOTS}")
        for r in robots:
            if not isinstance(r, RobotPlacement):
                raise ValueError(f"WorldSettings.robots holds {r!r}, not a RobotPlacement")
            r.validated()
        for what, values in (("robot name", [r.name for r in robots]), ("robot prefix", [r.prefix for r in robots])):
            dup = sorted({v for v in values if values.count(v) > 1})
            if dup:
                raise ValueError(f"repeated {what}(s) {dup} in WorldSettings.robots: each robot needs its own")
        first = robots[0].settings
        for r in robots[1:]:
            for f in ("timestep", "solver_iterations"):
                if getattr(r.settings, f) != getattr(first, f):
                    raise ValueError(f"robot {r.name!r}: settings.{f} {getattr(r.settings, f)!r} differs from "
                                     f"{getattr(first, f)!r} of robot {robots[0].name!r}: the world's physics "
                                     "options are shared")
        tables = tuple(self.tables)
        names = [t.validated().name for t in tables]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"repeated table name(s) {dup}: give each TableSpec its own name")
        boxes = self.resolved_boxes()
        bnames = [b.validated().name for b in boxes]
        dup = sorted({n for n in bnames if bnames.count(n) > 1})
        if dup:
            raise ValueError(f"repeated box name(s): {', '.join(dup)}")
        for r in robots:
            if r.target_object is not None and r.target_object not in bnames:
                raise ValueError(f"robot {r.name!r}: target_object {r.target_object!r} is not a box; boxes: "
                                 f"{', '.join(bnames) or 'none'}")
        if not (math.isfinite(self.floor_friction) and self.floor_friction >= 0):
            raise ValueError(f"WorldSettings.floor_friction must be >= 0, got {self.floor_friction!r}")
        if int(self.control_substeps) != self.control_substeps or self.control_substeps < 1:
            raise ValueError(f"control_substeps must be a positive integer, got {self.control_substeps!r}")
        return self

    @classmethod
    def from_scene(cls, scene: SceneSettings, *, control_substeps: int = 1) -> "WorldSettings":
        """The world of a one-robot SceneSettings: the robot under no prefix at settings.robot.base_xy,
        facing base_yaw - pi (root_link's x axis points backwards)."""
        r = scene.robot
        robot = dataclasses.replace(r, base_xy=_DEFAULT_ROBOT.base_xy, base_yaw=_DEFAULT_ROBOT.base_yaw)
        placement = RobotPlacement("icub", "", tuple(r.base_xy), r.base_yaw - math.pi, robot, scene.target_object)
        return cls(robots=(placement,), tables=() if scene.table is None else (scene.table,),
                   boxes=scene.resolved_boxes(), floor_friction=scene.floor_friction,
                   control_substeps=control_substeps,
                   offscreen_size=tuple(scene.offscreen_size))

    @classmethod
    def from_dict(cls, values: Mapping[str, object]) -> "WorldSettings":
        """From a mapping (parsed YAML): robots/tables/boxes as lists of mappings."""
        unknown, known = unknown_fields(cls, values)
        if unknown:
            raise ValueError(f"unknown WorldSettings field(s): {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        v = dict(values)
        if "robots" in v:
            v["robots"] = tuple(r if isinstance(r, RobotPlacement) else RobotPlacement.from_dict(r) for r in v["robots"])
        if "tables" in v:
            v["tables"] = tuple(t if isinstance(t, TableSpec) else TableSpec(**t) for t in v["tables"])
        if v.get("boxes") is not None:
            v["boxes"] = tuple(b if isinstance(b, BoxSpec) else BoxSpec(**b) for b in v["boxes"])
        return cls(**v).validated()


@dataclass
class WorldInfo:
    """What the builder made, by name (robot names unprefixed in IcubModelInfo).

    Fields: robots (robot name -> its IcubModelInfo, names without prefix), placements (robot name ->
    RobotPlacement), boxes and tables (the BoxSpecs and TableSpecs built), targets (robot name -> its
    target object, None without boxes).
    """

    robots: dict[str, IcubModelInfo]          # robot name -> its model info (names without prefix)
    placements: dict[str, RobotPlacement]
    boxes: tuple[BoxSpec, ...]
    tables: tuple[TableSpec, ...]
    targets: dict[str, str | None]            # robot name -> target object


def _tag_robot_collisions(spec: mujoco.MjSpec, info: IcubModelInfo, index: int, n_robots: int) -> None:
    """Robot `index` of n (its collision geoms in `spec`, unprefixed): its bit in contype, every
    other robot's in conaffinity, so that robot-vs-robot contacts are on."""
    mine = robot_collision_bit(index)
    others = sum(robot_collision_bit(k) for k in range(n_robots) if k != index)
    for name in info.collision_group:
        g = spec.geom(name)
        g.contype = int(g.contype) | mine
        g.conaffinity = int(g.conaffinity) | others


def build_world_spec(settings: WorldSettings | None = None) -> tuple[mujoco.MjSpec, WorldInfo]:
    """The world as a MjSpec: robots first (their bodies are the hub of the contact graph), then
    floor, lights, cameras, tables and boxes with their handles and sensors."""
    s = (settings or WorldSettings()).validated()
    spec = mujoco.MjSpec()
    spec.modelname = "world"
    configure_spec(spec, s.robots[0].settings)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth = int(s.offscreen_size[0])
    spec.visual.global_.offheight = int(s.offscreen_size[1])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.quality.shadowsize = 2048
    spec.visual.quality.offsamples = 2          # anti-aliasing; software GL pays per sample
    world = spec.worldbody

    robots: dict[str, IcubModelInfo] = {}
    for k, r in enumerate(s.robots):
        # Built at the origin facing +x; the frame places and turns it.
        frame = world.add_frame(pos=[r.xy[0], r.xy[1], 0.0], quat=_yaw_quat(r.yaw))
        if r.prefix:
            child, info = build_icub_spec(r.settings)
            _tag_robot_collisions(child, info, k, len(s.robots))
            spec.attach(child, prefix=r.prefix, frame=frame)
        else:
            # No prefix: built in place (MuJoCo warns about attaching under an empty prefix).
            info = add_icub(spec, r.settings, frame=frame)
            _tag_robot_collisions(spec, info, k, len(s.robots))
        robots[r.name] = info

    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=512, height=512,
                           rgb1=[0.32, 0.36, 0.40], rgb2=[0.26, 0.29, 0.33])
    mat = spec.add_material(name="floor", texrepeat=[8, 8], texuniform=True, reflectance=0.0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=256, height=256,
                     rgb1=[0.55, 0.65, 0.8], rgb2=[0.1, 0.1, 0.15])
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="floor",
                   friction=[s.floor_friction, 0.005, 0.0001], **_ENV)
    world.add_light(name="sun", pos=[1.0, -1.0, 3.0], dir=[-0.3, 0.3, -1.0], diffuse=[0.6, 0.6, 0.6],
                    castshadow=True, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    for name, (pos, target) in s.cameras.items():
        world.add_camera(name=name, pos=list(pos), xyaxes=_lookat_xyaxes(pos, target))

    for t in s.tables:
        cx, cy = t.center_xy
        sx, sy = t.top_size[0] / 2, t.top_size[1] / 2
        body = world.add_body(name=t.name, pos=[cx, cy, 0.0], quat=_yaw_quat(t.yaw))
        body.add_geom(name=f"{t.name}_top", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[sx, sy, t.thickness / 2], pos=[0, 0, t.height - t.thickness / 2],
                      friction=[t.friction, 0.005, 0.0001], rgba=list(t.rgba), **_ENV)
        leg = 0.02
        for i, (dx, dy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            body.add_geom(name=f"{t.name}_leg{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                          size=[leg, leg, (t.height - t.thickness) / 2],
                          pos=[dx * (sx - leg), dy * (sy - leg), (t.height - t.thickness) / 2],
                          rgba=list(t.rgba), **_ENV)

    boxes = s.resolved_boxes()
    for b in boxes:
        body = world.add_body(name=b.name, pos=list(b.pos), quat=list(b.quat))
        body.add_freejoint(name=f"{b.name}_free")
        half = np.asarray(b.size) / 2
        stiff = {} if b.contact_time_constant is None else {"solref": [float(b.contact_time_constant), 1.0]}
        body.add_geom(name=f"{b.name}_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
                      friction=[b.friction, b.torsional_friction, 0.0001], condim=4, rgba=list(b.rgba),
                      priority=1, **stiff, **_ENV)  # its friction (and solref), not the pair's mix: BoxSpec's count
        # Inertia from the box geometry and its mass (inertiafromgeom is off for the robot).
        body.mass = b.mass
        body.ipos = [0.0, 0.0, 0.0]      # must be set explicitly (MjSpec's default NaN means "unset")
        body.iquat = [1.0, 0.0, 0.0, 0.0]
        body.inertia = [b.mass / 12 * (b.size[1] ** 2 + b.size[2] ** 2),
                        b.mass / 12 * (b.size[0] ** 2 + b.size[2] ** 2),
                        b.mass / 12 * (b.size[0] ** 2 + b.size[1] ** 2)]
        body.explicitinertial = True
        for suffix, stype in (("pos", mujoco.mjtSensor.mjSENS_FRAMEPOS), ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
                              ("linvel", mujoco.mjtSensor.mjSENS_FRAMELINVEL),
                              ("angvel", mujoco.mjtSensor.mjSENS_FRAMEANGVEL)):
            spec.add_sensor(name=f"{b.name}_{suffix}", type=stype, objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=b.name)
        # the person's hand target: a marker only (the grip is a force, actors.Grip)
        handle = world.add_body(name=f"{b.name}_handle", pos=list(b.pos), quat=list(b.quat), mocap=True)
        handle.add_site(name=f"{b.name}_handle_site", size=[0.01, 0.01, 0.01], group=4)
    dedup = getattr(spec, "dedup_assets", None)     # MuJoCo >= 4.1
    if dedup is not None:
        dedup()           # one copy of each robot mesh: compiling two robots then costs about one
    info = WorldInfo(robots, {r.name: r for r in s.robots}, boxes, tuple(s.tables), s.resolved_targets())
    return spec, info


@dataclass
class _Robot:
    """Ids of one robot in the compiled model."""

    index: int
    name: str
    prefix: str
    placement: RobotPlacement
    settings: IcubSimSettings          # with the placement's base pose
    info: IcubModelInfo
    root: int                          # root_link body id
    qpos_adr: int                      # free joint
    body_ids: np.ndarray
    actuators: np.ndarray              # actuator ids in info.joint_names order


class World:
    """A MuJoCo world of several robots, tables and boxes (see the module docstring).

    `model` and `data` (mujoco.MjModel / MjData) are public for rendering and inspection. Robots
    are named as in WorldSettings.robots; body and site names passed to the methods below are the
    model's (prefixed) names, or with `robot=` that robot's link names.
    """

    def __init__(self, settings: WorldSettings | None = None):
        """Build and compile the world of `settings` (default: WorldSettings()) and reset it; ValueError
        for invalid settings or when MuJoCo cannot compile the world."""
        self.settings = (settings or WorldSettings()).validated()
        spec, self.info = build_world_spec(self.settings)
        try:
            self.model = spec.compile()
        except Exception as e:  # mujoco raises ValueError or RuntimeError depending on the version
            raise ValueError(f"MuJoCo could not compile the world: {e}") from e
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)        # standing_qpos's kinematics
        m = self.model
        self.control_substeps = int(self.settings.control_substeps)
        self._robots: dict[str, _Robot] = {}
        self._body_robot = np.full(m.nbody, -1, dtype=int)     # body id -> robot index (-1: none)
        for k, r in enumerate(self.settings.robots):
            info = self.info.robots[r.name]
            p = r.prefix
            bodies = np.array([m.body(f"{p}{n}").id for n in info.body_names], dtype=int)
            self._body_robot[bodies] = k
            self._robots[r.name] = _Robot(
                k, r.name, p, r, r.robot_settings(), info, m.body(f"{p}{info.body_names[0]}").id,
                int(m.joint(f"{p}root").qposadr[0]), bodies,
                np.array([m.actuator(f"{p}{j}").id for j in info.joint_names], dtype=int))
        self._objects = tuple(b.name for b in self.info.boxes)
        self._obj = {}
        for name in self._objects:
            j = m.joint(f"{name}_free")
            self._obj[name] = (m.body(name).id, int(j.qposadr[0]), int(j.dofadr[0]),
                               int(m.body(f"{name}_handle").mocapid[0]))
        self._gripped: set[str] = set()        # objects a person's grip actor holds
        self._actor_forces = False             # xfrc_applied holds actors' forces
        self._ports: dict[str, RobotPort] = {}
        self._sample_time = 0.0
        self.reset()

    # -- time and stepping ----------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Current simulated time [s]."""
        return float(self.data.time)

    @property
    def sample_time(self) -> float:
        """Instant of the sensor values in data.sensordata [s]: the start of the last physics step
        (mj_step computes the sensors, then integrates), or now after reset / a teleport."""
        return self._sample_time

    @property
    def timestep(self) -> float:
        """Physics step [s]."""
        return float(self.model.opt.timestep)

    @property
    def control_dt(self) -> float:
        """Control period [s]: control_substeps physics steps."""
        return self.control_substeps * self.timestep

    def step(self, n: int = 1, actors: Sequence["Actor"] = ()) -> None:
        """n physics steps of everything (n an integer >= 0); before each the actors are updated
        (World.apply_actors). A list of actors is used live: done ones are removed from it.
        SimulationError when MuJoCo flagged the state as diverged during these steps (it then resets
        the state by itself, which must not pass unnoticed)."""
        m, d = self.model, self.data
        n = step_count(n)
        have_actors = bool(actors) or self._actor_forces      # the last actor gone: its forces cleared once
        t0 = float(d.time)
        for _ in range(n):
            if have_actors:
                self.apply_actors(actors, d.time)
            self._sample_time = float(d.time)
            mujoco.mj_step(m, d)
        if have_actors:
            self.apply_actors(actors, d.time)    # data then show the actors' acts at the new time
        counts = d.warning.number[_DIVERGENCE_INDEX].tolist()    # one numpy read (a list of structs costs ~2x)
        if counts != self._warning_counts:
            bad = [f"{_WARNING_NAMES[w]} (x{c - c0})" for w, c, c0 in zip(_DIVERGENCE_WARNINGS, counts, self._warning_counts)
                   if c != c0]
            self._warning_counts = counts
            raise SimulationError(f"the simulation diverged between t = {t0:.4f} s and {float(d.time):.4f} s: MuJoCo "
                                  f"warned {', '.join(bad)} and reset the state (e.g. a push or a force far too large, "
                                  "or an unstable actuator gain)")

    def apply_actors(self, actors: Sequence["Actor"], t: float | None = None) -> None:
        """Clear xfrc_applied and let each actor act at time t (default: now). A list loses its
        done actors (in place). No actor: nothing happens, unless actors' forces are still in
        xfrc_applied (an actor stopped between steps): they are cleared."""
        if not actors:
            if self._actor_forces:
                self.data.xfrc_applied[:] = 0
                self._actor_forces = False
            return
        t = self.time if t is None else float(t)
        self.data.xfrc_applied[:] = 0
        self._actor_forces = True
        any_done = False
        for a in actors:
            if not a.done:
                a.update(self, t)
            any_done = any_done or a.done
        if any_done and isinstance(actors, list):
            actors[:] = [a for a in actors if not a.done]

    def reset(self, postures: Mapping[str, Mapping[str, float]] | None = None) -> None:
        """Back to t = 0: each robot standing at its placement at `postures[name]` (joint -> angle
        [rad]; default its settings.initial_joints), lowest sole on the floor, targets equal to that
        posture; objects at their initial poses, handles released, no applied forces. Actors are
        the caller's (the world holds none): drop those of the previous run."""
        m, d = self.model, self.data
        postures = dict(postures or {})
        unknown = sorted(set(postures) - set(self._robots))
        if unknown:
            raise ValueError(f"unknown robot(s) {unknown} in postures; robots: {', '.join(self._robots)}")
        mujoco.mj_resetData(m, d)
        q = m.qpos0.copy()
        for r in self._robots.values():
            q = standing_qpos(m, r.settings, postures.get(r.name), prefix=r.prefix, qpos=q, data=self._scratch)
        d.qpos[:] = q
        all_act = np.arange(m.nu)
        d.ctrl[:] = d.qpos[m.jnt_qposadr[m.actuator_trnid[all_act, 0]]]
        for name in self._objects:
            bid, qa, va, mocap = self._obj[name]
            d.mocap_pos[mocap] = d.qpos[qa:qa + 3]
            d.mocap_quat[mocap] = d.qpos[qa + 3:qa + 7]
        self._gripped.clear()
        self._actor_forces = False
        mujoco.mj_forward(m, d)
        self._sample_time = float(d.time)
        self._warning_counts = [int(d.warning[w].number) for w in _DIVERGENCE_WARNINGS]

    # -- robots -----------------------------------------------------------------------------

    @property
    def robot_names(self) -> tuple[str, ...]:
        """The robots' names, in WorldSettings.robots order."""
        return tuple(self._robots)

    def robot(self, name: str) -> RobotPort:
        """The port of robot `name` (all its joints; one per robot, made on first use)."""
        port = self._ports.get(name)
        if port is None:
            port = self._ports[name] = RobotPort(self, name)
        return port

    def _robot(self, name: str) -> _Robot:
        try:
            return self._robots[name]
        except KeyError:
            raise ValueError(f"unknown robot {name!r}; robots: {', '.join(self._robots)}") from None

    def prefix(self, robot: str) -> str:
        """The prefix of the robot's model names ("" for its own names); ValueError for an unknown robot."""
        return self._robot(robot).prefix

    def placement(self, robot: str) -> RobotPlacement:
        """The robot's RobotPlacement; ValueError for an unknown robot."""
        return self._robot(robot).placement

    def robot_info(self, robot: str) -> IcubModelInfo:
        """The robot's model info (names without prefix)."""
        return self._robot(robot).info

    def target_object(self, robot: str) -> str | None:
        """The box the robot's port reports as the object (None when the world has no box)."""
        self._robot(robot)
        return self.info.targets[robot]

    def robot_body_ids(self, robot: str) -> np.ndarray:
        """MuJoCo body ids of the robot's bodies (IcubModelInfo.body_names order), a copy."""
        return self._robot(robot).body_ids.copy()

    def body_id(self, name: str, robot: str | None = None) -> int:
        """Id of body `name` (with `robot`: that robot's link `name`)."""
        full = name if robot is None else self._robot(robot).prefix + name
        try:
            return int(self.model.body(full).id)
        except KeyError:
            raise ValueError(f"unknown body {full!r}" + ("" if robot is None else f" (robot {robot!r})")) from None

    # -- ground truth -----------------------------------------------------------------------

    def base_pose(self, robot: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,)) of the robot's root_link in the world."""
        b = self._robot(robot).qpos_adr
        return self.data.qpos[b:b + 3].copy(), self.data.qpos[b + 3:b + 7].copy()

    def base_tilt(self, robot: str) -> float:
        """Angle between root_link's z axis and the world's z axis [rad] (0 upright)."""
        zz = float(self.data.xmat[self._robot(robot).root][8])
        return math.acos(max(-1.0, min(1.0, zz)))

    def facing(self, robot: str) -> np.ndarray:
        """World direction (3,) of the robot's forward axis: minus root_link's x axis."""
        return -self.data.xmat[self._robot(robot).root].reshape(3, 3)[:, 0].copy()

    def robot_com(self, robot: str) -> np.ndarray:
        """Centre of mass of that robot's bodies only, in the world [m] (3,)."""
        return self.data.subtree_com[self._robot(robot).root].copy()

    def robot_mass(self, robot: str) -> float:
        """Total mass of the robot's bodies [kg]."""
        return float(self.model.body_subtreemass[self._robot(robot).root])

    def site_pose(self, name: str, robot: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation matrix 3x3) of a site (URDF frames such as l_sole, l_hand_dh_frame)."""
        full = name if robot is None else self._robot(robot).prefix + name
        try:
            s = self.model.site(full).id
        except KeyError:
            raise ValueError(f"unknown site {full!r}") from None
        return self.data.site_xpos[s].copy(), self.data.site_xmat[s].reshape(3, 3).copy()

    def contacts(self, robot: str, other: str | None = None) -> list[tuple[str, str]]:
        """Body pairs (robot's body, other body) in contact now, sorted and unique.

        other: None -> any body outside the robot (floor, tables, objects, other robots); a robot
        name -> that robot's bodies (the robot itself: its self-contacts, each pair sorted); a body
        name -> that body only.
        """
        r = self._robot(robot).index
        m, d = self.model, self.data
        if d.ncon == 0:
            return []
        b = m.geom_bodyid[np.stack([d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]], axis=1)]  # (ncon, 2)
        rb = self._body_robot[b]
        mine = rb == r
        pair_sorted, ob = False, None
        if other is None:
            hit = mine[:, 0] ^ mine[:, 1]
        elif other in self._robots:
            k = self._robots[other].index
            theirs = rb == k
            hit = (mine[:, 0] & theirs[:, 1]) | (theirs[:, 0] & mine[:, 1])
            pair_sorted = k == r
        else:
            ob = self.body_id(other)
            hit = (mine[:, 0] & (b[:, 1] == ob)) | (mine[:, 1] & (b[:, 0] == ob))
        hit &= b[:, 0] != b[:, 1]
        out = set()
        for b1, b2 in b[hit]:
            n1, n2 = m.body(int(b1)).name, m.body(int(b2)).name
            if pair_sorted:
                out.add(tuple(sorted((n1, n2))))
            elif (b1 != ob) if ob is not None else self._body_robot[b1] == r:
                out.add((n1, n2))
            else:
                out.add((n2, n1))
        return sorted(out)

    def self_contacts(self, robot: str) -> list[tuple[str, str]]:
        """Pairs of the robot's own bodies in contact now (sorted, unique)."""
        return self.contacts(robot, robot)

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

    # -- objects and forces -------------------------------------------------------------------

    @property
    def object_names(self) -> tuple[str, ...]:
        """The boxes' names (WorldInfo.boxes order)."""
        return self._objects

    def _object(self, name: str):
        try:
            return self._obj[name]
        except KeyError:
            raise ValueError(f"unknown object {name!r}; objects: {', '.join(self._objects) or 'none'}") from None

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) [m], quaternion (4,)) of object `name`."""
        qa = self._object(name)[1]
        return self.data.qpos[qa:qa + 3].copy(), self.data.qpos[qa + 3:qa + 7].copy()

    def object_tilt(self, name: str) -> float:
        """Angle between the object's z axis and the world's z axis [rad] (0 as it was built upright)."""
        w, x, y, z = (float(v) for v in self.object_pose(name)[1])
        return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))

    def set_object_pose(self, name: str, pos: Sequence[float], quat: Sequence[float] | None = None) -> None:
        """Teleport object `name` (velocity zeroed), e.g. to place a box before a run."""
        bid, qa, va, mocap = self._object(name)
        p = np.asarray(pos, float).reshape(3)
        q = self.data.qpos[qa + 3:qa + 7].copy() if quat is None else np.asarray(quat, float).reshape(4)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))) or not np.linalg.norm(q) > 0:
            raise ValueError(f"object {name!r}: pose must be finite (and the quaternion non-zero)")
        self.data.qpos[qa:qa + 3] = p
        self.data.qpos[qa + 3:qa + 7] = q / np.linalg.norm(q)
        self.data.qvel[va:va + 6] = 0
        mujoco.mj_forward(self.model, self.data)
        self._sample_time = float(self.data.time)

    def grab_object(self, name: str) -> None:
        """A person's grip actor takes object `name` (marked held by a person, handle marker at its
        pose). The grip itself is the actor's force: this adds none."""
        bid, qa, va, mocap = self._object(name)
        self.data.mocap_pos[mocap] = self.data.qpos[qa:qa + 3]
        self.data.mocap_quat[mocap] = self.data.qpos[qa + 3:qa + 7]
        self._gripped.add(name)

    def move_handle(self, name: str, pos: Sequence[float], quat: Sequence[float] | None = None) -> None:
        """Pose of object `name`'s handle marker (where the person's hand pulls it; quat None: unchanged)."""
        mocap = self._object(name)[3]
        self.data.mocap_pos[mocap] = pos
        if quat is not None:
            self.data.mocap_quat[mocap] = quat

    def release_object(self, name: str) -> None:
        """The person lets go of object `name` (no longer marked held; the grip actor's force ends with it)."""
        self._object(name)
        self._gripped.discard(name)

    def object_held(self, name: str) -> bool:
        """Whether a person's grip actor holds object `name` (grab_object until release_object)."""
        self._object(name)
        return name in self._gripped

    def object_attached(self, name: str) -> bool:
        """Whether anything but contacts acts on object `name` now: a person's grip, a force or torque
        in xfrc_applied (any actor's), or an active equality constraint on its body. False: what
        holds it up is contacts only (the robot's hands, a table)."""
        bid = self._object(name)[0]
        m, d = self.model, self.data
        if name in self._gripped or np.any(d.xfrc_applied[bid]):
            return True
        for i in np.flatnonzero(d.eq_active):
            if int(m.eq_type[i]) not in _BODY_EQUALITIES:
                continue                                  # joint / tendon / flex equalities bind no body
            ids = (int(m.eq_obj1id[i]), int(m.eq_obj2id[i]))
            if int(m.eq_objtype[i]) == int(mujoco.mjtObj.mjOBJ_SITE):
                ids = tuple(int(m.site_bodyid[k]) if k >= 0 else 0 for k in ids)
            if bid in ids:
                return True
        return False

    def add_body_force(self, body: int | str, force: Sequence[float], torque: Sequence[float] | None = None,
                       point: Sequence[float] | None = None) -> None:
        """Add a world-frame force [N] (and torque [N.m]) to xfrc_applied of `body` (id or name),
        acting at its CoM or at the world `point` [m] (which adds the moment about the CoM)."""
        bid = body if isinstance(body, (int, np.integer)) else self.body_id(body)
        f = np.asarray(force, float)
        x = self.data.xfrc_applied[bid]
        x[:3] += f
        if torque is not None:
            x[3:] += torque
        if point is not None:
            x[3:] += np.cross(np.asarray(point, float) - self.data.xipos[bid], f)

    def body_velocity(self, body: int | str) -> tuple[np.ndarray, np.ndarray]:
        """World linear velocity (3,) [m/s] of the origin of `body` (id or name) and its angular velocity
        (3,) [rad/s]."""
        bid = body if isinstance(body, (int, np.integer)) else self.body_id(body)
        v6 = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, bid, v6, 0)   # (ang, lin) at the CoM
        return v6[3:] + np.cross(v6[:3], self.data.xpos[bid] - self.data.xipos[bid]), v6[:3].copy()

    def body_point_state(self, body: int | str, point: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and velocity (3,) [m/s] of a point fixed to `body` (id or name),
        given in the body frame (default: its origin)."""
        bid = body if isinstance(body, (int, np.integer)) else self.body_id(body)
        d = self.data
        off = np.zeros(3) if point is None else np.asarray(point, float)
        p = d.xpos[bid] + d.xmat[bid].reshape(3, 3) @ off
        v6 = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_BODY, bid, v6, 0)   # (ang, lin) at the CoM
        return p, v6[3:] + np.cross(v6[:3], p - d.xipos[bid])
