"""Dynamical-system motion generators (C++ in dshumanoid._core.ds) and rollout helpers.

Grasp-DS (eqs. 3, 6), virtual-object DS (eq. 13), the two combined as the controller runs them
(CoordinatedGrasp), walk-DS and LPV-DS (eq. 19). Every DS checks its stability conditions when built. Quaternions (w, x, y, z); hands: row 0 left, 1 right.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ._core import ds as _core_ds
from ._core.ds import BoxGraspParameters, CoordinatedGrasp, CoordinatedGraspState, GraspDs, VirtualObjectDs, WalkDs
from ._public import public_dir as _public_dir
from ._public import reexport as _reexport

__all__ = _reexport(_core_ds, __name__) + ["grasp_rollout", "rollout", "walk_rollout"]
__dir__ = _public_dir(__all__)


def rollout(velocity: Callable[[np.ndarray], np.ndarray], x0, *, dt: float = 0.01, max_steps: int = 10_000,
            attractor=None, tolerance: float = 1e-3) -> np.ndarray:
    """Explicit-Euler rollout of x_dot = velocity(x) from x0 (M,); stops within `tolerance` [state
    units] of `attractor` when given. Returns the trajectory (n, M) including x0."""
    x = np.asarray(x0, dtype=float).copy()
    if not np.all(np.isfinite(x)):
        raise ValueError(f"rollout: x0 = {x} is not finite")
    path = [x.copy()]
    for _ in range(max_steps):
        if attractor is not None and np.linalg.norm(x - attractor) < tolerance:
            break
        x = x + dt * np.asarray(velocity(x))
        path.append(x.copy())
    return np.array(path)


def walk_rollout(walk: WalkDs, x0, theta0: float, *, dt: float = 0.01, duration: float = 20.0) -> dict:
    """Planar walk-DS rollout: dict of t (n,), x (n, 2) [m], theta (n,) [rad], speed (n,) [m/s]."""
    n = int(round(duration / dt))
    x, theta = np.asarray(x0, dtype=float), float(theta0)
    xs, thetas, speeds = [x], [theta], [0.0]
    for _ in range(n):
        x, theta, v, _ = walk.step(x, theta, dt)
        xs.append(x)
        thetas.append(theta)
        speeds.append(float(np.linalg.norm(v)))
    return {"t": np.arange(n + 1) * dt, "x": np.array(xs), "theta": np.array(thetas), "speed": np.array(speeds)}


def grasp_rollout(object_motion: Callable[[float], tuple], *, box: BoxGraspParameters, hands0: tuple, standing: tuple,
                  reachable: Callable[[float], bool] | bool = True, grasp_ds: GraspDs | None = None,
                  virtual_object_ds: VirtualObjectDs | None = None, forward=(1.0, 0.0, 0.0),
                  dt: float = 0.005, duration: float = 6.0) -> dict:
    """Both hands reaching a (possibly moving) box through the virtual object (eqs. 3, 6, 13, 16), stepped
    by CoordinatedGrasp: the controller's implementation.

    object_motion(t) -> (x_o (3,), q_o (4,), v_o (3,), w_o (3,)) of the real object.
    hands0 / standing: (positions (2, 3), quaternions (2, 4)) of the hands at t = 0 and of the
    ideal standing posture. reachable: bool or function of t. Each grasp (the first reachable tick)
    starts the virtual object at the mid-point of the hands with the object's orientation (the
    paper's replica); eq. 13 drives it while reachable, else it stays put. The grasp offset closes once
    tau_x > 0.9. Returns arrays over time (row i: the state at t = i dt, the grasp points and the
    virtual object that step used): t, object (n, 3), object_quaternions (n, 4), virtual (n, 3),
    virtual_quaternions (n, 4), hands (n, 2, 3), hand_quaternions (n, 2, 4), grasp (n, 2, 3),
    grasp_quaternions (n, 2, 4), tau_x, tau_q (n,).
    """
    grasp = CoordinatedGrasp(box, grasp_ds=grasp_ds, virtual_object_ds=virtual_object_ds)
    hands_x, hands_q = (np.asarray(a, dtype=float) for a in hands0)
    stand_x, stand_q = (np.asarray(a, dtype=float) for a in standing)
    forward = np.asarray(forward, dtype=float)
    _, q_o, _, _ = object_motion(0.0)
    state = CoordinatedGraspState(hands_x, hands_q, np.asarray(q_o, dtype=float))
    log = {k: [] for k in ("t", "object", "object_quaternions", "virtual", "virtual_quaternions", "hands",
                           "hand_quaternions", "grasp", "grasp_quaternions", "tau_x", "tau_q")}
    for i in range(int(round(duration / dt)) + 1):
        t = i * dt
        x_o, q_o, v_o, w_o = object_motion(t)
        is_reachable = reachable(t) if callable(reachable) else bool(reachable)
        ds = state.ds
        g = grasp.step(state, x_o, q_o, v_o, w_o, stand_x, stand_q, is_reachable, is_reachable and ds.tau_x > 0.9,
                       forward, dt)
        for key, value in (("t", t), ("object", x_o), ("object_quaternions", q_o), ("virtual", g["virtual_position"]),
                           ("virtual_quaternions", g["virtual_quaternion"]), ("hands", ds.positions),
                           ("hand_quaternions", ds.quaternions), ("grasp", g["positions"]),
                           ("grasp_quaternions", g["quaternions"]), ("tau_x", ds.tau_x), ("tau_q", ds.tau_q)):
            log[key].append(np.array(value, dtype=float))
    return {k: np.array(v) for k, v in log.items()}
