#include "dshumanoid/ds/virtual_object_ds.hpp"

#include <cmath>
#include <stdexcept>

#include "dshumanoid/ds/quaternion_ds.hpp"
#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {
namespace {
void check_inputs(const Pose& v, const Pose& o, const Twist& t) {
  require_finite(v.x, "virtual object position");
  require_finite(v.q, "virtual object quaternion");
  require_finite(o.x, "object position");
  require_finite(o.q, "object quaternion");
  require_finite(t.v, "object linear velocity");
  require_finite(t.w, "object angular velocity");
  if (std::abs(o.q.norm() - 1.0) > 1e-6 || std::abs(v.q.norm() - 1.0) > 1e-6)
    throw std::invalid_argument("virtual object DS: quaternions must be unit (w, x, y, z)");
}
}  // namespace

VirtualObjectDs::VirtualObjectDs(const VirtualObjectParameters& parameters) : p_(parameters) {
  require_symmetric_negative_definite(p_.A_x, 3, "virtual object A_x (condition 15)");
  require_symmetric_negative_definite(p_.A_q, 3, "virtual object A_q (condition 15)");
}

Twist VirtualObjectDs::velocity(const Pose& virtual_object, const Pose& object, const Twist& object_twist) const {
  check_inputs(virtual_object, object, object_twist);
  Twist t;
  t.v = object_twist.v + p_.A_x * (virtual_object.x - object.x);
  t.w = object_twist.w + p_.A_q * orientation_error(virtual_object.q, object.q);
  return t;
}

Twist VirtualObjectDs::step(Pose& virtual_object, const Pose& object, const Twist& object_twist, double dt) const {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("virtual object DS: dt must be > 0");
  const Twist t = velocity(virtual_object, object, object_twist);
  integrate(virtual_object, t, dt);
  return t;
}

void VirtualObjectDs::integrate(Pose& pose, const Twist& twist, double dt) {
  pose.x += twist.v * dt;
  pose.q = quat_normalize(quat_integrate(pose.q, twist.w, dt));
}

}  // namespace dshumanoid
