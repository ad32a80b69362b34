#include "dshumanoid/math/quaternion.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dshumanoid {

Quat quat_identity() { return Quat(1.0, 0.0, 0.0, 0.0); }

Quat quat_multiply(const Quat& q1, const Quat& q2) {
  const double s1 = q1[0], s2 = q2[0];
  const Eigen::Vector3d u1 = q1.tail<3>(), u2 = q2.tail<3>();
  Quat out;
  out[0] = s1 * s2 - u1.dot(u2);
  out.tail<3>() = s1 * u2 + s2 * u1 + u1.cross(u2);
  return out;
}

Quat quat_conjugate(const Quat& q) { return Quat(q[0], -q[1], -q[2], -q[3]); }

Quat quat_normalize(const Quat& q) {
  const double n = q.norm();
  if (!std::isfinite(n) || n == 0.0) {
    std::ostringstream msg;
    msg << "quat_normalize: cannot normalise quaternion (" << q.transpose() << ") of norm " << n;
    throw std::invalid_argument(msg.str());
  }
  return q / n;
}

Eigen::Vector3d quat_log(const Quat& q) {
  const Eigen::Vector3d u = q.tail<3>();
  const double n = u.norm();
  if (n == 0.0) return Eigen::Vector3d::Zero();  // eq. 24, "otherwise" branch
  // atan2(|u|, s) equals arccos(s) for a unit q, without arccos' loss of precision at s = +-1.
  const double angle = std::atan2(n, q[0]);
  return (angle / n) * u;
}

Quat quat_exp(const Eigen::Vector3d& r) {
  const double n = std::hypot(r.x(), r.y(), r.z());  // no overflow of the squares for |r| near 1e308
  if (n == 0.0) return quat_identity();
  // sin(n)/n by its series below 1e-4 keeps full precision for tiny rotations.
  const double sinc = n < 1e-4 ? 1.0 - n * n / 6.0 : std::sin(n) / n;
  Quat q;
  q[0] = std::cos(n);
  q.tail<3>() = sinc * r;
  return q;
}

Eigen::Vector3d quat_angular_velocity(const Quat& q1, const Quat& q2, double dt,
                                      bool shortest_path) {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    std::ostringstream msg;
    msg << "quat_angular_velocity: dt must be positive and finite, got " << dt;
    throw std::invalid_argument(msg.str());
  }
  Quat dq = quat_multiply(q1, quat_conjugate(q2));
  if (shortest_path && dq[0] < 0.0) dq = -dq;
  return 2.0 * quat_log(dq) / dt;
}

Quat quat_integrate(const Quat& q, const Eigen::Vector3d& w, double dt) {
  return quat_multiply(quat_exp(w * (0.5 * dt)), q);
}

Eigen::Matrix3d quat_to_matrix(const Quat& q) { return to_eigen(q).toRotationMatrix(); }

Quat quat_from_matrix(const Eigen::Matrix3d& R) {
  Quat q = from_eigen(Eigen::Quaterniond(R));
  if (q[0] < 0.0) q = -q;
  return q;
}

Eigen::Quaterniond to_eigen(const Quat& q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]); }

Quat from_eigen(const Eigen::Quaterniond& q) { return Quat(q.w(), q.x(), q.y(), q.z()); }

Eigen::Vector3d rotation_log(const Eigen::Matrix3d& R) {
  return 2.0 * quat_log(quat_from_matrix(R));
}

Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d S = skew(phi);
  // c(theta) = 1/theta^2 - (1 + cos theta) / (2 theta sin theta); its series below 1e-4 rad;
  // held at its 3 rad value above 3 rad, where it grows without bound (singular at pi).
  const double t = std::min(theta, 3.0);
  const double c = t < 1e-4 ? 1.0 / 12.0 + t * t / 720.0 : 1.0 / (t * t) - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  return Eigen::Matrix3d::Identity() + 0.5 * S + c * S * S;
}

}  // namespace dshumanoid
