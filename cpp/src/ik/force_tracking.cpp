#include "dshumanoid/ik/force_tracking.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {

ForceTracking::ForceTracking(const ForceTrackingParameters& parameters) : p_(parameters) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("force tracking: ") + name + " must be positive and finite, got " + std::to_string(v));
  };
  positive(p_.k_F, "k_F");
  positive(p_.F_max, "F_max");
  positive(p_.k_G, "k_G");
  positive(p_.max_offset, "max_offset");
}

void ForceTracking::reset(ForceTrackingState& state) const { state = ForceTrackingState{}; }

std::array<Eigen::Vector3d, 2> ForceTracking::step(ForceTrackingState& state, const std::array<Eigen::Vector3d, 2>& desired,
                                                   const std::array<Eigen::Vector3d, 2>& measured_force, double dt) const {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("force tracking: dt must be positive");
  for (int h = 0; h < 2; ++h) {
    const char* hand = h == 0 ? " of the left hand" : " of the right hand";
    require_finite(desired[h], "force tracking: desired position", hand);
    require_finite(measured_force[h], "force tracking: measured force", hand);
  }
  const Eigen::Vector3d mid = 0.5 * (desired[0] + desired[1]);
  std::array<Eigen::Vector3d, 2> out;
  for (int h = 0; h < 2; ++h) {
    const Eigen::Vector3d to_mid = mid - desired[h];
    const double distance = to_mid.norm();
    state.desired_force[h] = distance > 1e-9 ? Eigen::Vector3d(to_mid / distance * (1.0 - state.g) * p_.F_max * state.force_scale)
                                             : Eigen::Vector3d::Zero();
    state.offset[h] += p_.k_F * (state.desired_force[h] - measured_force[h]) * dt;
    const double n = state.offset[h].norm();
    if (n > p_.max_offset) state.offset[h] *= p_.max_offset / n;
    out[h] = desired[h] + state.offset[h];
  }
  state.g *= std::max(0.0, 1.0 - p_.k_G * dt);
  return out;
}

}  // namespace dshumanoid
