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

bool closing(Manipulation m) { return m == Manipulation::Grasp || m == Manipulation::Lift || m == Manipulation::Hold; }

}  // namespace

GraspBehaviour::GraspBehaviour(const GraspBehaviourSettings& settings, const std::array<Pose, 2>& standing_hand)
    : s_(settings), grasp_(s_.virtual_object, s_.grasp_ds, s_.box), force_(s_.force), standing_hand_(standing_hand) {
  reset(Pose{});
}

void GraspBehaviour::reset(const Pose& object) {
  grasp_.reset(grasp_state_, standing_hand_, object.q);
  hold_pose_ = object;
  force_.reset(force_state_);
  out_ = GraspBehaviourOutput{};
  out_.desired_hand = standing_hand_;
  out_.virtual_object = grasp_state_.virtual_object;
  for (int h = 0; h < 2; ++h) out_.hand_target[h] = standing_hand_[h].x;
}

void GraspBehaviour::resync(const std::array<Pose, 2>& commanded_hand) {
  for (int h = 0; h < 2; ++h) {
    grasp_state_.ds.hand[h].x = commanded_hand[h].x - force_state_.offset[h];
    grasp_state_.ds.hand[h].q = commanded_hand[h].q;
  }
}

void GraspBehaviour::enter(Manipulation mode, double t) {
  // Release keeps the squeeze offsets: they decay at open_rate (a reset would jump the targets by them)
  if (mode == Manipulation::Grasp) force_.reset(force_state_);
  const Pose& vobj = grasp_state_.virtual_object;
  if (mode == Manipulation::Release) hold_pose_ = vobj;  // open the hands where they are
  if (mode == Manipulation::Lift) {
    lift_start_ = vobj.x;
    lift_start_time_ = t;
    hold_pose_ = vobj;
  }
}

std::array<Pose, 2> GraspBehaviour::grasp_poses(const Pose& object, const Eigen::Vector3d& forward, double dt) const {
  BoxGraspState probe = grasp_state_.box;
  probe.expansion = 0.0;
  const std::array<Pose, 2>& hand = grasp_state_.ds.hand;
  const GraspPoints gp = box_grasp_points(s_.box, probe, object, Twist{}, hand[kLeft].x, hand[kRight].x, forward, true, dt);
  return gp.pose;
}

const GraspBehaviourOutput& GraspBehaviour::update(Manipulation mode, double t, double dt, const Pose& object,
                                                   const Twist& object_twist, bool reachable,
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
  } else if (mode == Manipulation::Grasp) {
    // the hands are on it: its motion is theirs now, fed forward it would steer them (the box tilted
    // 0.38 rad in the grasp scenario); eq. 13 still pulls toward its pose
    target_twist = Twist{};
  } else if (mode == Manipulation::Release) {
    target = hold_pose_;
    target_twist = Twist{};
  } else if (mode == Manipulation::Hold) {
    Eigen::Vector3d d = object.x - hold_pose_.x;
    d.z() = 0.0;  // a slipping object does not drag the hands down
    const double n = d.norm();
    if (n > s_.follow_threshold) hold_pose_.x += d * (1.0 - s_.follow_threshold / n);
    target = hold_pose_;
    target_twist = Twist{};
  }
  // the paper's tau_x, tau_q: up while the object is reachable, down at once when not (Idle: no grasp
  // under way); unreachable, the virtual object stays put, so the hands do not lunge after it
  const bool squeeze = closing(mode);
  CoordinatedGraspInput in;
  in.object = target;
  in.object_twist = target_twist;
  in.standing = standing_hand_;
  in.forward = forward;
  in.reachable = reachable && mode != Manipulation::Idle;
  in.closing = squeeze;
  const CoordinatedGraspOutput step = grasp_.step(grasp_state_, in, dt);
  const GraspPoints& gp = step.points;
  const GraspDsState& ds = grasp_state_.ds;

  // force tracking (eq. 18) along the squeeze axis (the line between the desired hands)
  const std::array<Eigen::Vector3d, 2> desired{ds.hand[kLeft].x, ds.hand[kRight].x};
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
  out_.desired_hand = ds.hand;
  out_.grasp_points = gp.pose;
  out_.hand_target = targets;
  out_.desired_force = force_state_.desired_force;
  out_.virtual_object = step.virtual_object;
  out_.tau_x = ds.tau_x.tau;
  out_.tau_x_dot = ds.tau_x.tau_dot;
  out_.tau_q = ds.tau_q;
  return out_;
}

}  // namespace dshumanoid
