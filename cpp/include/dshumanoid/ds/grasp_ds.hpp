#pragma once
// Grasp-DS of both hands (Section II-A): position (eq. 3, sync parameter tau_x(t), condition 5)
// and orientation (eq. 6, switch tau_q, conditions 8) toward grasp points on the virtual object,
// or toward the ideal standing posture (eqs. 11-12); desired poses integrated over dt (eq. 16).
// Hands are indexed 0 = left, 1 = right.

#include <Eigen/Core>
#include <array>

#include "dshumanoid/ds/virtual_object_ds.hpp"

namespace dshumanoid {

constexpr int kLeft = 0;
constexpr int kRight = 1;

/// The sync parameter tau_x(t) in [0, 1]: a critically damped second-order filter of the
/// reachability (target 1 when reachable, 0 otherwise). tau_x is then C1 in time whatever the
/// switching (tau_x_dot is the integral of a bounded acceleration), never overshoots a step from
/// rest, and is integrated exactly for any dt:
///   e = tau - target, e(t) = (e0 + (de0 + w e0) t) exp(-w t).
/// From rest, 0 -> 0.99 takes 6.64 / w [s].
struct SyncVariable {
  double tau = 0.0;      // tau_x [-]
  double tau_dot = 0.0;  // d tau_x / dt [1/s]
  /// Advances by dt [s] toward target in {0, 1} at natural frequency rate [1/s]; clamps to
  /// [0, 1] as a safeguard (not reached in practice: see the tests).
  void step(double target, double rate, double dt);
};

struct GraspDsParameters {
  // Reference code gains: hand position A = -0.5 I, orientation x3 = -1.5 I [1/s].
  std::array<Eigen::Matrix3d, 2> A_x{-0.5 * Eigen::Matrix3d::Identity(), -0.5 * Eigen::Matrix3d::Identity()};
  std::array<Eigen::Matrix3d, 2> A_q{-1.5 * Eigen::Matrix3d::Identity(), -1.5 * Eigen::Matrix3d::Identity()};
  double sync_rate = 4.0;  // natural frequency of tau_x [1/s]: 0 -> 0.99 in 1.66 s
};

/// What the grasp-DS tracks at one tick.
struct GraspTargets {
  std::array<Pose, 2> grasp;          // grasp points on the virtual object (x_v, q_v)
  std::array<Twist, 2> grasp_twist;   // their velocities (xdot_v, w_v)
  std::array<Pose, 2> standing;       // ideal standing posture of the hands (x*, q*)
  bool reachable = false;             // drives tau_x (smoothly) and tau_q (switch)
};

/// Mutable state: the desired hand poses being integrated and the sync variables.
struct GraspDsState {
  std::array<Pose, 2> hand;
  SyncVariable tau_x;
  int tau_q = 0;  // 0 or 1
};

class GraspDs {
 public:
  /// Checks conditions 5 and 8 (A symmetric negative definite); std::invalid_argument otherwise.
  explicit GraspDs(const GraspDsParameters& parameters = {});
  const GraspDsParameters& parameters() const { return p_; }

  /// Hand twists from eqs. 3 and 6 at the current tau_x, tau_x_dot, tau_q of `state`.
  std::array<Twist, 2> velocity(const GraspDsState& state, const GraspTargets& targets) const;
  /// One tick: tau_q <- reachable, twists at time t, hand poses integrated over dt (eq. 16),
  /// then tau_x advanced to t + dt. Returns the twists used.
  std::array<Twist, 2> step(GraspDsState& state, const GraspTargets& targets, double dt) const;

  /// Position DS of eq. 3 for one hand: xdot = a_dot + A (x - a), a = tau x_v + (1 - tau) x*.
  static Eigen::Vector3d position_velocity(const Eigen::Vector3d& x, const Eigen::Vector3d& x_v,
                                           const Eigen::Vector3d& xdot_v, const Eigen::Vector3d& x_star,
                                           double tau, double tau_dot, const Eigen::Matrix3d& A);
  /// Orientation DS of eq. 6 for one hand [rad/s].
  static Eigen::Vector3d orientation_velocity(const Quat& q, const Quat& q_v, const Eigen::Vector3d& w_v,
                                              const Quat& q_star, int tau_q, const Eigen::Matrix3d& A);

 private:
  GraspDsParameters p_;
};

/// Grasp points on a box-shaped virtual object.
struct BoxGraspParameters {
  Eigen::Vector3d size = Eigen::Vector3d(0.1, 0.1, 0.1);  // edge lengths along the object axes [m]
  double approach_offset = 0.05;  // extra face distance while approaching (reference: max_expansion) [m]
  double closing_rate = 5.0;      // decay rate of that offset while grasping (reference: 5 /s) [1/s]
  double axis_hysteresis = 0.1;   // |cos| margin before the grasp axis changes [-]
  // The hand frames go this far below the grasped faces' centres, along the face and across the
  // robot's forward axis (robot-specific: where the palm's contact patch sits relative to the hand
  // frame; the iCub's touches ~4 cm above it, at a 12 cm box's top edge with 0) [m]
  double hand_drop = 0.0;
  // The hand frames stay at least this far above the object's lowest point (its support), which
  // caps hand_drop (robot-specific: how far the hand reaches below its frame, plus a margin; the
  // iCub's reaches 3.3-3.7 cm: dropped 4 cm on a 8-12 cm box it pressed on the table, not the box) [m]
  double support_clearance = 0.0;
  // Orientation of each hand frame in its grasp frame (robot-specific). The grasp frame has z
  // along the inward face normal (into the object) and x along the object axis nearest to the
  // robot's forward direction.
  std::array<Eigen::Matrix3d, 2> grasp_R_hand{Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()};
};

struct BoxGraspState {
  int axis = -1;           // object axis (0, 1, 2) whose two faces are grasped; -1: not chosen yet
  double expansion = 1.0;  // 1 = full approach offset, 0 = on the faces
};

struct GraspPoints {
  std::array<Pose, 2> pose;
  std::array<Twist, 2> twist;
  int axis = 0;
};

/// Grasp poses and velocities on the two faces of the box axis best aligned with the line
/// between the hands (right -> left hand), advancing the approach offset by dt while `closing`.
/// forward: the robot's forward direction in world (picks the grasp frame x axis).
GraspPoints box_grasp_points(const BoxGraspParameters& parameters, BoxGraspState& state,
                             const Pose& virtual_object, const Twist& virtual_object_twist,
                             const Eigen::Vector3d& left_hand, const Eigen::Vector3d& right_hand,
                             const Eigen::Vector3d& forward, bool closing, double dt);

}  // namespace dshumanoid
