# Unit quaternions (w, x, y, z), appendix A eqs. 21-26. Shapes: quaternion (4,), vectors (3,).
import numpy as np
from numpy.typing import ArrayLike, NDArray

def quat_identity() -> NDArray[np.float64]: ...
def quat_multiply(q1: ArrayLike, q2: ArrayLike) -> NDArray[np.float64]: ...
def quat_conjugate(q: ArrayLike) -> NDArray[np.float64]: ...
def quat_normalize(q: ArrayLike) -> NDArray[np.float64]: ...
def quat_log(q: ArrayLike) -> NDArray[np.float64]:
    """Half rotation vector [rad] (eq. 24); 0 for (1,0,0,0) and (-1,0,0,0)."""
def quat_exp(r: ArrayLike) -> NDArray[np.float64]:
    """(cos|r|, sin|r| r/|r|) (eq. 26)."""
def quat_angular_velocity(q1: ArrayLike, q2: ArrayLike, dt: float, shortest_path: bool = False) -> NDArray[np.float64]:
    """World angular velocity [rad/s] rotating q2 onto q1 in dt [s]."""
def quat_integrate(q: ArrayLike, w: ArrayLike, dt: float) -> NDArray[np.float64]:
    """exp(w dt/2) (x) q."""
def quat_to_matrix(q: ArrayLike) -> NDArray[np.float64]: ...
def quat_from_matrix(R: ArrayLike) -> NDArray[np.float64]: ...
def rotation_log(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector [rad], angle in [0, pi]."""
