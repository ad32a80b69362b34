#pragma once
// Virtual-object DS (eq. 13): a replica of the real object that tracks its pose and velocity,
// globally asymptotically stable under conditions (15): A_xv, A_qv symmetric negative definite.

#include <Eigen/Core>

#include "dshumanoid/math/quaternion.hpp"

namespace dshumanoid {

/// Pose [m, (w,x,y,z)] and twist (linear [m/s] and angular [rad/s] velocity, world frame).
struct Pose {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  Quat q = Quat(1.0, 0.0, 0.0, 0.0);
};
struct Twist {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
};

struct VirtualObjectParameters {
  // Gains of the reference code (A_V = -2.5 I, orientation x3 = -7.5 I) [1/s].
  Eigen::Matrix3d A_x = -2.5 * Eigen::Matrix3d::Identity();
  Eigen::Matrix3d A_q = -7.5 * Eigen::Matrix3d::Identity();
};

/// The DS with its gains checked once (conditions 15); throws std::invalid_argument otherwise.
class VirtualObjectDs {
 public:
  explicit VirtualObjectDs(const VirtualObjectParameters& parameters = {});
  const VirtualObjectParameters& parameters() const { return p_; }

  /// Velocity of the virtual object (eq. 13) given its pose and the real object's pose and twist.
  Twist velocity(const Pose& virtual_object, const Pose& object, const Twist& object_twist) const;
  /// One step of length dt [s]: x += xdot dt, q = exp(w dt / 2) (x) q (eq. 26). Returns the twist used.
  Twist step(Pose& virtual_object, const Pose& object, const Twist& object_twist, double dt) const;
  /// The pose advanced by `twist` over dt [s]: x += v dt, q = exp(w dt / 2) (x) q (eq. 26).
  static void integrate(Pose& pose, const Twist& twist, double dt);

 private:
  VirtualObjectParameters p_;
};

}  // namespace dshumanoid
