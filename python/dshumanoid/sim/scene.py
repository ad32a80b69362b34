"""The simulated scene: floor, a table in front of the iCub, graspable boxes, "person" handles.

World frame: z up, floor at z = 0, the robot at the origin facing +x (see icub_mujoco). The table
stands in front of the robot (+x); boxes are free bodies on it.

Friction. Box and hand geoms have sliding friction 1.0 (MuJoCo takes the larger of the two
geoms' coefficients) and torsional friction 0.02 m (condim 4, so a box squeezed between two palms
does not spin about the line through the contacts). Two palms squeezing with 15 N each hold up to
2 * mu * 15 N = 30 N, three times the weight of the heaviest default box (1 kg); tested with two
pads in `tests/python/sim/test_scene.py`.

Scripted object motion ("a person moves the box"): every box has a mocap body `<box>_handle` and a
weld constraint `<box>_carry` between them, inactive by default. The backend's `set_object_path`
activates the weld and moves the handle along a path (a kinematic path followed through a stiff
spring-damper, so the robot's hands still act on the box); `release_object` deactivates it. Pushes
(a force on any body for a duration) go through `xfrc_applied` (MujocoBackend.push).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from . import _gl

_gl.configure_gl()
import mujoco  # noqa: E402

from .icub_mujoco import (  # noqa: E402
    COLLISION_AFFINITY, COLLISION_GROUPS, IcubModelInfo, IcubSimSettings, add_icub, unknown_fields,
)

_ENV = dict(contype=COLLISION_GROUPS["ENV"], conaffinity=COLLISION_AFFINITY["ENV"])


@dataclass(frozen=True)
class BoxSpec:
    """A graspable box with a free joint. size: full edge lengths (x, y, z) [m]; mass [kg]."""

    name: str
    size: tuple[float, float, float]
    mass: float
    pos: tuple[float, float, float]                # initial centre in the world [m]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)   # (w, x, y, z)
    friction: float = 1.0
    torsional_friction: float = 0.02
    rgba: tuple[float, float, float, float] = (0.85, 0.45, 0.1, 1.0)

    def validated(self) -> "BoxSpec":
        if not self.name:
            raise ValueError("BoxSpec.name is empty")
        if len(self.size) != 3 or not all(math.isfinite(v) and v > 0 for v in self.size):
            raise ValueError(f"box {self.name!r}: size must be 3 positive numbers, got {self.size!r}")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"box {self.name!r}: mass must be > 0, got {self.mass!r}")
        if len(self.pos) != 3 or not all(math.isfinite(v) for v in self.pos):
            raise ValueError(f"box {self.name!r}: pos must be 3 finite numbers, got {self.pos!r}")
        q = np.asarray(self.quat, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1) > 1e-6:
            raise ValueError(f"box {self.name!r}: quat must be a unit (w, x, y, z), got {self.quat!r}")
        return self


@dataclass(frozen=True)
class TableSpec:
    """A static table: top centre (x, y) [m], top size (x, y) [m], height of the top surface [m]."""

    center_xy: tuple[float, float] = (0.45, 0.0)
    top_size: tuple[float, float] = (0.40, 0.80)
    height: float = 0.45
    thickness: float = 0.03
    friction: float = 0.8
    rgba: tuple[float, float, float, float] = (0.55, 0.38, 0.25, 1.0)

    @property
    def front_edge_x(self) -> float:
        return self.center_xy[0] - self.top_size[0] / 2


def _default_boxes(table: TableSpec) -> tuple[BoxSpec, ...]:
    top = table.height
    return (
        BoxSpec("box", (0.12, 0.20, 0.12), 0.5, (0.36, 0.0, top + 0.06), rgba=(0.85, 0.45, 0.1, 1.0)),
        BoxSpec("box_small", (0.08, 0.14, 0.08), 0.2, (0.56, -0.26, top + 0.04), rgba=(0.2, 0.5, 0.85, 1.0)),
        BoxSpec("box_large", (0.15, 0.25, 0.15), 1.0, (0.56, 0.24, top + 0.075), rgba=(0.3, 0.7, 0.3, 1.0)),
    )


@dataclass(frozen=True)
class SceneSettings:
    """The whole scene. `boxes=None` -> three default boxes (0.2, 0.5, 1.0 kg) on the table.

    `target_object`: the box reported as `object_pos`/`object_quat` by the backend (default: the
    first box). `table=None` -> no table.
    """

    robot: IcubSimSettings = field(default_factory=IcubSimSettings)
    table: TableSpec | None = field(default_factory=TableSpec)
    boxes: tuple[BoxSpec, ...] | None = None
    target_object: str | None = None
    floor_friction: float = 1.0
    carry_solref: tuple[float, float] = (0.01, 1.0)   # weld of the "person" handle: time constant [s], damping ratio
    offscreen_size: tuple[int, int] = (1280, 720)     # largest offscreen frame (width, height) [px]

    def resolved_boxes(self) -> tuple[BoxSpec, ...]:
        if self.boxes is not None:
            return tuple(self.boxes)
        return _default_boxes(self.table or TableSpec())

    def validated(self) -> "SceneSettings":
        self.robot.validated()
        boxes = self.resolved_boxes()
        names = [b.validated().name for b in boxes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"repeated box name(s): {', '.join(dup)}")
        if self.target_object is not None and self.target_object not in names:
            raise ValueError(f"target_object {self.target_object!r} is not a box; boxes: {', '.join(names) or 'none'}")
        return self

    @classmethod
    def from_dict(cls, values: Mapping[str, object]) -> "SceneSettings":
        """From a mapping (parsed YAML): robot/table as mappings, boxes as a list of mappings."""
        unknown, _ = unknown_fields(cls, values)
        if unknown:
            raise ValueError(f"unknown SceneSettings field(s): {', '.join(unknown)}")
        v = dict(values)
        if isinstance(v.get("robot"), Mapping):
            v["robot"] = IcubSimSettings.from_dict(v["robot"])
        if isinstance(v.get("table"), Mapping):
            v["table"] = TableSpec(**v["table"])
        if v.get("boxes") is not None:
            v["boxes"] = tuple(b if isinstance(b, BoxSpec) else BoxSpec(**b) for b in v["boxes"])
        return cls(**v).validated()


@dataclass
class SceneInfo:
    robot: IcubModelInfo
    boxes: tuple[BoxSpec, ...]
    target_object: str | None
    table: TableSpec | None


def _lookat_xyaxes(pos: Sequence[float], target: Sequence[float]) -> list[float]:
    f = np.asarray(target, float) - np.asarray(pos, float)
    f /= np.linalg.norm(f)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    return [*x, *y]


#: Named cameras of the scene: name -> (position, point looked at).
CAMERAS = {
    "front": ((1.25, -1.45, 1.15), (0.28, 0.0, 0.5)),
    "side": ((0.3, -2.2, 0.8), (0.3, 0.0, 0.5)),
    "top": ((0.9, 0.0, 2.2), (0.35, 0.0, 0.4)),
}


def build_scene_spec(settings: SceneSettings | None = None) -> tuple[mujoco.MjSpec, SceneInfo]:
    """The scene as a MjSpec: robot first (its bodies are the hub of the contact graph), then world."""
    s = (settings or SceneSettings()).validated()
    spec = mujoco.MjSpec()
    spec.modelname = "icub_scene"
    robot = add_icub(spec, s.robot)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth = int(s.offscreen_size[0])
    spec.visual.global_.offheight = int(s.offscreen_size[1])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.quality.shadowsize = 2048
    spec.visual.quality.offsamples = 2          # anti-aliasing; software GL pays per sample

    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=512, height=512,
                           rgb1=[0.32, 0.36, 0.40], rgb2=[0.26, 0.29, 0.33])
    mat = spec.add_material(name="floor", texrepeat=[8, 8], texuniform=True, reflectance=0.0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=256, height=256,
                     rgb1=[0.55, 0.65, 0.8], rgb2=[0.1, 0.1, 0.15])

    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="floor",
                   friction=[s.floor_friction, 0.005, 0.0001], **_ENV)
    world.add_light(name="sun", pos=[1.0, -1.0, 3.0], dir=[-0.3, 0.3, -1.0], diffuse=[0.6, 0.6, 0.6],
                    castshadow=True, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    for name, (pos, target) in CAMERAS.items():
        world.add_camera(name=name, pos=list(pos), xyaxes=_lookat_xyaxes(pos, target))

    if s.table is not None:
        t = s.table
        cx, cy = t.center_xy
        sx, sy = t.top_size[0] / 2, t.top_size[1] / 2
        body = world.add_body(name="table", pos=[cx, cy, 0.0])
        body.add_geom(name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[sx, sy, t.thickness / 2], pos=[0, 0, t.height - t.thickness / 2],
                      friction=[t.friction, 0.005, 0.0001], rgba=list(t.rgba), **_ENV)
        leg = 0.02
        for i, (dx, dy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            body.add_geom(name=f"table_leg{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                          size=[leg, leg, (t.height - t.thickness) / 2],
                          pos=[dx * (sx - leg), dy * (sy - leg), (t.height - t.thickness) / 2],
                          rgba=list(t.rgba), **_ENV)

    boxes = s.resolved_boxes()
    for b in boxes:
        body = world.add_body(name=b.name, pos=list(b.pos), quat=list(b.quat))
        body.add_freejoint(name=f"{b.name}_free")
        half = np.asarray(b.size) / 2
        body.add_geom(name=f"{b.name}_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
                      friction=[b.friction, b.torsional_friction, 0.0001], condim=4, rgba=list(b.rgba), **_ENV)
        # Inertia from the box geometry and its mass (inertiafromgeom is off for the robot).
        body.mass = b.mass
        body.ipos = [0.0, 0.0, 0.0]      # must be set explicitly (MjSpec's default NaN means "unset")
        body.iquat = [1.0, 0.0, 0.0, 0.0]
        body.inertia = [b.mass / 12 * (b.size[1] ** 2 + b.size[2] ** 2),
                        b.mass / 12 * (b.size[0] ** 2 + b.size[2] ** 2),
                        b.mass / 12 * (b.size[0] ** 2 + b.size[1] ** 2)]
        body.explicitinertial = True
        for suffix, stype in (("pos", mujoco.mjtSensor.mjSENS_FRAMEPOS), ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
                              ("linvel", mujoco.mjtSensor.mjSENS_FRAMELINVEL)):
            spec.add_sensor(name=f"{b.name}_{suffix}", type=stype, objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=b.name)
        handle = world.add_body(name=f"{b.name}_handle", pos=list(b.pos), quat=list(b.quat), mocap=True)
        handle.add_site(name=f"{b.name}_handle_site", size=[0.01, 0.01, 0.01], group=4)
        eq = spec.add_equality(name=f"{b.name}_carry", type=mujoco.mjtEq.mjEQ_WELD,
                               objtype=mujoco.mjtObj.mjOBJ_BODY, name1=b.name, name2=f"{b.name}_handle")
        eq.active = False
        eq.solref = list(s.carry_solref)
        # anchor (3), relative pose (pos 3, quat 4), torque scale: the box at the handle's pose.
        eq.data = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], dtype=float)[: len(eq.data)]
    target = s.target_object if s.target_object is not None else (boxes[0].name if boxes else None)
    return spec, SceneInfo(robot, boxes, target, s.table)


def build_scene(settings: SceneSettings | None = None) -> tuple[mujoco.MjModel, SceneInfo]:
    """Compile the scene; errors from MuJoCo's compiler are raised as ValueError."""
    spec, info = build_scene_spec(settings)
    try:
        model = spec.compile()
    except Exception as e:  # mujoco raises ValueError or RuntimeError depending on the version
        raise ValueError(f"MuJoCo could not compile the iCub scene: {e}") from e
    return model, info
