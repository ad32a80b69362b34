"""Self-collision of the robot with FCL on its meshes: the collision model (pairs filtered by
sampling, cached), per-robot data, distances and contact queries, STL reading and convex hulls.

C++ core: cpp/include/dshumanoid/collision; reference in docs/usage.md.
"""
from ._core import collision as _core_collision
from ._public import public_dir as _public_dir
from ._public import reexport as _reexport

__all__ = _reexport(_core_collision, __name__)
__dir__ = _public_dir(__all__)
