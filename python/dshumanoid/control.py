"""The controller: one call per tick from sensors to joint position targets (GraspController, with
its settings and the robot description of frames and F/T sensors) and the base state estimator.

C++ core: cpp/include/dshumanoid/control; reference in docs/usage.md ("Simulation and the grasp scenario").
"""
from ._core import control as _core_control
from ._public import public_dir as _public_dir
from ._public import reexport as _reexport

__all__ = _reexport(_core_control, __name__)
__dir__ = _public_dir(__all__)
