#pragma once
// The coordinated two-hand grasp of Section II-A as one step: the virtual object (eq. 13), the
// grasp points on it (a box), the grasp-DS of both hands (eqs. 3, 6, 16). One implementation for
// the controller's grasp behaviour and the Python rollout (dshumanoid.ds.grasp_rollout).
//
// The virtual object is the paper's replica of the object centred at the mid-point between the
// hands: a grasp (the first reachable tick) starts it at the desired hands' midpoint with the
// object's orientation, and eq. 13 drives it from there toward the object with the object's
// linear and angular velocity; while the object is not reachable it stays where it is. tau_x
// rises while reachable and falls at once when not; tau_q switches with it (eq. 6).
#include <Eigen/Core>
#include <array>

#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ds/virtual_object_ds.hpp"

namespace dshumanoid {

/// Mutable state of the coordinated grasp.
struct CoordinatedGraspState {
  Pose virtual_object;    // x_v, q_v
  bool tracking = false;  // eq. 13 drives the virtual object (the object was reachable at the last step)
  BoxGraspState box;      // grasp axis and approach offset
  GraspDsState ds;        // desired hands (eq. 16), tau_x, tau_q
};

/// What one step tracks.
struct CoordinatedGraspInput {
  Pose object;                   // the pose the virtual object tracks (the object, or e.g. a lifted pose)
  Twist object_twist;            // its linear and angular velocity (world) [m/s, rad/s]
  std::array<Pose, 2> standing;  // the hands' ideal standing poses (x*, q*)
  Eigen::Vector3d forward = Eigen::Vector3d::UnitX();  // the robot's forward direction (grasp frame x)
  bool reachable = false;        // tau_x -> 1, tau_q = 1, eq. 13 on; else tau_x -> 0, tau_q = 0, the virtual object still
  bool closing = false;          // the approach offset closes (else it opens)
};

/// What one step used and produced.
struct CoordinatedGraspOutput {
  Pose virtual_object;              // the virtual object the grasp points are on (start of the step)
  Twist virtual_twist;              // its velocity (eq. 13; zero while the object is unreachable)
  GraspPoints points;               // grasp poses and velocities on it
  std::array<Twist, 2> hand_twist;  // the desired hands' velocities (eqs. 3, 6)
};

class CoordinatedGrasp {
 public:
  /// Checks the gains (conditions 5, 8, 15) and the box; std::invalid_argument naming the one that fails.
  CoordinatedGrasp(const VirtualObjectParameters& virtual_object = {}, const GraspDsParameters& grasp_ds = {},
                   const BoxGraspParameters& box = {});
  const VirtualObjectDs& virtual_object_ds() const { return vo_; }
  const GraspDs& grasp_ds() const { return ds_; }
  const BoxGraspParameters& box() const { return box_; }

  /// The desired hands at `hands`, tau_x = tau_q = 0, no grasp axis, full approach offset, the
  /// virtual object at the hands' midpoint with orientation object_q (w,x,y,z); std::invalid_argument
  /// naming a non-finite or non-unit input.
  static void reset(CoordinatedGraspState& state, const std::array<Pose, 2>& hands, const Quat& object_q);

  /// One explicit-Euler step of length dt [s]: every velocity at the start of the step, then the
  /// hands, tau_x and (while tracking) the virtual object advanced. std::invalid_argument on
  /// non-finite input, non-unit quaternions or dt <= 0 (the state is then unchanged). Allocates nothing.
  CoordinatedGraspOutput step(CoordinatedGraspState& state, const CoordinatedGraspInput& in, double dt) const;

 private:
  VirtualObjectDs vo_;
  GraspDs ds_;
  BoxGraspParameters box_;
};

}  // namespace dshumanoid
