#pragma once
// The grasp behaviour (stage 4 of a tick, manipulation region): the coordinated grasp
// (ds/coordinated_grasp.hpp: the virtual object of eq. 13, box grasp points, grasp-DS of eqs.
// 3, 6, 16) toward its target (the object, with its measured twist while approaching; in Lift the
// lifted pose; in Hold the hold pose, dragged along when a person moves the object), then force
// tracking (eq. 18) -> the two hands' targets for the IK's hand tasks. tau_x, tau_q follow the
// reachability while a grasp is under way (any state but Idle). It owns no IK and no sensor reading: the controller hands it the object, its
// reachability and the forces in its world.
#include <Eigen/Core>
#include <array>

#include "dshumanoid/control/supervisor.hpp"
#include "dshumanoid/ds/coordinated_grasp.hpp"
#include "dshumanoid/ik/force_tracking.hpp"

namespace dshumanoid {

struct GraspBehaviourSettings {
  VirtualObjectParameters virtual_object;  // A_V = -2.5 I, orientation -7.5 I
  GraspDsParameters grasp_ds;              // A = -0.5 I, orientation -1.5 I, sync rate 4 /s
  ForceTrackingParameters force;           // k_F 0.005 m/(N s), F_max 15 N, k_G 2 /s
  BoxGraspParameters box;                  // box size [m], approach offset [m], closing rate
  double lift_height = 0.10;               // [m]
  double lift_duration = 2.0;              // [s]
  double follow_threshold = 0.03;          // Hold: the object further than this from the hold pose drags it [m]
  double open_rate = 5.0;                  // decay of the force offsets while not squeezing [1/s]
};

/// What one update wrote (controller world).
struct GraspBehaviourOutput {
  std::array<Pose, 2> desired_hand;   // grasp-DS output (eq. 16)
  std::array<Pose, 2> grasp_points;   // on the virtual object (with the approach offset)
  std::array<Eigen::Vector3d, 2> hand_target{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // + force offset
  std::array<Eigen::Vector3d, 2> desired_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Vector3d, 2> measured_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // on the squeeze axis
  Pose virtual_object;                // the grasp points' (a grasp starts it at the hands' midpoint)
  double tau_x = 0.0, tau_x_dot = 0.0;
  int tau_q = 0;
};

class GraspBehaviour {
 public:
  /// standing_hand: the hands' standing poses (the grasp-DS's x*, q*). Gains are checked
  /// (std::invalid_argument).
  GraspBehaviour(const GraspBehaviourSettings& settings, const std::array<Pose, 2>& standing_hand);
  const GraspBehaviourSettings& settings() const { return s_; }

  /// Back to the standing hands; the virtual object at their midpoint with the orientation of `object`.
  void reset(const Pose& object);
  /// A manipulation state was entered at time t [s] (the supervisor's hook).
  void enter(Manipulation mode, double t);
  /// One tick of length dt [s] in `mode`: object pose and twist (linear and angular), whether it is
  /// reachable (the feasibility check), the hands' measured forces on the object [N] and the
  /// robot's forward direction (horizontal unit vector), all in the controller world. Allocates nothing.
  const GraspBehaviourOutput& update(Manipulation mode, double t, double dt, const Pose& object, const Twist& object_twist,
                                     bool reachable, const std::array<Eigen::Vector3d, 2>& measured_force,
                                     const Eigen::Vector3d& forward);
  /// The IK refused this tick's command (failure or collision): the desired hands restart from the
  /// commanded ones (less the force offsets), so the hand targets go on from where the command
  /// is and nothing jumps when motion resumes.
  void resync(const std::array<Pose, 2>& commanded_hand);
  /// The grasp poses on the faces of `object` (no approach offset), for the reachability check.
  std::array<Pose, 2> grasp_poses(const Pose& object, const Eigen::Vector3d& forward, double dt) const;
  const GraspBehaviourOutput& output() const { return out_; }
  double lifted_for(double t) const { return t - lift_start_time_; }  // [s] since Lift began

 private:
  GraspBehaviourSettings s_;
  CoordinatedGrasp grasp_;
  ForceTracking force_;
  std::array<Pose, 2> standing_hand_;
  Pose hold_pose_;
  Eigen::Vector3d lift_start_ = Eigen::Vector3d::Zero();
  double lift_start_time_ = 0.0;
  CoordinatedGraspState grasp_state_;  // virtual object, grasp axis, desired hands, tau_x, tau_q
  ForceTrackingState force_state_;
  GraspBehaviourOutput out_;
};

}  // namespace dshumanoid
