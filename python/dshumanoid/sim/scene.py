"""The one-robot scene: floor, a table in front of the iCub, graspable boxes, "person" handles.

World frame: z up, floor at z = 0, the robot at the origin facing +x (see icub_mujoco). The table
stands in front of the robot (+x); boxes are free bodies on it. The scene is built as a
`dshumanoid.sim.world.World` holding one robot under no name prefix (`WorldSettings.from_scene`):
one scene builder for one robot and for several. This module holds the pieces a world is made of
(BoxSpec, TableSpec, the cameras) and the one-robot SceneSettings that MujocoBackend takes.

Friction. Box and hand geoms have sliding friction 1.0 and torsional friction 0.02 m (condim 4,
so a box squeezed between two palms does not spin about the line through the contacts). Box geoms
have contact priority 1, so a box's own coefficients (BoxSpec.friction) govern its contacts with
the hands, the table and the floor (MuJoCo would otherwise take the larger of the two geoms'). Two palms squeezing with 15 N each hold up to
2 * mu * 15 N = 30 N, three times the weight of the heaviest default box (1 kg); tested with two
pads in `tests/python/sim/test_sim_scene.py`.

Scripted object motion ("a person moves the box"): a person (actors.MoveObject, actors.FollowPath;
MujocoBackend.move_object / set_object_path) grips the box through a force-limited spring-damper
(actors.Grip: a force and a torque in `xfrc_applied` towards a path's pose, carrying the box's
weight) and lets go by ending the force; nothing welds or constrains a box, so the robot's hands
and the table act on it as on any free body. Every box has a mocap body `<box>_handle` with no
geom: a marker of where the person's hand pulls it. Pushes (a force on any body for a duration,
actors.Push) go through `xfrc_applied` too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from . import _gl

_gl.configure_gl()
import mujoco  # noqa: E402

from .icub_mujoco import IcubModelInfo, IcubSimSettings, unknown_fields  # noqa: E402


@dataclass(frozen=True)
class BoxSpec:
    """A graspable box with a free joint.

    Fields: name (its MuJoCo body and geom), size (full edge lengths x, y, z [m]), mass [kg], pos
    (initial centre in the world [m]), quat (initial orientation, w, x, y, z), friction (sliding
    coefficient), torsional_friction [m], rgba (colour, 0-1), contact_time_constant (the time constant of
    its contacts' spring-damper, MuJoCo's solref [s]; None: MuJoCo's 0.02 s, soft enough that a box squeezed
    between two hands creeps through them under a walk's jolts: 5 cm in 8 s measured at 0.02 s, 0.8 cm at
    0.005 s; at least two physics time steps).
    """

    name: str
    size: tuple[float, float, float]
    mass: float
    pos: tuple[float, float, float]                # initial centre in the world [m]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)   # (w, x, y, z)
    friction: float = 1.0
    torsional_friction: float = 0.02
    rgba: tuple[float, float, float, float] = (0.85, 0.45, 0.1, 1.0)
    contact_time_constant: float | None = None     # [s]

    def validated(self) -> "BoxSpec":
        """This spec, after checking it: ValueError naming the box and the field otherwise."""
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
        tc = self.contact_time_constant
        if tc is not None and not (isinstance(tc, (int, float)) and math.isfinite(tc) and tc > 0):
            raise ValueError(f"box {self.name!r}: contact_time_constant must be None or > 0 [s], got {tc!r}")
        return self


@dataclass(frozen=True)
class TableSpec:
    """A static table: top centre (x, y) [m], top size (x, y) [m], height of the top surface [m].

    `yaw` turns the table about the vertical through its centre [rad] (top_size is along its own
    axes); `name` names its body and geoms (`<name>_top`, `<name>_leg<i>`), unique in a world.
    Fields: center_xy [m], top_size [m], height [m], thickness (of the top) [m], friction (sliding
    coefficient of the top), rgba (colour, 0-1), yaw [rad], name.
    """

    center_xy: tuple[float, float] = (0.45, 0.0)
    top_size: tuple[float, float] = (0.40, 0.80)
    height: float = 0.45
    thickness: float = 0.03
    friction: float = 0.8
    rgba: tuple[float, float, float, float] = (0.55, 0.38, 0.25, 1.0)
    yaw: float = 0.0
    name: str = "table"

    @property
    def front_edge_x(self) -> float:
        """x of the edge facing -x [m] (of an unturned table)."""
        return self.center_xy[0] - self.top_size[0] / 2

    def validated(self) -> "TableSpec":
        """This spec, after checking it: ValueError naming the table and the field otherwise."""
        if not self.name:
            raise ValueError("TableSpec.name is empty")
        if len(self.center_xy) != 2 or not all(math.isfinite(v) for v in self.center_xy):
            raise ValueError(f"table {self.name!r}: center_xy must be 2 finite numbers, got {self.center_xy!r}")
        if len(self.top_size) != 2 or not all(math.isfinite(v) and v > 0 for v in self.top_size):
            raise ValueError(f"table {self.name!r}: top_size must be 2 positive numbers, got {self.top_size!r}")
        for f in ("height", "thickness"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"table {self.name!r}: {f} must be > 0, got {v!r}")
        if self.thickness >= self.height:
            raise ValueError(f"table {self.name!r}: thickness {self.thickness} must be below the height {self.height}")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"table {self.name!r}: friction must be >= 0, got {self.friction!r}")
        if not math.isfinite(self.yaw):
            raise ValueError(f"table {self.name!r}: yaw must be finite, got {self.yaw!r}")
        return self


def default_boxes(table: TableSpec) -> tuple[BoxSpec, ...]:
    """The three default boxes (0.2, 0.5, 1.0 kg) on `table` (placed for a table in front of a
    robot at the origin facing +x)."""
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
    Fields: robot (the iCub's IcubSimSettings), table, boxes, target_object, floor_friction (sliding
    coefficient), offscreen_size (largest offscreen frame, width and height [px]).
    """

    robot: IcubSimSettings = field(default_factory=IcubSimSettings)
    table: TableSpec | None = field(default_factory=TableSpec)
    boxes: tuple[BoxSpec, ...] | None = None
    target_object: str | None = None
    floor_friction: float = 1.0
    offscreen_size: tuple[int, int] = (1280, 720)     # largest offscreen frame (width, height) [px]

    def resolved_boxes(self) -> tuple[BoxSpec, ...]:
        """The boxes of the scene: `boxes`, or the three default ones on the table when it is None."""
        if self.boxes is not None:
            return tuple(self.boxes)
        return default_boxes(self.table or TableSpec())

    def validated(self) -> "SceneSettings":
        """These settings, after checking the robot, table and boxes (unique names, a target that is a box)."""
        self.robot.validated()
        if self.table is not None:
            self.table.validated()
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
    """What build_scene made. Fields: robot (the robot's model info), boxes, target_object (the body
    name of the box the scenario targets, or None), table (or None)."""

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
    # from the robot's right and a little ahead: the whole standing robot, legs clear of the table
    "robot": ((0.5, -1.6, 0.8), (0.2, 0.0, 0.5)),
    "side": ((0.3, -2.2, 0.8), (0.3, 0.0, 0.5)),
    "top": ((0.9, 0.0, 2.2), (0.35, 0.0, 0.4)),
}


def build_scene_spec(settings: SceneSettings | None = None) -> tuple[mujoco.MjSpec, SceneInfo]:
    """The scene as a MjSpec: a world (dshumanoid.sim.world) holding one robot under no prefix."""
    from .world import WorldSettings, build_world_spec

    s = (settings or SceneSettings()).validated()
    spec, info = build_world_spec(WorldSettings.from_scene(s))
    (name,) = info.robots
    spec.modelname = "icub_scene"
    return spec, SceneInfo(info.robots[name], info.boxes, info.targets[name], s.table)


def build_scene(settings: SceneSettings | None = None) -> tuple[mujoco.MjModel, SceneInfo]:
    """Compile the scene; errors from MuJoCo's compiler are raised as ValueError."""
    spec, info = build_scene_spec(settings)
    try:
        model = spec.compile()
    except Exception as e:  # mujoco raises ValueError or RuntimeError depending on the version
        raise ValueError(f"MuJoCo could not compile the iCub scene: {e}") from e
    return model, info
