"""Virtual-object DS (eqs. 13-15) and walk-DS."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import dshumanoid as dsh
from dshumanoid.ds import VirtualObjectDs, WalkDs


def unit_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rotation_distance(q1, q2):
    return (Rotation.from_quat(q1[[1, 2, 3, 0]]) * Rotation.from_quat(q2[[1, 2, 3, 0]]).inv()).magnitude()


def test_virtual_object_converges_to_an_object_moving_at_constant_twist(rng):
    """eq. 14: |x_v - x_o|, |log(q_v q_o^-1)|, |v_v - v_o| and |w_v - w_o| -> 0."""
    ds = VirtualObjectDs()
    v_o, w_o = np.array([0.1, -0.05, 0.02]), np.array([0.0, 0.3, -0.2])
    dt = 0.002
    for start in range(20):
        x_o, q_o = rng.normal(size=3), unit_quaternions(rng, 1)[0]
        x_v, q_v = rng.normal(size=3), unit_quaternions(rng, 1)[0]
        errors = []
        for i in range(3000):
            v_v, w_v = ds.velocity(x_v, q_v, x_o, q_o, v_o, w_o)
            x_v, q_v = ds.step(x_v, q_v, x_o, q_o, v_o, w_o, dt)
            x_o, q_o = x_o + v_o * dt, dsh.quat_integrate(q_o, w_o, dt)
            errors.append(np.linalg.norm(x_v - x_o))
        assert np.linalg.norm(x_v - x_o) < 1e-5
        assert rotation_distance(q_v, q_o) < 1e-5
        v_v, w_v = ds.velocity(x_v, q_v, x_o, q_o, v_o, w_o)
        np.testing.assert_allclose(v_v, v_o, atol=1e-4)
        np.testing.assert_allclose(w_v, w_o, atol=1e-4)
        assert np.all(np.diff(errors) <= 1e-12)  # V = |x_v - x_o|^2 / 2 non-increasing (Theorem 2)


def test_virtual_object_refuses_unstable_gains():
    with pytest.raises(ValueError, match="A_x.*negative definite.*0.5"):
        VirtualObjectDs(A_x=np.diag([-1.0, -1.0, 0.5]))
    with pytest.raises(ValueError, match="A_q.*symmetric"):
        VirtualObjectDs(A_q=np.array([[-1.0, 1.0, 0], [0, -1.0, 0], [0, 0, -1.0]]))
    with pytest.raises(ValueError, match="object quaternion"):
        VirtualObjectDs().velocity(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([np.nan, 0, 0, 0]),
                                   np.zeros(3), np.zeros(3))


def test_walk_ds_converges_from_1000_starts_with_a_decreasing_lyapunov_function(rng):
    A = np.array([[-1.0, 0.3], [0.3, -0.5]])
    target = np.array([2.0, -1.0])
    ds = WalkDs(A=A, target=target, max_speed=0.3)
    X = rng.uniform(-5, 5, (1000, 2))
    V = np.sum((X - target) ** 2, axis=1)
    for _ in range(6000):
        Xdot = ds.velocity(X)
        assert np.all(np.linalg.norm(Xdot, axis=1) <= 0.3 + 1e-12)  # speed saturation
        X = X + 0.01 * Xdot
        V_new = np.sum((X - target) ** 2, axis=1)
        assert np.all(V_new <= V + 1e-15)
        V = V_new
    assert np.max(np.linalg.norm(X - target, axis=1)) < 1e-3


def test_walk_heading_turns_toward_the_motion_through_the_shorter_side():
    ds = WalkDs(heading_gain=2.0, max_turn_rate=1.0)
    v = np.array([0.0, 0.2])  # moving along +y: desired heading pi/2
    assert ds.heading_rate(np.pi / 2, v) == pytest.approx(0.0)
    assert ds.heading_rate(np.pi / 2 - 0.1, v) == pytest.approx(0.2)
    # at theta = -3 the shorter way to pi/2 is negative through -pi: wrapped difference
    assert ds.heading_rate(-3.0, v) < 0 and ds.heading_rate(-3.0 + 2 * np.pi, v) == pytest.approx(ds.heading_rate(-3.0, v))
    assert ds.heading_rate(-np.pi / 2 + 0.01, v) == pytest.approx(1.0)  # saturated, counter-clockwise is shorter
    assert ds.heading_rate(1.0, np.zeros(2)) == 0.0  # no motion: heading held


def test_walk_rollout_heads_along_the_flow_and_stops_at_the_target():
    ds = WalkDs(target=np.array([3.0, 1.0]))
    r = dsh.ds.walk_rollout(ds, [0.0, 0.0], np.pi, dt=0.01, duration=30.0)
    np.testing.assert_allclose(r["x"][-1], [3.0, 1.0], atol=1e-3)
    mid = len(r["t"]) // 4
    direction = np.arctan2(*(r["x"][mid + 1] - r["x"][mid])[::-1])
    assert abs(dsh.ds.wrap_angle(r["theta"][mid] - direction)) < 0.05


@pytest.mark.parametrize("angle", [0.0, 3.5, -3.5, 10.0, -7.0, np.pi, -np.pi])
def test_wrap_angle(angle):
    w = dsh.ds.wrap_angle(angle)
    assert -np.pi <= w < np.pi and np.isclose(np.cos(w), np.cos(angle)) and np.isclose(np.sin(w), np.sin(angle))


def test_walk_ds_bad_input():
    with pytest.raises(ValueError, match="negative definite"):
        WalkDs(A=np.eye(2))
    with pytest.raises(ValueError, match="max_speed must be positive"):
        WalkDs(max_speed=0.0)
    with pytest.raises(ValueError, match=r"shape \(2,\) or \(N, 2\)"):
        WalkDs().velocity(np.zeros(3))
    with pytest.raises(ValueError, match=r"walk-DS state x: entry \(0, 0\) is nan"):
        WalkDs().velocity(np.array([np.nan, 0.0]))
