#pragma once
// Unit-quaternion math of the paper's appendix A (eqs. 21-26).
//
// CONVENTION (the one place it is stated; C++, Python and files all follow it):
//   a quaternion is a 4-vector q = (w, x, y, z) = (s, u) with scalar part s = q[0] first,
//   q = [cos(theta/2), sin(theta/2) n] for a rotation of theta [rad] about the unit axis n (eq. 21).
// Eigen::Quaterniond::coeffs() is (x, y, z, w): convert only through to_eigen()/from_eigen().
// Angular velocities are expressed in the world (fixed) frame: q(t+dt) = exp(w dt/2) (x) q(t).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dshumanoid {

using Quat = Eigen::Vector4d;  // (w, x, y, z)

/// Identity rotation (1, 0, 0, 0).
Quat quat_identity();
/// Hamilton product q1 (x) q2 (eq. 22).
Quat quat_multiply(const Quat& q1, const Quat& q2);
/// Conjugate (s, -u); the inverse of a unit quaternion.
Quat quat_conjugate(const Quat& q);
/// q / |q|; throws std::invalid_argument when |q| is zero or not finite.
Quat quat_normalize(const Quat& q);

/// Geometric logarithm of eq. 24: arccos(s) u/|u| (half the rotation vector, |log q| in [0, pi]),
/// and 0 when vec(q) = 0, which covers the identity and its antipode (-1, 0, 0, 0).
/// Evaluated as atan2(|u|, s) u/|u| for accuracy near s = +-1. Input must be unit.
Eigen::Vector3d quat_log(const Quat& q);
/// Exponential of eq. 26: (cos|r|, sin|r| r/|r|), and (1, 0, 0, 0) for r = 0.
/// With |r| <= pi it inverts quat_log: quat_exp(quat_log(q)) == q for every unit q except the
/// antipode (-1,0,0,0), which maps to the identity (the same rotation).
Quat quat_exp(const Eigen::Vector3d& r);

/// Angular velocity [rad/s] (world frame) that rotates q2 onto q1 in dt [s]:
/// w = 2 log(q1 (x) conj(q2)) / dt (appendix A). Like the paper it does not pick the shorter of
/// q1 and -q1; pass shortest_path = true to rotate by at most pi.
Eigen::Vector3d quat_angular_velocity(const Quat& q1, const Quat& q2, double dt,
                                      bool shortest_path = false);
/// q(t + dt) = exp(w dt / 2) (x) q(t) for a world-frame angular velocity w [rad/s] (eq. 26).
Quat quat_integrate(const Quat& q, const Eigen::Vector3d& w, double dt);

/// Rotation matrix of a unit quaternion.
Eigen::Matrix3d quat_to_matrix(const Quat& q);
/// Unit quaternion (w >= 0) of a rotation matrix.
Quat quat_from_matrix(const Eigen::Matrix3d& R);
/// Conversions to/from Eigen's quaternion (whose coeffs() are x, y, z, w).
Eigen::Quaterniond to_eigen(const Quat& q);
Quat from_eigen(const Eigen::Quaterniond& q);

/// Skew-symmetric matrix S(u) with S(u) v = u x v.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& u) {
  Eigen::Matrix3d S;
  S << 0.0, -u.z(), u.y(), u.z(), 0.0, -u.x(), -u.y(), u.x(), 0.0;
  return S;
}

/// Rotation vector [rad] (axis * angle, angle in [0, pi]) of a rotation matrix; used to measure
/// orientation errors.
Eigen::Vector3d rotation_log(const Eigen::Matrix3d& R);

/// Inverse of the right Jacobian of SO(3) at the rotation vector phi [rad]:
/// log(exp(phi) exp(eps)) = phi + Jr^-1(phi) eps + O(eps^2). The left one is Jr^-1(-phi)
/// (log(exp(eps) exp(phi)) = phi + Jr^-1(-phi) eps). Exact orientation-task Jacobians use it.
Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& phi);

}  // namespace dshumanoid
