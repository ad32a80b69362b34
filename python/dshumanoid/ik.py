"""Whole-body inverse kinematics (eqs. 16-18): the runtime task set, the QP solver, force-tracking
compliant grasping (eq. 18) and the grasp feasibility check (reachability, balance, self-collision).

C++ core: cpp/include/dshumanoid/ik; reference in docs/usage.md ("Whole-body IK").
"""
from ._core import ik as _core_ik
from ._public import public_dir as _public_dir
from ._public import reexport as _reexport

__all__ = _reexport(_core_ik, __name__)
__dir__ = _public_dir(__all__)
