# LPV-DS of eq. 19 (bindings/bind_ds_lpv.cpp) and the DS of bindings/bind_ds.cpp.
# Points are rows: a state is (M,), a batch (N, M). Components are indexed from 0.
# Quaternions (w, x, y, z); hands: row 0 left, row 1 right.
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

_Path = str | os.PathLike[str]

def orientation_error(q: ArrayLike, q_target: ArrayLike) -> NDArray[np.float64]: ...
def orientation_lyapunov(q: ArrayLike, q_target: ArrayLike) -> float: ...
def wrap_angle(angle: float) -> float: ...

class VirtualObjectDs:
    def __init__(self, *, A_x: ArrayLike | None = None, A_q: ArrayLike | None = None) -> None:
        """A_x, A_q (3, 3): position and orientation gains [1/s] (None: -2.5 I, -7.5 I); ValueError naming the
        gain unless symmetric negative definite (conditions 15)."""
    A_x: NDArray[np.float64]
    """position gain (3, 3) [1/s]"""
    A_q: NDArray[np.float64]
    """orientation gain (3, 3) [1/s]"""
    def velocity(self, x_v: ArrayLike, q_v: ArrayLike, x_o: ArrayLike, q_o: ArrayLike, v_o: ArrayLike,
                 w_o: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def step(self, x_v: ArrayLike, q_v: ArrayLike, x_o: ArrayLike, q_o: ArrayLike, v_o: ArrayLike, w_o: ArrayLike,
             dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

class SyncVariable:
    def __init__(self, tau: float = 0.0, tau_dot: float = 0.0) -> None:
        """tau (tau_x, 0 to 1) and tau_dot [1/s]; the default: at rest at 0."""
    tau: float
    """tau_x (0 to 1): 0 tracks the standing posture, 1 the grasp points"""
    tau_dot: float
    """d tau_x / dt [1/s]"""
    def step(self, target: float, rate: float, dt: float) -> None: ...

class GraspDsState:
    def __init__(self, positions: ArrayLike, quaternions: ArrayLike) -> None: ...
    positions: NDArray[np.float64]
    """desired hand positions (2, 3) [m], row 0 left, row 1 right"""
    quaternions: NDArray[np.float64]
    """desired hand orientations (2, 4) (w,x,y,z)"""
    tau_x: float
    """sync parameter tau_x of eq. 3 (0 to 1): 0 tracks the standing posture, 1 the grasp points"""
    tau_x_dot: float
    """d tau_x / dt [1/s]"""
    tau_q: int
    """orientation switch of eq. 6: 1 the grasp points' orientations (reachable), 0 the standing ones"""

class GraspDs:
    def __init__(self, *, A_x: ArrayLike | None = None, A_q: ArrayLike | None = None, sync_rate: float = 4.0) -> None:
        """A_x, A_q (3, 3): position and orientation gains of both hands [1/s] (None: -0.5 I, -1.5 I); sync_rate:
        natural frequency of tau_x [1/s], positive. ValueError naming the gain unless symmetric negative definite
        (conditions 5 and 8)."""
    A_x: NDArray[np.float64]
    """position gain (3, 3) of eq. 3 [1/s]"""
    A_q: NDArray[np.float64]
    """orientation gain (3, 3) of eq. 6 [1/s]"""
    sync_rate: float
    """natural frequency of tau_x [1/s] (0 -> 0.99 in 6.64 / sync_rate [s])"""
    def step(self, state: GraspDsState, grasp_positions: ArrayLike, grasp_quaternions: ArrayLike,
             grasp_velocities: ArrayLike, grasp_angular_velocities: ArrayLike, standing_positions: ArrayLike,
             standing_quaternions: ArrayLike, reachable: bool, dt: float) -> NDArray[np.float64]:
        """(2, 6) hand twists [v; w]"""
    def position_velocity(self, x: ArrayLike, x_v: ArrayLike, xdot_v: ArrayLike, x_star: ArrayLike, tau: float,
                          tau_dot: float, hand: int = 0) -> NDArray[np.float64]: ...
    def orientation_velocity(self, q: ArrayLike, q_v: ArrayLike, w_v: ArrayLike, q_star: ArrayLike, tau_q: int,
                             hand: int = 0) -> NDArray[np.float64]: ...

class BoxGraspState:
    def __init__(self) -> None:
        """No grasp axis chosen yet (axis -1), full approach offset (expansion 1)."""
    axis: int
    expansion: float

class BoxGraspParameters:
    def __init__(self, size: ArrayLike, *, approach_offset: float = 0.05, closing_rate: float = 5.0,
                 axis_hysteresis: float = 0.1, grasp_R_left_hand: ArrayLike | None = None,
                 grasp_R_right_hand: ArrayLike | None = None, hand_drop: float = 0.0,
                 support_clearance: float = 0.0) -> None: ...
    size: NDArray[np.float64]
    """box edge lengths along the object axes (3,) [m]"""
    approach_offset: float
    """extra face distance while approaching [m]"""
    closing_rate: float
    """decay rate of approach_offset while closing [1/s]"""
    axis_hysteresis: float
    """|cos| margin before the grasp axis changes [-]"""
    hand_drop: float
    """the hand frames this far below the faces' centres (where the palm touches) [m]"""
    support_clearance: float
    """the hand frames at least this far above the box's lowest point (its support) [m]"""
    grasp_R_left_hand: NDArray[np.float64]
    """left hand frame orientation in its grasp frame (3, 3) (z into the object, x forward)"""
    grasp_R_right_hand: NDArray[np.float64]
    """right hand frame orientation in its grasp frame (3, 3) (z into the object, x forward)"""
    def points(self, state: BoxGraspState, x_v: ArrayLike, q_v: ArrayLike, v_v: ArrayLike, w_v: ArrayLike,
               left_hand: ArrayLike, right_hand: ArrayLike, forward: ArrayLike, closing: bool, dt: float) -> dict[str, Any]: ...

class CoordinatedGraspState:
    def __init__(self, positions: ArrayLike, quaternions: ArrayLike, object_quaternion: ArrayLike) -> None:
        """Desired hands at positions (2, 3) [m], quaternions (2, 4) (w,x,y,z), tau_x = tau_q = 0; the virtual
        object at their midpoint with orientation object_quaternion (4,). ValueError naming a non-finite or
        non-unit input."""
    virtual_object_position: NDArray[np.float64]
    """x_v (3,) [m]"""
    virtual_object_quaternion: NDArray[np.float64]
    """q_v (4,) (w,x,y,z)"""
    tracking: bool
    """eq. 13 drives the virtual object (the object was reachable at the last step); else it stays put"""
    ds: GraspDsState
    """a copy of the grasp-DS state: desired hands, tau_x, tau_q (GraspDsState)"""
    box: BoxGraspState
    """a copy of the grasp axis and approach expansion (BoxGraspState)"""

class CoordinatedGrasp:
    def __init__(self, box: BoxGraspParameters, *, grasp_ds: GraspDs | None = None,
                 virtual_object_ds: VirtualObjectDs | None = None) -> None:
        """box: BoxGraspParameters; grasp_ds: GraspDs (None: its defaults); virtual_object_ds: VirtualObjectDs
        (None: its defaults)."""
    box: BoxGraspParameters
    """the BoxGraspParameters (a copy)"""
    grasp_ds: GraspDs
    """the GraspDs (a copy)"""
    virtual_object_ds: VirtualObjectDs
    """the VirtualObjectDs (a copy)"""
    def step(self, state: CoordinatedGraspState, x_o: ArrayLike, q_o: ArrayLike, v_o: ArrayLike, w_o: ArrayLike,
             standing_positions: ArrayLike, standing_quaternions: ArrayLike, reachable: bool, closing: bool,
             forward: ArrayLike, dt: float) -> dict[str, Any]:
        """One tick of dt [s] toward the object moving at (v_o, w_o); advances state. Returns what the step used:
        virtual_position (3,), virtual_quaternion (4,), virtual_velocity, virtual_angular_velocity (3,), the
        grasp points' positions (2, 3), quaternions (2, 4), velocities, angular_velocities (2, 3), axis, and
        hand_twists (2, 6) [v; w]."""

class WalkDs:
    def __init__(self, *, A: ArrayLike | None = None, target: ArrayLike = ..., heading_gain: float = 2.0,
                 max_speed: float = 0.3, max_turn_rate: float = 1.0) -> None:
        """A (2, 2) [1/s] symmetric negative definite (None: -I); target x* (2,) [m]; heading_gain [1/s],
        max_speed [m/s], max_turn_rate [rad/s] positive; ValueError naming the parameter otherwise."""
    A: NDArray[np.float64]
    """position gain (2, 2) [1/s]"""
    target: NDArray[np.float64]
    """planar target x* (2,) [m]"""
    max_speed: float
    """speed limit [m/s]"""
    max_turn_rate: float
    """heading rate limit [rad/s]"""
    heading_gain: float
    """heading gain k_b [1/s]"""
    def velocity(self, x: ArrayLike) -> NDArray[np.float64]: ...
    def heading_rate(self, theta: float, velocity: ArrayLike) -> float: ...
    def step(self, x: ArrayLike, theta: float, dt: float) -> tuple[NDArray[np.float64], float, NDArray[np.float64], float]: ...

class LpvDS:
    """x_dot = sum_k gamma_k(x) (A_k x + b_k), b_k = -A_k x*, gamma_k the Gaussian posteriors.

    Stability (eq. 20): every A_k' P + P A_k negative definite; checked unless check_stability=False
    (ValueError naming the component and its largest eigenvalue otherwise)."""

    def __init__(self, priors: ArrayLike, mu: ArrayLike, sigma: ArrayLike, A: ArrayLike, attractor: ArrayLike,
                 P: ArrayLike | None = None, name: str = "", *, check_stability: bool = True,
                 starts: ArrayLike | None = None) -> None:
        """priors (K,) > 0 summing to 1 (1e-6); mu (K, M), one ROW per component; sigma (K, M, M) SPD;
        A (K, M, M); attractor (M,); P (M, M) SPD or None (identity); starts (n, M) demo start points."""
    @staticmethod
    def from_text_folder(path: _Path, *, check_stability: bool = True) -> LpvDS:
        """lpvDS-lib folder (dimensions = K then M, Priors, Mu, Sigma, A_k, attractor); priors normalised."""
    @staticmethod
    def from_ds_opt_yaml(path: _Path, *, check_stability: bool = True) -> LpvDS:
        """ds-opt YAML export (Sigma, A column-major; x0_all -> starts; dt); priors normalised."""
    @staticmethod
    def load(path: _Path, *, check_stability: bool = True, P: ArrayLike | None = None) -> LpvDS:
        """Folder -> text format; .yml/.yaml -> our format (has 'format') or ds-opt's (its optional P
        field read). P (M, M) SPD: the Lyapunov matrix the model was learned with, replacing the stored one."""
    def save(self, path: _Path) -> None:
        """Our YAML format, 17 significant digits (exact round trip through load)."""
    def export_text_folder(self, path: _Path) -> None:
        """lpvDS-lib text folder; priors * prior_scale; extra file P when P is not the identity."""
    def velocity(self, x: ArrayLike) -> NDArray[np.float64]:
        """(M,) -> (M,) or (N, M) -> (N, M)."""
    def posteriors(self, x: ArrayLike) -> NDArray[np.float64]:
        """(M,) -> (K,) or (N, M) -> (N, K); rows sum to 1."""
    def lyapunov(self, x: ArrayLike) -> float | NDArray[np.float64]:
        """Lyapunov function V(x) = (x - x*)' P (x - x*): (M,) -> float or (N, M) -> (N,)."""
    def lyapunov_derivative(self, x: ArrayLike) -> float | NDArray[np.float64]:
        """dV/dt = 2 (x - x*)' P f(x): (M,) -> float or (N, M) -> (N,)."""
    def rollout(self, x0: ArrayLike, dt: float = 0.01, max_steps: int = 10000,
                tolerance: float = 1e-3) -> NDArray[np.float64]:
        """Explicit Euler from x0 (M,): trajectory (n, M) including x0; stops when |x - x*| < tolerance.

        ValueError when the trajectory max_steps allow would exceed 256 MiB; runs without the GIL and
        checks for signals about every 20 ms (Ctrl-C raises KeyboardInterrupt)."""
    @property
    def M(self) -> int: ...
    @property
    def K(self) -> int: ...
    @property
    def name(self) -> str:
        """Free text naming the DS in error messages."""
    @property
    def priors(self) -> NDArray[np.float64]:
        """(K,)"""
    @property
    def mu(self) -> NDArray[np.float64]:
        """(K, M), one row per component"""
    @property
    def sigma(self) -> NDArray[np.float64]:
        """(K, M, M)"""
    @property
    def A(self) -> NDArray[np.float64]:
        """(K, M, M)"""
    @property
    def b(self) -> NDArray[np.float64]:
        """(K, M), b_k = -A_k x*"""
    @property
    def attractor(self) -> NDArray[np.float64]:
        """(M,)"""
    @property
    def P(self) -> NDArray[np.float64]:
        """(M, M)"""
    @property
    def stability_margins(self) -> NDArray[np.float64]:
        """(K,) largest eigenvalue of A_k' P + P A_k"""
    @property
    def stable(self) -> bool: ...
    @property
    def starts(self) -> NDArray[np.float64]:
        """(n, M) demonstration start points, n may be 0"""
    @property
    def prior_scale(self) -> float:
        """sum of the priors in the original file"""
    @property
    def dt(self) -> float:
        """demonstration sample time [s]; 0 = unknown"""
