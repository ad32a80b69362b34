"""MuJoCo simulation of the iCub: model from the icub-models URDF, worlds of several robots,
robot ports, scripted actors, the run loop, rendering.

    from dshumanoid.sim import MujocoBackend, VideoRecorder
    backend = MujocoBackend()                     # iCub standing in front of a table with boxes
    sensors = backend.read_sensors()
    backend.write_joint_targets(sensors["q"])     # joint order: backend.joint_names
    backend.step()

    from dshumanoid.sim import RobotPlacement, World, WorldSettings, run
    world = World(WorldSettings(robots=(RobotPlacement("a", "a/", xy=(-0.6, 0)),
                                        RobotPlacement("b", "b/", xy=(0.6, 0), yaw=math.pi)),
                                tables=(), boxes=()))
    stats = run(world, {"a": controller_a, "b": controller_b}, actors=[], duration=2.0)

Importing this package picks MuJoCo's OpenGL back-end (MUJOCO_GL: egl, else osmesa) when no
display exists and the variable is unset; import it before anything else imports `mujoco`.
"""
from . import _gl

_gl.configure_gl()

from .icub_mujoco import (  # noqa: E402
    COLLISION_AFFINITY,
    COLLISION_GROUPS,
    FT_SENSORS,
    MAX_ROBOTS,
    STANDING_JOINTS,
    IcubModelInfo,
    IcubSimSettings,
    add_icub,
    build_icub_spec,
    read_urdf,
    standing_qpos,
)
from .scene import CAMERAS, BoxSpec, SceneInfo, SceneSettings, TableSpec, build_scene, build_scene_spec  # noqa: E402
from .ports import SENSOR_KEYS, RobotBackend, RobotPort  # noqa: E402
from .actors import Actor, FollowPath, Grip, MinJerkPath, MoveObject, Push, SpringPull  # noqa: E402
from .world import RobotPlacement, SimulationError, World, WorldInfo, WorldSettings, build_world_spec  # noqa: E402
from .loop import RunStats, run  # noqa: E402
from .backend import MujocoBackend  # noqa: E402
from .render import VideoRecorder, has_display, launch_viewer, make_renderer, render_frame  # noqa: E402

__all__ = [
    "Actor", "BoxSpec", "CAMERAS", "COLLISION_AFFINITY", "COLLISION_GROUPS", "FT_SENSORS", "FollowPath", "Grip",
    "IcubModelInfo", "IcubSimSettings", "MAX_ROBOTS", "MinJerkPath", "MoveObject", "MujocoBackend", "Push",
    "RobotBackend", "RobotPlacement", "RobotPort", "RunStats", "SENSOR_KEYS", "STANDING_JOINTS", "SceneInfo",
    "SceneSettings", "SimulationError", "SpringPull", "TableSpec", "VideoRecorder", "World", "WorldInfo", "WorldSettings",
    "add_icub", "build_icub_spec", "build_scene", "build_scene_spec", "build_world_spec", "has_display",
    "launch_viewer", "make_renderer", "read_urdf", "render_frame", "run", "standing_qpos",
]
