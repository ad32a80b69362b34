#pragma once
// Force-tracking compliant grasp (eq. 18): the desired hand positions are shifted by
// k_F (F_d - F_m) dt, with the desired squeeze F_d = (x_mid - x_d)/|x_mid - x_d| (1 - g(t)) F_max
// pointing from each hand toward the mid-point of the hands, g(t) = g(t - dt)(1 - k_G dt), g(0) = 1
// (times ForceTrackingState::force_scale, 1 unless a slip raised it).

#include <Eigen/Core>
#include <array>

namespace dshumanoid {

struct ForceTrackingParameters {
  double k_F = 0.005;    // force-tracking gain [m/(N s)]: 0.1 m per 20 N as the reference's compliance, per s
  double F_max = 15.0;   // maximum desired grasp force [N] (reference: 10-20 N by object)
  double k_G = 2.0;      // decay rate of g(t) [1/s]: the squeeze builds up in ~ 2 / k_G s
  double max_offset = 0.2;  // bound on the accumulated shift of each hand [m] (reference: +-0.2 m)
};

struct ForceTrackingState {
  double g = 1.0;                                            // g(t)
  double force_scale = 1.0;  // F_d = ... F_max force_scale: raised above 1 when the object slips
  std::array<Eigen::Vector3d, 2> offset{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // accumulated shift [m]
  std::array<Eigen::Vector3d, 2> desired_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // F_d [N]
};

class ForceTracking {
 public:
  explicit ForceTracking(const ForceTrackingParameters& parameters = {});
  const ForceTrackingParameters& parameters() const { return p_; }
  /// Resets g to 1 and the offsets to zero (at the start of a grasp).
  void reset(ForceTrackingState& state) const;
  /// One tick: F_d from the desired hand positions, g advanced, the offset of each hand moved by
  /// k_F (F_d - F_m) dt, with F_m the measured force the hand applies to the object (the wrist
  /// sensor's reading negated), world frame [N]. The shift accumulates (an integrator), so the
  /// squeeze settles at F_d without steady-state error. Returns the targets x~_d = desired + offset.
  std::array<Eigen::Vector3d, 2> step(ForceTrackingState& state, const std::array<Eigen::Vector3d, 2>& desired,
                                      const std::array<Eigen::Vector3d, 2>& measured_force, double dt) const;

 private:
  ForceTrackingParameters p_;
};

}  // namespace dshumanoid
