"""Compliant walking (Sec. III): the 3LP model (Faraji & Ijspeert 2017, equations derived in
docs/walking.md), its periodic gait for a commanded velocity, and time-projection footstep control.

C++ core: cpp/include/dshumanoid/walking. Per-axis 2-vectors are (x forward, y left); positions are
relative to the stance foot; torques per axis drive the pelvis toward +x / +y. SI units.
"""
from ._core import walking as _core_walking
from ._public import public_dir as _public_dir
from ._public import reexport as _reexport

__all__ = _reexport(_core_walking, __name__)
__dir__ = _public_dir(__all__)
