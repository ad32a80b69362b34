"""MuJoCo model of the iCub built from the same icub-models URDF that the controller uses.

The URDF is read by urdfdom through the bindings (`_core.model.read_urdf_tree`: the parser of the
controller's RobotModel, every link kept) and turned into a `mujoco.MjSpec` directly, rather than
through MuJoCo's URDF importer, to control what the importer gets wrong for this robot (see
../shared/reference/reference-facts.md, "MuJoCo and the iCub URDF"):

- `package://iCub/meshes/...` is resolved against icub-models' share folder (the importer cannot);
- root_link gets a free joint (the importer welds it to the world);
- links on fixed joints: massless ones (sole, F/T, DH, IMU frames) become *sites* on the moving
  body they belong to, at their URDF placement (the importer's fusestatic merges them away);
  links with mass on fixed joints (l_hip_3, l_upper_arm, l_foot and right counterparts, the far
  sides of the iCub's F/T sensors) stay separate bodies without joints, so that MuJoCo's force and
  torque sensors, which measure the interaction between a body and its parent, can sit on them;
- position actuators (PD) are added on every revolute joint; sensors for encoders, a base IMU
  and six-axis F/T sensors are added;
- self-collision is filtered (rule below), the foot soles get flat boxes.

Frames. Bodies and sites carry the URDF's link names and frames. The root_link x axis points
*backwards*: the robot is placed with root_link yawed by pi so that it faces the world's +x axis
(`IcubSimSettings.base_yaw`). World z is up.

Actuation (PD position control). Each revolute joint has a MuJoCo `position` actuator
tau = kp (q_des - q) - kd dq with kp = 300 N.m/rad, kd = 10 N.m.s/rad (reference facts), integrated
implicitly in the velocity term (integrator implicitfast), torque clipped at the URDF effort
(hip pitch 55.5 N.m, other leg joints 37 N.m). The torso, arm and neck efforts in this Gazebo URDF
are 50000 (a placeholder): there `IcubSimSettings.placeholder_effort_limit` (37 N.m, the clipping
of the reference facts) is used. Joint damping 1.0 N.m.s/rad and position limits come from the
URDF; the target range of each actuator is the joint's range (targets outside are clamped).

Self-collision rule (contype/conaffinity bits, `COLLISION_GROUPS`):
- ENV (floor, table, objects) collides with every robot geom and with itself;
- L_FOOT / R_FOOT: a foot's sole box and its foot shell mesh (l_foot, l_ankle_2); collide with ENV
  and with the OTHER leg's L_/R_FOOT and L_/R_SHIN geoms, so a swing foot cannot pass through the
  stance leg (a foot never collides with its own leg: the meshes overlap at the ankle);
- L_SHIN / R_SHIN: shank and ankle (l_lower_leg, l_ankle_1); collide with ENV and the other foot
  (shank vs shank stays off: the knees' meshes are the walking controller's business);
- HAND: forearms, wrists and hands; collide with ENV, with TRUNK and with the other arm's HAND
  geoms (hand vs hand, hand vs torso/thigh/head: the pairs a bimanual reach can really hit);
- TRUNK: root_link, torso, chest, neck, head and thighs; collide with ENV and HAND;
- LIMB: everything else (hips, shoulders, upper arms, elbows); ENV only.
Adjacent bodies never collide (MuJoCo filters parent-child pairs, joint-less bodies count as their
parent) and bodies of the same arm are excluded explicitly (`<exclude>` pairs). At the standing
posture no robot-robot pair is in contact (tested).
Several robots in one world (`dshumanoid.sim.world`): robot k's geoms also carry the bit
`robot_collision_bit(k)` in contype and every other robot's bit in conaffinity, so any geom of one
robot collides with any geom of another (two iCubs cannot pass through each other) while each
robot's own rule above is unchanged.

Collision geometry: the URDF's collision meshes (STL, scale 1e-3), which MuJoCo collides as their
convex hulls, drawn as the visual too where the URDF's visual is the same mesh.

Foot soles: the URDF's 0.16 x 0.072 x 0.001 m boxes on l_foot/r_foot, kept at their footprint and
bottom face but thickened upwards to `sole_thickness` (1 cm) so contacts are well conditioned
(box-plane: four corner contacts per foot). The box bottom coincides with the bottom of the visual
sole pad and lies 10.5 mm below the URDF's l_sole/r_sole frames: standing flat, l_sole is at
z = 0.0105 m. The foot shell meshes (l_ankle_2/r_ankle_2) are in their foot's group and stay
4.7 mm above a flat floor.
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from . import _gl

_gl.configure_gl()
import mujoco  # noqa: E402  (MUJOCO_GL must be set before this import)
from ..models import DEFAULT_ICUB, ICUB_STANDING_JOINTS  # noqa: E402

DEFAULT_ROBOT = DEFAULT_ICUB

#: Standing posture of the reference facts, shared with the controller's model (dshumanoid.models).
STANDING_JOINTS: dict[str, float] = dict(ICUB_STANDING_JOINTS)

#: Collision bits (contype); see the module docstring for the rule.
COLLISION_GROUPS = {"ENV": 1, "HAND": 2, "TRUNK": 4, "LIMB": 8, "L_FOOT": 16, "R_FOOT": 32,
                    "L_SHIN": 64, "R_SHIN": 128}
_ALL_ROBOT = sum(v for k, v in COLLISION_GROUPS.items() if k != "ENV")
#: conaffinity of each group.
COLLISION_AFFINITY = {
    "ENV": COLLISION_GROUPS["ENV"] | _ALL_ROBOT,
    "HAND": COLLISION_GROUPS["HAND"] | COLLISION_GROUPS["TRUNK"],
    "TRUNK": 0,
    "LIMB": 0,
    "L_FOOT": COLLISION_GROUPS["R_FOOT"] | COLLISION_GROUPS["R_SHIN"],
    "R_FOOT": COLLISION_GROUPS["L_FOOT"] | COLLISION_GROUPS["L_SHIN"],
    "L_SHIN": 0,
    "R_SHIN": 0,
}
#: Robots one world can hold: one contype bit each above the groups' bits (contype is an int32).
MAX_ROBOTS = 16
_ROBOT_BIT0 = 8


def robot_collision_bit(index: int) -> int:
    """The contype bit of the index-th robot of a world (see the module docstring)."""
    if not 0 <= index < MAX_ROBOTS:
        raise ValueError(f"robot index {index} out of range: a world holds at most {MAX_ROBOTS} robots")
    return 1 << (_ROBOT_BIT0 + index)


_TRUNK_LINKS = {"root_link", "torso_1", "torso_2", "chest", "neck_1", "neck_2", "head",
                "l_upper_leg", "r_upper_leg"}
_FOOT_LINKS = {"l_ankle_2": "L_FOOT", "l_foot": "L_FOOT", "r_ankle_2": "R_FOOT", "r_foot": "R_FOOT"}
_SHIN_LINKS = {"l_lower_leg": "L_SHIN", "l_ankle_1": "L_SHIN", "r_lower_leg": "R_SHIN", "r_ankle_1": "R_SHIN"}
_HAND_LINKS = {"l_forearm", "l_wrist_1", "l_hand", "r_forearm", "r_wrist_1", "r_hand"}
_ARM_LINKS = {side: {f"{side}_{n}" for n in ("shoulder_1", "shoulder_2", "shoulder_3", "upper_arm",
                                              "elbow_1", "forearm", "wrist_1", "hand")}
              for side in ("l", "r")}

#: F/T sensors: name -> body whose origin holds the sensor site (`<name>_ft_site`). The wrench is
#: the one across the (fixed or revolute) joint between that body and its parent.
FT_SENSORS = {
    "l_wrist": "l_hand", "r_wrist": "r_hand",          # wrist (simulated: between l_wrist_1 and l_hand)
    "l_ankle": "l_foot", "r_ankle": "r_foot",          # URDF l_foot_ft_sensor (ankle F/T)
    "l_arm": "l_upper_arm", "r_arm": "r_upper_arm",    # URDF l_arm_ft_sensor (upper arm F/T)
    "l_leg": "l_hip_3", "r_leg": "r_hip_3",            # URDF l_leg_ft_sensor (hip F/T)
}

IMU_SITE = "imu"          # at root_link's origin, axes of root_link
SOLE_GEOMS = {"l": "l_sole_collision", "r": "r_sole_collision"}
_SKIPPED_FRAME_MARKERS = ("_skin_", "gyro")


def unknown_fields(cls, values: Mapping[str, object]) -> tuple[list[str], set[str]]:
    """(sorted keys of values that are not fields of the dataclass cls, the field names)."""
    known = {f.name for f in dataclasses.fields(cls)}
    return sorted(set(values) - known), known


@dataclass(frozen=True)
class IcubSimSettings:
    """Parameters of the simulated iCub (SI units). Defaults: reference facts and URDF.

    Fields: robot (icub-models robot name), urdf (explicit URDF path overriding `robot`, or None),
    timestep (physics step [s]), kp [N.m/rad] and kd [N.m.s/rad] (joint PD gains),
    placeholder_effort_limit (torque limit [N.m] used where the URDF effort is above
    placeholder_effort_threshold [N.m]), joint_damping ([N.m.s/rad]; None: the URDF's), armature
    (rotor inertia added to each joint [kg.m^2]), sole_thickness [m], sole_friction and hand_friction
    (sliding), hand_condim (4: with torsional friction), torsional_friction [m], base_yaw (root_link
    yaw in the world [rad]; pi: facing +x), base_xy (root_link on the floor [m]), initial_joints
    ({joint: position [rad]}), solver_iterations, visual_meshes (add the URDF's visual meshes), impratio
    (MuJoCo's frictional-to-normal impedance ratio) and elliptic_cones (`walking()`: the walking values).
    """

    robot: str = DEFAULT_ROBOT            # icub-models robot name
    urdf: str | None = None               # explicit URDF path (overrides `robot`)
    timestep: float = 0.001               # physics step [s] (1 kHz, reference facts)
    kp: float = 300.0                     # PD stiffness [N.m/rad]
    kd: float = 10.0                      # PD damping [N.m.s/rad]
    placeholder_effort_limit: float = 37.0  # torque limit where the URDF effort is a placeholder [N.m]
    placeholder_effort_threshold: float = 1000.0  # URDF efforts above this are placeholders [N.m]
    joint_damping: float | None = None    # None: URDF <dynamics damping> (1.0) [N.m.s/rad]
    armature: float = 0.0                 # reflected rotor inertia added to each joint [kg.m^2]
    sole_thickness: float = 0.01          # thickness of the sole boxes [m] (URDF 0.001)
    sole_friction: float = 1.0            # sliding friction of the soles
    hand_friction: float = 1.0            # sliding friction of forearm/hand geoms
    hand_condim: int = 4                  # 4: with torsional friction (squeezed boxes do not spin)
    torsional_friction: float = 0.02      # torsional friction coefficient [m]
    base_yaw: float = math.pi             # root_link yaw in the world: pi -> the robot faces +x
    base_xy: tuple[float, float] = (0.0, 0.0)  # root_link position on the floor [m]
    initial_joints: Mapping[str, float] = field(default_factory=lambda: dict(STANDING_JOINTS))
    solver_iterations: int = 50
    visual_meshes: bool = True            # add the URDF's visual meshes where they differ from collision
    impratio: float = 1.0                 # MuJoCo's frictional-to-normal impedance ratio (1: its default);
                                          # walking raises it against the soles' slip
    elliptic_cones: bool = False          # elliptic friction cones (MuJoCo's advice with impratio > 1)

    @classmethod
    def walking(cls, **overrides) -> "IcubSimSettings":
        """The settings walking needs on top of the defaults (reference facts, "MuJoCo pitfalls"): box
        soles (the default) with a higher impratio and elliptic cones against slip, and the position
        actuators' damping raised from 10 to 30 N.m.s/rad: at 10 the stepping excites the robot's lateral
        sway (it fell within 5 s stepping in place; 22 steps in 10 s at 30); implicitfast is the
        default already. `overrides`: any other field."""
        values = {"impratio": 10.0, "elliptic_cones": True, "kd": 30.0, **overrides}
        return cls(**values).validated()  # type: ignore[arg-type]

    def validated(self) -> "IcubSimSettings":
        """self after checking it: ValueError naming the field for a non-positive timestep, kp, sole_thickness
        or placeholder_effort_limit, a negative gain or friction, a hand_condim not in (1, 3, 4, 6) or a
        non-finite initial joint."""
        for name in ("timestep", "kp", "sole_thickness", "placeholder_effort_limit", "impratio"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"IcubSimSettings.{name} must be finite and > 0, got {v!r}")
        for name in ("kd", "armature", "sole_friction", "hand_friction", "torsional_friction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"IcubSimSettings.{name} must be finite and >= 0, got {v!r}")
        if self.hand_condim not in (1, 3, 4, 6):
            raise ValueError(f"IcubSimSettings.hand_condim must be 1, 3, 4 or 6, got {self.hand_condim!r}")
        for k, v in self.initial_joints.items():
            if not math.isfinite(float(v)):
                raise ValueError(f"IcubSimSettings.initial_joints[{k!r}] is not finite: {v!r}")
        return self

    @classmethod
    def from_dict(cls, values: Mapping[str, object]) -> "IcubSimSettings":
        """Settings from a mapping (e.g. parsed YAML); unknown keys raise ValueError naming them."""
        unknown, known = unknown_fields(cls, values)
        if unknown:
            raise ValueError(f"unknown IcubSimSettings field(s): {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(known))}")
        return cls(**values).validated()  # type: ignore[arg-type]


# ----------------------------------------------------------------------------------------------
# URDF reading


@dataclass
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    pos: np.ndarray           # parent_T_child translation (3,)
    rot: np.ndarray           # parent_R_child (3x3)
    axis: np.ndarray          # in the child frame (3,)
    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float


@dataclass
class UrdfGeometry:
    kind: str                 # "mesh" | "box" | "cylinder" | "sphere"
    pos: np.ndarray
    rot: np.ndarray
    size: np.ndarray          # box: full sizes; cylinder: (radius, length); sphere: (radius,)
    filename: str | None = None
    scale: np.ndarray | None = None
    rgba: np.ndarray | None = None


@dataclass
class UrdfLink:
    name: str
    mass: float
    com: np.ndarray
    inertia_rot: np.ndarray
    inertia: np.ndarray       # 3x3 about the CoM, in the inertial frame
    visuals: list[UrdfGeometry]
    collisions: list[UrdfGeometry]


@dataclass
class UrdfRobot:
    path: Path
    root: str
    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]
    children: dict[str, list[UrdfJoint]]   # link -> child joints, sorted by joint name (urdfdom order)

    def actuated_joint_order(self) -> list[str]:
        """Revolute/continuous/prismatic joints depth first from the root, siblings by joint name.

        This is the order of urdfdom's tree (child joints kept in a map sorted by name) and so of
        dshumanoid's RobotModel: l_hip_pitch ... l_ankle_roll, r_hip_pitch ... r_ankle_roll,
        torso_pitch, torso_roll, torso_yaw, l_shoulder_pitch ... l_wrist_yaw, neck_pitch,
        neck_roll, neck_yaw, r_shoulder_pitch ... r_wrist_yaw for the iCub.
        """
        out: list[str] = []

        def visit(link: str) -> None:
            for j in self.children.get(link, []):
                if j.type != "fixed":
                    out.append(j.name)
                visit(j.child)

        visit(self.root)
        return out


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (w, x, y, z)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def _geometry(g: Mapping) -> UrdfGeometry:
    T = np.asarray(g["link_T_geometry"])
    size = np.asarray(g["size"], float)
    size = {"box": size, "cylinder": size[:2], "sphere": size[:1], "mesh": np.zeros(0)}[g["type"]]
    rgba = None if g["rgba"] is None else np.asarray(g["rgba"], float)
    if g["type"] == "mesh":
        return UrdfGeometry("mesh", T[:3, 3].copy(), T[:3, :3].copy(), size, filename=g["filename"],
                            scale=np.asarray(g["scale"], float), rgba=rgba)
    return UrdfGeometry(g["type"], T[:3, 3].copy(), T[:3, :3].copy(), size, rgba=rgba)


def read_urdf(path: str | os.PathLike) -> UrdfRobot:
    """The kinematic tree, inertias and geometries of a URDF, every link kept (the F/T sensors sit
    across fixed joints), read by urdfdom through the bindings: the same parser and checks as the
    controller's RobotModel (errors name the file and element)."""
    from .._core.model import read_urdf_tree

    path = Path(path)
    try:
        tree = read_urdf_tree(str(path))
    except ValueError as e:
        raise ValueError(f"cannot read URDF {path}: {e}") from e
    links: dict[str, UrdfLink] = {}
    for el in tree["links"]:
        T = np.asarray(el["link_T_inertial"])
        links[el["name"]] = UrdfLink(el["name"], float(el["mass"]), T[:3, 3].copy(), T[:3, :3].copy(),
                                     np.asarray(el["inertia"], float), [_geometry(v) for v in el["visuals"]],
                                     [_geometry(c) for c in el["collisions"]])
    joints: dict[str, UrdfJoint] = {}
    children: dict[str, list[UrdfJoint]] = {}
    for el in tree["joints"]:
        if el["type"] not in ("fixed", "revolute", "continuous", "prismatic"):
            raise ValueError(f"{path}: joint {el['name']!r} has unsupported type {el['type']!r}")
        T = np.asarray(el["parent_T_joint"])
        lim = el["has_limits"]
        j = UrdfJoint(el["name"], el["type"], el["parent"], el["child"], T[:3, 3].copy(), T[:3, :3].copy(),
                      np.asarray(el["axis"], float),
                      float(el["lower"]) if lim else -math.inf, float(el["upper"]) if lim else math.inf,
                      float(el["effort"]) if lim else math.inf, float(el["velocity"]) if lim else math.inf,
                      float(el["damping"]))
        joints[j.name] = j
        children.setdefault(j.parent, []).append(j)  # depth first, siblings by name: urdfdom's order
    return UrdfRobot(path, tree["root"], links, joints, children)


def icub_urdf_path(settings: IcubSimSettings) -> Path:
    """The URDF the controller uses: settings.urdf, else icub-models' model file for settings.robot."""
    if settings.urdf is not None:
        p = Path(settings.urdf)
        if not p.is_file():
            raise FileNotFoundError(f"URDF {p} does not exist")
        return p
    import icub_models

    names = icub_models.get_robot_names()
    if settings.robot not in names:
        raise ValueError(f"unknown iCub model {settings.robot!r}; icub-models has: {', '.join(sorted(names))}")
    return Path(icub_models.get_model_file(settings.robot))


def _package_roots() -> list[Path]:
    import icub_models

    return [Path(icub_models.get_models_path()).parent.parent]  # .../share, holding iCub/meshes


def resolve_package_path(uri: str, urdf_path: Path) -> Path:
    """package://iCub/meshes/x.stl -> file in icub-models' share folder; relative -> beside the URDF."""
    if uri.startswith("package://"):
        rel = uri[len("package://"):]
        for root in _package_roots():
            cand = root / rel
            if cand.is_file():
                return cand
        raise FileNotFoundError(f"cannot resolve {uri} (looked in {', '.join(map(str, _package_roots()))})")
    if uri.startswith("file://"):
        uri = uri[len("file://"):]
    p = Path(uri)
    if not p.is_absolute():
        p = urdf_path.parent / p
    if not p.is_file():
        raise FileNotFoundError(f"mesh {uri} not found (as {p})")
    return p


# ----------------------------------------------------------------------------------------------
# MjSpec construction


@dataclass
class IcubModelInfo:
    """What the builder made, by name (the MjModel ids are looked up after compilation).

    Fields: urdf_path (the URDF built), joint_names (actuated joints, RobotModel order), effort_limits
    (joint -> torque limit used [N.m]), body_names (robot bodies, URDF link names), site_names (frames kept
    as sites), ft_sensors (F/T sensor name -> site name), total_mass [kg], excluded_pairs (explicit body-pair
    contact exclusions), collision_group (geom name -> collision group).
    """

    urdf_path: Path
    joint_names: list[str]                 # actuated joints, RobotModel order
    effort_limits: dict[str, float]        # joint -> torque limit used [N.m]
    body_names: list[str]                  # robot bodies (URDF link names)
    site_names: list[str]                  # frames kept as sites
    ft_sensors: dict[str, str]             # F/T name -> site name
    total_mass: float                      # [kg]
    excluded_pairs: list[tuple[str, str]]  # explicit body-pair exclusions
    collision_group: dict[str, str] = field(default_factory=dict)  # geom name -> group


def _collision_group(link: str) -> str:
    if link in _FOOT_LINKS:
        return _FOOT_LINKS[link]
    if link in _SHIN_LINKS:
        return _SHIN_LINKS[link]
    if link in _HAND_LINKS:
        return "HAND"
    if link in _TRUNK_LINKS:
        return "TRUNK"
    return "LIMB"


def _effort_limit(j: UrdfJoint, s: IcubSimSettings) -> float:
    e = j.effort
    if not math.isfinite(e) or e <= 0 or e > s.placeholder_effort_threshold:
        return s.placeholder_effort_limit
    return e


def configure_spec(spec: mujoco.MjSpec, settings: IcubSimSettings) -> None:
    """The physics and compiler options the iCub needs (a world holding it sets them too)."""
    spec.option.timestep = settings.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.iterations = settings.solver_iterations
    if settings.impratio != 1.0:  # MuJoCo's default otherwise: the spec keeps its own
        spec.option.impratio = settings.impratio
    if settings.elliptic_cones:
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    spec.compiler.degree = False          # joint ranges in radians (MJCF's default is degrees)


def add_icub(spec: mujoco.MjSpec, settings: IcubSimSettings | None = None, *,
             frame: "mujoco.MjsFrame | None" = None) -> IcubModelInfo:
    """Add the iCub (bodies, joints, actuators, sensors, exclusions) to `spec`'s world body
    (under `frame`, a frame of the world body, when given: the robot's pose is then relative to it).

    Also sets spec options the robot needs (timestep, implicitfast integrator, no inertia from
    geoms). Sensor names: `jpos_<joint>`, `jvel_<joint>`, `imu_quat`, `imu_gyro`, `imu_acc`,
    `<ft>_force`, `<ft>_torque` for ft in FT_SENSORS; ground truth `base_pos`, `base_quat`,
    `base_linvel`, `base_angvel` (root_link origin, world frame), `tau_<joint>`, `<ft>_quat`
    (orientation of each F/T frame). Actuator names are the joint names.
    """
    s = (settings or IcubSimSettings()).validated()
    urdf_path = icub_urdf_path(s)
    robot = read_urdf(urdf_path)
    configure_spec(spec, s)

    mesh_names: dict[tuple[str, tuple[float, ...]], str] = {}

    def mesh_asset(g: UrdfGeometry) -> str:
        f = resolve_package_path(g.filename, urdf_path)
        key = (os.fspath(f), tuple(np.round(g.scale, 12)))
        if key not in mesh_names:
            name = f"mesh{len(mesh_names)}_{f.stem}"
            spec.add_mesh(name=name, file=os.fspath(f), scale=list(g.scale))
            mesh_names[key] = name
        return mesh_names[key]

    info = IcubModelInfo(urdf_path, robot.actuated_joint_order(), {}, [], [], {}, 0.0, [])
    bodies: dict[str, object] = {}

    def add_geoms(body, link: UrdfLink, T_pos: np.ndarray, T_rot: np.ndarray) -> None:
        """Geoms of `link`, whose frame is at (T_pos, T_rot) in `body`'s frame."""
        group = _collision_group(link.name)
        coll_keys = set()
        for k, g in enumerate(link.collisions):
            pos = T_pos + T_rot @ g.pos
            rot = T_rot @ g.rot
            name = f"{link.name}_collision" if k == 0 else f"{link.name}_collision{k}"
            if link.name in ("l_foot", "r_foot") and g.kind == "box":
                # Sole: same footprint and bottom face, thickened upwards. The box's bottom is the
                # face farther from the ankle along the foot's own axis (l_foot z points down).
                half = np.array([g.size[0] / 2, g.size[1] / 2, s.sole_thickness / 2])
                n_local = np.array([0.0, 0.0, 1.0])      # l_foot z axis points towards the floor
                shift = (s.sole_thickness - g.size[2]) / 2
                pos = pos - rot @ n_local * shift
                name = SOLE_GEOMS[link.name[0]]
                body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=pos,
                              quat=matrix_to_quat(rot), contype=COLLISION_GROUPS[group],
                              conaffinity=COLLISION_AFFINITY[group], condim=3,
                              friction=[s.sole_friction, 0.005, 0.0001], group=3,
                              rgba=[0.2, 0.2, 0.2, 0.5])
                info.collision_group[name] = group
                continue
            kw = dict(name=name, pos=pos, quat=matrix_to_quat(rot), contype=COLLISION_GROUPS[group],
                      conaffinity=COLLISION_AFFINITY[group])
            if group == "HAND":
                kw.update(condim=s.hand_condim, friction=[s.hand_friction, s.torsional_friction, 0.0001])
            if g.kind == "mesh":
                kw.update(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_asset(g))
                coll_keys.add((mesh_asset(g), tuple(np.round(g.pos, 9)), tuple(np.round(g.rot.ravel(), 9))))
            elif g.kind == "box":
                kw.update(type=mujoco.mjtGeom.mjGEOM_BOX, size=g.size / 2)
            elif g.kind == "cylinder":
                kw.update(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[g.size[0], g.size[1] / 2, 0.0])
            else:
                kw.update(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[g.size[0], 0.0, 0.0])
            vis = next((v for v in link.visuals if v.kind == g.kind and v.filename == g.filename), None)
            rgba = vis.rgba if vis is not None and vis.rgba is not None else np.array([0.7, 0.7, 0.7, 1.0])
            # Collision meshes equal to the visual ones are drawn (group 0); others hidden (group 3).
            kw.update(group=0 if vis is not None else 3, rgba=rgba)
            body.add_geom(**kw)
            info.collision_group[name] = group
        if not s.visual_meshes:
            return
        for k, v in enumerate(link.visuals):
            if v.kind != "mesh":
                continue
            key = (mesh_asset(v), tuple(np.round(v.pos, 9)), tuple(np.round(v.rot.ravel(), 9)))
            if key in coll_keys:
                continue
            body.add_geom(name=f"{link.name}_visual{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                          meshname=mesh_asset(v), pos=T_pos + T_rot @ v.pos,
                          quat=matrix_to_quat(T_rot @ v.rot), contype=0, conaffinity=0, group=1,
                          mass=0, rgba=v.rgba if v.rgba is not None else [0.7, 0.7, 0.7, 1.0])

    def set_inertial(body, link: UrdfLink) -> None:
        if link.mass <= 0:
            return
        I_body = link.inertia_rot @ link.inertia @ link.inertia_rot.T   # about the CoM, link axes
        body.mass = link.mass
        body.ipos = link.com
        body.fullinertia = [I_body[0, 0], I_body[1, 1], I_body[2, 2], I_body[0, 1], I_body[0, 2], I_body[1, 2]]
        body.explicitinertial = True
        info.total_mass += link.mass

    # Root body with a free joint; robot placed facing +x (root_link x points backwards).
    base_quat = np.array([math.cos(s.base_yaw / 2), 0.0, 0.0, math.sin(s.base_yaw / 2)])
    root = (spec.worldbody if frame is None else frame).add_body(name=robot.root, pos=[s.base_xy[0], s.base_xy[1], 1.0],
                                                                 quat=base_quat)
    root.add_freejoint(name="root")
    set_inertial(root, robot.links[robot.root])
    add_geoms(root, robot.links[robot.root], np.zeros(3), np.eye(3))
    root.add_site(name=IMU_SITE, pos=[0, 0, 0], size=[0.01, 0.01, 0.01], group=4)
    bodies[robot.root] = root
    info.body_names.append(robot.root)

    def visit(link_name: str, body, T_pos: np.ndarray, T_rot: np.ndarray) -> None:
        """Children of `link_name`, whose frame is (T_pos, T_rot) in `body`."""
        for j in robot.children.get(link_name, []):
            child = robot.links[j.child]
            pos = T_pos + T_rot @ j.pos
            rot = T_rot @ j.rot
            if j.type == "fixed" and child.mass <= 0:
                # A frame: keep it as a site (skin patches and board gyros are left out).
                if not any(m in child.name for m in _SKIPPED_FRAME_MARKERS):
                    body.add_site(name=child.name, pos=pos, quat=matrix_to_quat(rot), size=[0.005] * 3, group=4)
                    info.site_names.append(child.name)
                add_geoms(body, child, pos, rot)
                visit(child.name, body, pos, rot)
                continue
            b = body.add_body(name=child.name, pos=pos, quat=matrix_to_quat(rot))
            bodies[child.name] = b
            info.body_names.append(child.name)
            set_inertial(b, child)
            if j.type != "fixed":
                jtype = mujoco.mjtJoint.mjJNT_SLIDE if j.type == "prismatic" else mujoco.mjtJoint.mjJNT_HINGE
                damping = j.damping if s.joint_damping is None else s.joint_damping
                kw = dict(name=j.name, type=jtype, axis=j.axis, damping=damping, armature=s.armature)
                if j.type != "continuous" and math.isfinite(j.lower) and math.isfinite(j.upper):
                    kw["range"] = [j.lower, j.upper]
                b.add_joint(**kw)
            add_geoms(b, child, np.zeros(3), np.eye(3))
            visit(child.name, b, np.zeros(3), np.eye(3))

    visit(robot.root, root, np.zeros(3), np.eye(3))

    # Sites for F/T sensors at the origin of the body on the far side of each sensor.
    for ft, body_name in FT_SENSORS.items():
        if body_name not in bodies:
            raise ValueError(f"{urdf_path}: F/T sensor {ft!r} needs link {body_name!r}")
        site = f"{ft}_ft_site"
        bodies[body_name].add_site(name=site, pos=[0, 0, 0], size=[0.01, 0.01, 0.01], group=4)
        info.ft_sensors[ft] = site

    # Actuators (PD) and encoders, in RobotModel joint order.
    for jn in info.joint_names:
        j = robot.joints[jn]
        limit = _effort_limit(j, s)
        info.effort_limits[jn] = limit
        a = spec.add_actuator(name=jn, target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=s.kp, kv=s.kd)
        a.forcelimited = True
        a.forcerange = [-limit, limit]
        if math.isfinite(j.lower) and math.isfinite(j.upper) and j.type != "continuous":
            a.ctrllimited = True
            a.ctrlrange = [j.lower, j.upper]
    for jn in info.joint_names:
        spec.add_sensor(name=f"jpos_{jn}", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=jn)
    for jn in info.joint_names:
        spec.add_sensor(name=f"jvel_{jn}", type=mujoco.mjtSensor.mjSENS_JOINTVEL,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=jn)
    spec.add_sensor(name="imu_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    spec.add_sensor(name="imu_gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    spec.add_sensor(name="imu_acc", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    for ft, site in info.ft_sensors.items():
        spec.add_sensor(name=f"{ft}_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
        spec.add_sensor(name=f"{ft}_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
    # Ground-truth channels sampled with the sensors above (same instant): base pose and
    # velocity (world frame), applied joint torques, F/T frame orientations.
    for name, stype in (("base_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
                        ("base_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
                        ("base_linvel", mujoco.mjtSensor.mjSENS_FRAMELINVEL),
                        ("base_angvel", mujoco.mjtSensor.mjSENS_FRAMEANGVEL)):
        spec.add_sensor(name=name, type=stype, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    for jn in info.joint_names:
        spec.add_sensor(name=f"tau_{jn}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=jn)
    for ft, site in info.ft_sensors.items():
        spec.add_sensor(name=f"{ft}_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)

    # Bodies of one arm never collide with each other (beyond MuJoCo's parent-child filter).
    for side, arm in _ARM_LINKS.items():
        names = sorted(n for n in arm if n in bodies)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                spec.add_exclude(bodyname1=a, bodyname2=b)
                info.excluded_pairs.append((a, b))
    return info


def build_icub_spec(settings: IcubSimSettings | None = None) -> tuple[mujoco.MjSpec, IcubModelInfo]:
    """A spec holding only the iCub (no floor); see `dshumanoid.sim.scene` for the full scene."""
    spec = mujoco.MjSpec()
    spec.modelname = "icub"
    info = add_icub(spec, settings)
    return spec, info


def standing_qpos(model: mujoco.MjModel, settings: IcubSimSettings | None = None,
                  joints: Mapping[str, float] | None = None, floor_z: float = 0.0, *, prefix: str = "",
                  qpos: np.ndarray | None = None, data: mujoco.MjData | None = None) -> np.ndarray:
    """qpos of the robot at `joints` (default: settings.initial_joints) with its lowest sole on the floor.

    The base is placed at settings.base_xy, yawed by settings.base_yaw, and lowered until the lowest
    sole-box corner touches z = floor_z. Other free bodies keep model.qpos0.

    prefix: the robot's name prefix in a world of several robots (its joints are `<prefix><joint>`).
    qpos: start from this vector (nq,) instead of model.qpos0 (a copy is returned): only this
    robot's entries change. data: a scratch MjData to reuse (its state is overwritten).
    """
    s = settings or IcubSimSettings()
    joints = dict(s.initial_joints if joints is None else joints)
    data = mujoco.MjData(model) if data is None else data
    qpos = (model.qpos0 if qpos is None else np.asarray(qpos, dtype=float)).copy()
    free = model.joint(f"{prefix}root")
    adr = free.qposadr[0]
    qpos[adr:adr + 3] = [s.base_xy[0], s.base_xy[1], 0.0]
    qpos[adr + 3:adr + 7] = [math.cos(s.base_yaw / 2), 0.0, 0.0, math.sin(s.base_yaw / 2)]
    for name, value in joints.items():
        try:
            jid = model.joint(f"{prefix}{name}").id
        except KeyError:
            raise ValueError(f"unknown joint {name!r} in the initial posture") from None
        lo, hi = model.jnt_range[jid]
        if model.jnt_limited[jid] and not (lo - 1e-9 <= value <= hi + 1e-9):
            raise ValueError(f"initial posture: joint {name!r} = {value} outside [{lo}, {hi}]")
        qpos[model.jnt_qposadr[jid]] = value
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    zmin = math.inf
    for side in ("l", "r"):
        g = model.geom(f"{prefix}{SOLE_GEOMS[side]}")
        R = data.geom_xmat[g.id].reshape(3, 3)
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    corner = data.geom_xpos[g.id] + R @ (model.geom_size[g.id] * [sx, sy, sz])
                    zmin = min(zmin, corner[2])
    qpos[adr + 2] = floor_z - zmin
    return qpos


def collision_pairs(model: mujoco.MjModel, bodies: Sequence[str] | None = None) -> list[tuple[str, str]]:
    """Body pairs (names, sorted) among `bodies` (default: all) that MuJoCo can bring into contact.

    Applies MuJoCo's filters in the order the collision pipeline does: same weld body, parent-child
    (filterparent, on weld bodies), <exclude> pairs, contype/conaffinity bits. Used to document and
    test the self-collision rule; it says nothing about distances.
    """
    ids = range(model.nbody) if bodies is None else [model.body(n).id for n in bodies]
    ids = set(ids)
    weld = model.body_weldid
    parent = model.body_parentid
    excluded = set(int(s) for s in model.exclude_signature)
    filterparent = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    pairs = set()
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in ids]
    for i, g1 in enumerate(geoms):
        for g2 in geoms[i + 1:]:
            b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
            w1, w2 = int(weld[b1]), int(weld[b2])
            if w1 == w2:
                continue
            if filterparent and w1 != 0 and w2 != 0 and (weld[parent[w1]] == w2 or weld[parent[w2]] == w1):
                continue
            if ((min(b1, b2) << 16) + max(b1, b2)) in excluded:
                continue
            if not ((model.geom_contype[g1] & model.geom_conaffinity[g2]) or
                    (model.geom_contype[g2] & model.geom_conaffinity[g1])):
                continue
            pairs.add(tuple(sorted((model.body(b1).name, model.body(b2).name))))
    return sorted(pairs)
