# 3LP walking (bindings/bind_walking.cpp, cpp/include/dshumanoid/walking/{three_lp,gait,time_projection}.hpp).
# Per-axis 2-vectors: index 0 x (forward), 1 y (left); positions relative to the stance foot; torques
# per axis drive the pelvis toward +a (about +y for x, about -x for y). Array fields read as
# read-only views: assign a whole array to change one.
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import RobotModel

class ThreeLpParameters:
    """3LP masses [kg], lengths [m], leg inertia [kg m^2], gravity [m/s^2]; defaults: the papers' iCub."""
    def __init__(self, *, m1: float = 14.98, m2: float = 6.34, h1: float = 0.49, h2: float = 0.232, h3: float = 0.196,
                 pw: float = 0.068, I2: float = 0.159, g: float = 9.81) -> None: ...
    m1: float
    """upper body (pelvis, torso, arms, head) [kg] (14.98)"""
    m2: float
    """each leg [kg] (6.34)"""
    h1: float
    """pelvis (hip) height above the ground [m] (0.49)"""
    h2: float
    """leg mass below the hip [m] (0.232)"""
    h3: float
    """upper-body mass above the pelvis [m] (0.196)"""
    pw: float
    """half the hip width [m] (0.068)"""
    I2: float
    """each leg's inertia about its mass [kg m^2] (0.159)"""
    g: float
    """gravity [m/s^2] (9.81)"""
    @property
    def total_mass(self) -> float: ...
    def check(self) -> None: ...
    @staticmethod
    def paper_icub() -> ThreeLpParameters: ...
    @staticmethod
    def from_robot(model: RobotModel, q: ArrayLike, left_sole: str = "l_sole", right_sole: str = "r_sole",
                   g: float = 9.81) -> ThreeLpParameters: ...

class StepTiming:
    """Single support for (1 - double_support_fraction) step_time, then double support."""
    def __init__(self, *, step_time: float = 0.4, double_support_fraction: float = 0.0) -> None: ...
    step_time: float
    """T [s] (0.4)"""
    double_support_fraction: float
    """T_ds / T in [0, 1) (0)"""
    @property
    def single_support(self) -> float: ...
    @property
    def double_support(self) -> float: ...

class ThreeLpState:
    """State in one phase relative to the stance foot; side +1 when the left leg swings."""
    def __init__(self, *, swing: ArrayLike = ..., pelvis: ArrayLike = ..., swing_velocity: ArrayLike = ...,
                 pelvis_velocity: ArrayLike = ..., side: int = 1) -> None: ...
    swing: NDArray[np.float64]
    """swing foot (2,) [m]"""
    pelvis: NDArray[np.float64]
    """pelvis point (2,) [m]"""
    swing_velocity: NDArray[np.float64]
    """(2,) [m/s]"""
    pelvis_velocity: NDArray[np.float64]
    """(2,) [m/s]"""
    side: int
    """+1 the left leg swings, -1 the right"""
    def as_array(self) -> NDArray[np.float64]:
        """(4, 2): rows [swing, pelvis, swing velocity, pelvis velocity], columns x, y."""
    @staticmethod
    def from_array(x: ArrayLike, side: int = 1) -> ThreeLpState: ...

class ThreeLpInputs:
    """Inputs and disturbances of one step, each (2,) [N m, N]."""
    def __init__(self, *, hip_torque: ArrayLike = ..., hip_torque_ramp: ArrayLike = ..., ankle_torque: ArrayLike = ...,
                 ankle_torque_ramp: ArrayLike = ..., leading_ankle_torque: ArrayLike = ..., pelvis_force: ArrayLike = ...,
                 torso_torque: ArrayLike = ...) -> None: ...
    hip_torque: NDArray[np.float64]
    hip_torque_ramp: NDArray[np.float64]
    ankle_torque: NDArray[np.float64]
    ankle_torque_ramp: NDArray[np.float64]
    leading_ankle_torque: NDArray[np.float64]
    pelvis_force: NDArray[np.float64]
    torso_torque: NDArray[np.float64]

class ThreeLpStep:
    touchdown: ThreeLpState
    end: ThreeLpState
    next: ThreeLpState

