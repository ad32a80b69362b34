"""Quaternion math (appendix A) against scipy's Rotation; order (w, x, y, z)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import dshumanoid as dsh


def unit_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def wxyz_to_scipy(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def test_matrix_agrees_with_scipy(rng):
    for q in unit_quaternions(rng, 500):
        np.testing.assert_allclose(dsh.quat_to_matrix(q), wxyz_to_scipy(q).as_matrix(), atol=1e-14)


def test_product_is_rotation_composition(rng):
    Q = unit_quaternions(rng, 1000)
    for a, b in zip(Q[::2], Q[1::2]):
        ab = dsh.quat_multiply(a, b)
        expected = (wxyz_to_scipy(a) * wxyz_to_scipy(b)).as_matrix()
        np.testing.assert_allclose(dsh.quat_to_matrix(ab), expected, atol=1e-14)


def test_log_is_half_rotation_vector(rng):
    for q in unit_quaternions(rng, 1000):
        q = q if q[0] >= 0 else -q  # scipy's rotvec has angle <= pi, our log of w < 0 goes the long way
        np.testing.assert_allclose(2.0 * dsh.quat_log(q), wxyz_to_scipy(q).as_rotvec(), atol=1e-13)


def test_log_of_negative_scalar_quaternion_takes_the_long_way(rng):
    # eq. 24: arccos(s) in [0, pi], so |log q| > pi/2 for s < 0 (rotation angle > pi).
    for q in unit_quaternions(rng, 200):
        q = q if q[0] < 0 else -q
        r = dsh.quat_log(q)
        assert np.linalg.norm(r) == pytest.approx(np.arccos(q[0]), abs=1e-12)
        np.testing.assert_allclose(dsh.quat_exp(r), q, atol=1e-14)


def test_exp_log_roundtrip_including_near_identity_and_half_turn(rng):
    qs = list(unit_quaternions(rng, 10_000))
    for eps in (0.0, 1e-15, 1e-12, 1e-10, 1e-8):
        for axis in unit_quaternions(rng, 20)[:, 1:]:
            axis = axis / np.linalg.norm(axis)
            for angle in (eps, np.pi - eps, np.pi + eps, 2 * np.pi - eps):
                qs.append(np.r_[np.cos(angle / 2), np.sin(angle / 2) * axis])
    for q in qs:
        np.testing.assert_allclose(dsh.quat_exp(dsh.quat_log(q)), q, atol=1e-13)


def test_identity_and_antipode_have_zero_log():
    np.testing.assert_array_equal(dsh.quat_log(np.array([1.0, 0, 0, 0])), np.zeros(3))
    np.testing.assert_array_equal(dsh.quat_log(np.array([-1.0, 0, 0, 0])), np.zeros(3))
    np.testing.assert_array_equal(dsh.quat_exp(np.zeros(3)), [1.0, 0, 0, 0])


def test_integration_matches_scipy_world_frame_rotation(rng):
    q0 = unit_quaternions(rng, 1)[0]
    w = rng.normal(size=3)
    dt = 0.01
    q = q0
    for _ in range(100):
        q = dsh.quat_integrate(q, w, dt)
    expected = Rotation.from_rotvec(w * 100 * dt) * wxyz_to_scipy(q0)
    np.testing.assert_allclose(dsh.quat_to_matrix(q), expected.as_matrix(), atol=1e-12)


def test_angular_velocity_inverts_integration(rng):
    Q = unit_quaternions(rng, 400)
    for q1, q2 in zip(Q[::2], Q[1::2]):
        for shortest in (False, True):
            w = dsh.quat_angular_velocity(q1, q2, 0.1, shortest_path=shortest)
            q = dsh.quat_integrate(q2, w, 0.1)
            assert min(np.abs(q - q1).max(), np.abs(q + q1).max()) < 1e-12
            if shortest:
                assert np.linalg.norm(w) * 0.1 <= np.pi + 1e-12


@pytest.mark.parametrize("bad", [[1.0, 1.0, 0.0, 0.0], [np.nan, 0, 0, 1.0], [0.0, 0.0, 0.0, 0.0]])
def test_non_unit_quaternion_is_rejected_with_its_value(bad):
    with pytest.raises(ValueError, match="unit quaternion"):
        dsh.quat_log(np.array(bad))


def test_normalize_rejects_zero_and_bad_dt():
    with pytest.raises(ValueError, match="norm"):
        dsh.quat_normalize(np.zeros(4))
    with pytest.raises(ValueError, match="dt"):
        dsh.quat_angular_velocity(np.array([1.0, 0, 0, 0]), np.array([1.0, 0, 0, 0]), 0.0)


@pytest.mark.parametrize("R", [2 * np.eye(3), np.zeros((3, 3)), -np.eye(3), np.diag([1.0, 1.0, np.nan]),
                               np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]])])
def test_matrix_helpers_refuse_a_non_rotation(R):
    """quat_from_matrix gave a non-unit quaternion and rotation_log(0) gave [pi, 0, 0] (issue 11)."""
    for f in (dsh.quat_from_matrix, dsh.rotation_log):
        with pytest.raises(ValueError, match=r"R must be a rotation matrix \(R\^T R = I, det R = \+1\)"):
            f(R)


def test_matrix_helpers_accept_rotations(rng):
    for _ in range(20):
        R = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
        q = dsh.quat_from_matrix(R)
        assert abs(np.linalg.norm(q) - 1) < 1e-12
        np.testing.assert_allclose(dsh.quat_to_matrix(q), R, atol=1e-12)
