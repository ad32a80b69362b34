# Type stubs of the compiled module dshumanoid._core (bindings/); one submodule per C++ folder.
from . import bench as bench
from . import collision as collision
from . import control as control
from . import ds as ds
from . import ik as ik
from . import learn as learn
from . import math as math
from . import model as model
from . import walking as walking
