"""Choice of MuJoCo's OpenGL back-end before `mujoco` is imported.

MuJoCo reads the environment variable MUJOCO_GL once, when `mujoco` is first imported
(`mujoco.rendering.classic.gl_context`). This module is imported by `dshumanoid.sim` before
anything imports `mujoco`, and sets MUJOCO_GL when the user has not:

- a display exists (DISPLAY or WAYLAND_DISPLAY set): leave it unset (GLFW, needed by the viewer);
- no display: "egl" when libEGL is found (Debian: libegl1 + libegl-mesa0 + libgl1-mesa-dri, Mesa
  renders on the CPU through llvmpipe), else "osmesa" when libOSMesa is found (Debian: libosmesa6);
  else nothing (rendering then fails with a message naming these packages).

A value set by the user (e.g. MUJOCO_GL=osmesa) always wins.
"""
from __future__ import annotations

import ctypes.util
import os
import sys

#: Debian packages that provide a head-less OpenGL for MuJoCo, by back-end.
HEADLESS_GL_PACKAGES = {
    "egl": ("libegl1", "libegl-mesa0", "libgl1-mesa-dri"),
    "osmesa": ("libosmesa6",),
}


def has_display() -> bool:
    """True when an X11 or Wayland display is available (the interactive viewer needs one)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _library_found(name: str) -> bool:
    path = ctypes.util.find_library(name)
    if not path:
        return False
    try:
        ctypes.CDLL(path)
    except OSError:
        return False
    return True


def choose_gl_backend() -> str | None:
    """The MUJOCO_GL value this machine should use when none is set (None: leave MuJoCo's default)."""
    if has_display():
        return None
    if _library_found("EGL"):
        return "egl"
    if _library_found("OSMesa"):
        return "osmesa"
    return None


def configure_gl() -> str | None:
    """Set MUJOCO_GL (and PYOPENGL_PLATFORM to match) unless already set; return the value in force.

    Has an effect only before `mujoco` is imported; afterwards the back-end is fixed for the process.
    """
    current = os.environ.get("MUJOCO_GL")
    if current:
        return current
    if "mujoco" in sys.modules:
        return None
    backend = choose_gl_backend()
    if backend is not None:
        os.environ["MUJOCO_GL"] = backend
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


def gl_help() -> str:
    """A message saying how to get a head-less OpenGL back-end on Debian."""
    pkgs = " ".join(HEADLESS_GL_PACKAGES["egl"])
    return (f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}, display={'yes' if has_display() else 'no'}. "
            f"Head-less rendering needs Mesa EGL (apt-get install {pkgs}; MUJOCO_GL=egl) or OSMesa "
            f"(apt-get install {HEADLESS_GL_PACKAGES['osmesa'][0]}; MUJOCO_GL=osmesa), set before "
            "`mujoco` is first imported")