class ThreeLp:
    """The linear 3D walking model: phases, exact transitions, the step with its relabel."""
    def __init__(self, parameters: ThreeLpParameters | None = None) -> None: ...
    @property
    def parameters(self) -> ThreeLpParameters: ...
    @property
    def single_support_coefficients(self) -> NDArray[np.float64]:
        """(2, 5): rows (s'', p''), columns (s, p, H2, M3 + T1, F1)."""
    @property
    def double_support_coefficients(self) -> NDArray[np.float64]:
        """(5,): p'' = c . (p, s, tau s, M_trailing + M_leading + T1, F1)."""
    def lateral_hip_offset(self, side: int) -> float: ...
    def single_support_eigenvalues(self) -> NDArray[np.complex128]: ...
    def accelerations(self, double_support: bool, axis: int, state: ThreeLpState, inputs: ThreeLpInputs,
                      duration: float, t: float) -> NDArray[np.float64]: ...
    def single_support_system(self, duration: float) -> NDArray[np.float64]: ...
    def double_support_system(self, duration: float) -> NDArray[np.float64]: ...
    def single_support_transition(self, duration: float, t: float) -> NDArray[np.float64]: ...
    def double_support_transition(self, duration: float, t: float) -> NDArray[np.float64]: ...
    def single_support_initial(self, axis: int, start: ThreeLpState, inputs: ThreeLpInputs) -> NDArray[np.float64]: ...
    def double_support_initial(self, axis: int, touchdown: ThreeLpState, inputs: ThreeLpInputs) -> NDArray[np.float64]: ...
    def single_support(self, start: ThreeLpState, inputs: ThreeLpInputs, duration: float, t: float) -> ThreeLpState: ...
    def double_support(self, touchdown: ThreeLpState, inputs: ThreeLpInputs, duration: float, t: float) -> ThreeLpState: ...
    @staticmethod
    def relabel(end: ThreeLpState) -> ThreeLpState: ...
    def step(self, start: ThreeLpState, inputs: ThreeLpInputs, timing: StepTiming) -> ThreeLpStep: ...
    def state_at(self, start: ThreeLpState, inputs: ThreeLpInputs, timing: StepTiming, phase: float) -> ThreeLpState: ...

class GaitCommand:
    def __init__(self, *, velocity: ArrayLike = ..., timing: StepTiming | None = None, step_width: float | None = None,
                 ankle_torque: ArrayLike = ..., ankle_torque_ramp: ArrayLike = ..., pelvis_force: ArrayLike = ...,
                 torso_torque: ArrayLike = ...) -> None: ...
    velocity: NDArray[np.float64]
    timing: StepTiming
    step_width: float | None
    ankle_torque: NDArray[np.float64]
    ankle_torque_ramp: NDArray[np.float64]
    pelvis_force: NDArray[np.float64]
    torso_torque: NDArray[np.float64]

class PeriodicGait:
    timing: StepTiming
    velocity: NDArray[np.float64]
    step_width: float
    start: list[ThreeLpState]
    """[step 0 (left leg swings), step 1 (right)]"""
    inputs: list[ThreeLpInputs]
    touchdown: list[ThreeLpState]
    residual: float

def periodic_gait(model: ThreeLp, command: GaitCommand) -> PeriodicGait: ...

class TimeProjectionSettings:
    def __init__(self, *, timing: StepTiming | None = None, lqr_exponent: float = 1.1, max_adjustment: float = 0.1,
                 table_size: int = 201, max_riccati_iterations: int = 10000, riccati_tolerance: float = 1e-12) -> None: ...
    timing: StepTiming
    lqr_exponent: float
    """c in R = 10^c / (M g)^2 (1.1)"""
    max_adjustment: float
    """footstep clip per axis [m] (0.1)"""
    table_size: int
    """gain samples over the phase (201)"""
    max_riccati_iterations: int
    """(10000)"""
    riccati_tolerance: float
    """(1e-12)"""

class TimeProjectionData:
    def __init__(self) -> None: ...
    phase: float
    gain: NDArray[np.float64]
    raw_adjustment: NDArray[np.float64]
    adjustment: NDArray[np.float64]
    clipped: list[bool]

class TimeProjection:
    """LQR on the step-to-step error map with time projection: K(phase) on [swing - stance, pelvis - stance,
    swing velocity, pelvis velocity]; output the landing change relative to the pelvis, clipped."""
    def __init__(self, model: ThreeLp, settings: TimeProjectionSettings | None = None) -> None: ...
    @property
    def settings(self) -> TimeProjectionSettings: ...
    @property
    def step_matrix(self) -> NDArray[np.float64]: ...
    @property
    def step_input(self) -> NDArray[np.float64]: ...
    @property
    def ramp_state_gain(self) -> NDArray[np.float64]: ...
    @property
    def ramp_torque_gain(self) -> float: ...
    @property
    def lqr_gain(self) -> NDArray[np.float64]: ...
    @property
    def riccati_solution(self) -> NDArray[np.float64]: ...
    @property
    def riccati_iterations(self) -> int: ...
    @property
    def closed_loop(self) -> NDArray[np.float64]: ...
    def closed_loop_eigenvalues(self) -> NDArray[np.complex128]: ...
    @property
    def gain_table(self) -> NDArray[np.float64]: ...
    def gain(self, phase: float) -> NDArray[np.float64]: ...
    def footstep_adjustment(self, phase: float, error: ArrayLike,
                            data: TimeProjectionData | None = None) -> NDArray[np.float64]: ...
