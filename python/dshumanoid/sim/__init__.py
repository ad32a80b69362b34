"""MuJoCo simulation of the iCub: model from the icub-models URDF, scene, backend, rendering.

    from dshumanoid.sim import MujocoBackend, VideoRecorder
    backend = MujocoBackend()                     # iCub standing in front of a table with boxes
    sensors = backend.read_sensors()
    backend.write_joint_targets(sensors["q"])     # joint order: backend.joint_names
    backend.step()

Importing this package picks MuJoCo's OpenGL back-end (MUJOCO_GL: egl, else osmesa) when no
display exists and the variable is unset; import it before anything else imports `mujoco`.
"""
from . import _gl

_gl.configure_gl()

from .icub_mujoco import (  # noqa: E402
    COLLISION_AFFINITY,
    COLLISION_GROUPS,
    FT_SENSORS,
    STANDING_JOINTS,
    IcubModelInfo,
    IcubSimSettings,
    add_icub,
    build_icub_spec,
    read_urdf,
    standing_qpos,
)
from .scene import CAMERAS, BoxSpec, SceneInfo, SceneSettings, TableSpec, build_scene, build_scene_spec  # noqa: E402
from .backend import SENSOR_KEYS, MinJerkPath, MujocoBackend, RobotBackend, run  # noqa: E402
from .render import VideoRecorder, has_display, launch_viewer, make_renderer, render_frame  # noqa: E402

__all__ = [
    "BoxSpec", "CAMERAS", "COLLISION_AFFINITY", "COLLISION_GROUPS", "FT_SENSORS", "IcubModelInfo",
    "IcubSimSettings", "MinJerkPath", "MujocoBackend", "RobotBackend", "SENSOR_KEYS", "STANDING_JOINTS",
    "SceneInfo", "SceneSettings", "TableSpec", "VideoRecorder", "add_icub", "build_icub_spec",
    "build_scene", "build_scene_spec", "has_display", "launch_viewer", "make_renderer", "read_urdf",
    "render_frame", "run", "standing_qpos",
]
