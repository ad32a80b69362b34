#pragma once
// Walk-DS on the ground plane (Section III): a linear DS for the CoM position,
// x_dot = A_w (x - x*) saturated at v_max, and the heading rate
// w = -k_b wrap(theta - atan2(f_w(x))), saturated at w_max, that turns the robot toward its
// direction of motion. The heading law takes any planar velocity, so a learned LPV-DS can
// replace the linear one.

#include <Eigen/Core>

namespace dshumanoid {

/// Wraps an angle to [-pi, pi) [rad].
double wrap_angle(double angle);

struct WalkDsParameters {
  Eigen::Matrix2d A = -1.0 * Eigen::Matrix2d::Identity();  // [1/s], symmetric negative definite
  Eigen::Vector2d target = Eigen::Vector2d::Zero();        // x* [m]
  double heading_gain = 2.0;   // k_b [1/s]
  double max_speed = 0.3;      // [m/s], reference simulation limit
  double max_turn_rate = 1.0;  // [rad/s], reference simulation limit
  double min_speed_for_heading = 1e-3;  // below it the heading is held [m/s]
};

class WalkDs {
 public:
  /// Checks A symmetric negative definite and positive gains/limits.
  explicit WalkDs(const WalkDsParameters& parameters = {});
  const WalkDsParameters& parameters() const { return p_; }
  /// Saturated planar velocity [m/s].
  Eigen::Vector2d velocity(const Eigen::Vector2d& x) const;
  /// Heading rate [rad/s] toward the direction of a planar velocity.
  double heading_rate(double theta, const Eigen::Vector2d& velocity) const;

 private:
  WalkDsParameters p_;
};

}  // namespace dshumanoid
