#include "dshumanoid/ds/walk_ds.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {

double wrap_angle(double angle) {
  const double two_pi = 2.0 * M_PI;
  double a = std::fmod(angle + M_PI, two_pi);
  if (a < 0.0) a += two_pi;
  return a - M_PI;
}

WalkDs::WalkDs(const WalkDsParameters& parameters) : p_(parameters) {
  require_symmetric_negative_definite(p_.A, 2, "walk-DS A");
  require_finite(p_.target, "walk-DS target");
  auto positive = [](double v, const char* what) {
    if (!(v > 0.0) || std::isnan(v)) throw std::invalid_argument(std::string("walk-DS ") + what + " must be positive, got " + std::to_string(v));
  };
  positive(p_.heading_gain, "heading_gain");
  positive(p_.max_speed, "max_speed");
  positive(p_.max_turn_rate, "max_turn_rate");
  positive(p_.min_speed_for_heading, "min_speed_for_heading");
}

Eigen::Vector2d WalkDs::velocity(const Eigen::Vector2d& x) const {
  require_finite(x, "walk-DS state x");
  Eigen::Vector2d v = p_.A * (x - p_.target);
  const double speed = v.norm();
  if (speed > p_.max_speed) v *= p_.max_speed / speed;  // same direction: V = |x - x*|^2 still decreases
  return v;
}

double WalkDs::heading_rate(double theta, const Eigen::Vector2d& velocity) const {
  if (!std::isfinite(theta)) throw std::invalid_argument("walk-DS heading theta is not finite");
  require_finite(velocity, "walk-DS planar velocity");
  if (velocity.norm() < p_.min_speed_for_heading) return 0.0;
  const double w = -p_.heading_gain * wrap_angle(theta - std::atan2(velocity.y(), velocity.x()));
  return std::clamp(w, -p_.max_turn_rate, p_.max_turn_rate);
}

}  // namespace dshumanoid
