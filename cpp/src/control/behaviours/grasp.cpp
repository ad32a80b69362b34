// The grasp behaviour (see behaviours/grasp.hpp).
#include "dshumanoid/control/behaviours/grasp.hpp"

#include <algorithm>
#include <cmath>

namespace dshumanoid {
namespace {

double smoothstep(double s) {
  s = std::min(std::max(s, 0.0), 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

// Idle: the virtual object tracks the object again once tau_x is below this (hands near standing).
constexpr double kIdleTrackingTau = 0.05;

bool closing(Manipulation m) { return m == Manipulation::Grasp || m == Manipulation::Lift || m == Manipulation::Hold; }

}  // namespace

GraspBehaviour::GraspBehaviour(const GraspBehaviourSettings& settings, const std::array<Pose, 2>& standing_hand)
    : s_(settings), vo_ds_(s_.virtual_object), grasp_ds_(s_.grasp_ds), force_(s_.force), standing_hand_(standing_hand) {
  reset(Pose{});
}

void GraspBehaviour::reset(const Pose& object) {
  vobj_ = object;
  hold_pose_ = object;
  box_state_ = BoxGraspState{};
  ds_state_ = GraspDsState{};
  ds_state_.hand = standing_hand_;
  force_.reset(force_state_);
  out_ = GraspBehaviourOutput{};
  out_.desired_hand = standing_hand_;
  out_.virtual_object = object;
}

void GraspBehaviour::enter(Manipulation mode, double t) {
  if (mode == Manipulation::Grasp || mode == Manipulation::Release) force_.reset(force_state_);
  if (mode == Manipulation::Release) hold_pose_ = vobj_;  // open the hands where they are
  if (mode == Manipulation::Lift) {
    lift_start_ = vobj_.x;
    lift_start_time_ = t;
    hold_pose_ = vobj_;
  }
}

std::array<Pose, 2> GraspBehaviour::grasp_poses(const Pose& object, const Eigen::Vector3d& forward, double dt) const {
  BoxGraspState probe = box_state_;
  probe.expansion = 0.0;
  const GraspPoints gp = box_grasp_points(s_.box, probe, object, Twist{}, ds_state_.hand[kLeft].x, ds_state_.hand[kRight].x,
                                          forward, true, dt);
  return gp.pose;
}

const GraspBehaviourOutput& GraspBehaviour::update(Manipulation mode, double t, double dt, const Pose& object,
                                                   const Twist& object_twist,
                                                   const std::array<Eigen::Vector3d, 2>& measured_force,
                                                   const Eigen::Vector3d& forward) {
  // the virtual object's target: the object, or the lifted / held / released pose
  Pose target = object;
  Twist target_twist = object_twist;
  if (mode == Manipulation::Lift) {
    const double s = (t - lift_start_time_) / s_.lift_duration;
    target.x = lift_start_ + Eigen::Vector3d(0, 0, s_.lift_height * smoothstep(s));
    target.q = hold_pose_.q;
    target_twist = Twist{};
    hold_pose_.x = target.x;
  } else if (mode == Manipulation::Release) {
    target = hold_pose_;
    target_twist = Twist{};
  } else if (mode == Manipulation::Idle && ds_state_.tau_x.tau > kIdleTrackingTau) {
    // hands still on their way back to standing: the virtual object stays where it is, so they
    // do not lunge after an object just released or taken out of reach
    target = vobj_;
    target_twist = Twist{};
  } else if (mode == Manipulation::Hold) {
    Eigen::Vector3d d = object.x - hold_pose_.x;
    d.z() = 0.0;  // a slipping object does not drag the hands down
    const double n = d.norm();
    if (n > s_.follow_threshold) hold_pose_.x += d * (1.0 - s_.follow_threshold / n);
    target = hold_pose_;
    target_twist = Twist{};
  }
  const Twist vtwist = vo_ds_.step(vobj_, target, target_twist, dt);
  const bool squeeze = closing(mode);
  const GraspPoints gp = box_grasp_points(s_.box, box_state_, vobj_, vtwist, ds_state_.hand[kLeft].x,
                                          ds_state_.hand[kRight].x, forward, squeeze, dt);
  GraspTargets gt;
  gt.grasp = gp.pose;
  gt.grasp_twist = gp.twist;
  gt.standing = standing_hand_;
  gt.reachable = mode != Manipulation::Idle;
  grasp_ds_.step(ds_state_, gt, dt);

  // force tracking (eq. 18) along the squeeze axis (the line between the desired hands)
  const std::array<Eigen::Vector3d, 2> desired{ds_state_.hand[kLeft].x, ds_state_.hand[kRight].x};
  std::array<Eigen::Vector3d, 2> targets = desired;
  const Eigen::Vector3d mid = 0.5 * (desired[0] + desired[1]);
  for (int h = 0; h < 2; ++h) {
    Eigen::Vector3d u = mid - desired[h];
    const double n = u.norm();
    u = n > 1e-9 ? Eigen::Vector3d(u / n) : Eigen::Vector3d::Zero();
    out_.measured_force[h] = measured_force[h].dot(u) * u;
  }
  if (squeeze) {
    targets = force_.step(force_state_, desired, out_.measured_force, dt);
  } else {
    const double decay = std::exp(-s_.open_rate * dt);
    for (int h = 0; h < 2; ++h) {
      force_state_.offset[h] *= decay;
      force_state_.desired_force[h].setZero();
      targets[h] = desired[h] + force_state_.offset[h];
    }
  }
  out_.desired_hand = ds_state_.hand;
  out_.grasp_points = gp.pose;
  out_.hand_target = targets;
  out_.desired_force = force_state_.desired_force;
  out_.virtual_object = vobj_;
  out_.tau_x = ds_state_.tau_x.tau;
  out_.tau_x_dot = ds_state_.tau_x.tau_dot;
  out_.tau_q = ds_state_.tau_q;
  return out_;
}

}  // namespace dshumanoid
