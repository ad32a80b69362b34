#include "dshumanoid/ds/quaternion_ds.hpp"

namespace dshumanoid {

Quat nearest_sign(const Quat& q, const Quat& q_target) {
  return q.dot(q_target) < 0.0 ? Quat(-q_target) : q_target;
}

Eigen::Vector3d orientation_error(const Quat& q, const Quat& q_target) {
  // scalar(q (x) conj(q_t)) = q . q_t, so the sign choice is the dot product's.
  const Quat dq = quat_multiply(q, quat_conjugate(nearest_sign(q, q_target)));
  return dq.tail<3>();
}

double orientation_lyapunov(const Quat& q, const Quat& q_target) {
  return (nearest_sign(q, q_target) - q).squaredNorm();
}

}  // namespace dshumanoid
