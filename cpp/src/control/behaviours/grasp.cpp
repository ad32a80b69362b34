// The grasp behaviour (see behaviours/grasp.hpp).
#include "dshumanoid/control/behaviours/grasp.hpp"

#include <algorithm>
#include <cmath>

#include "dshumanoid/math/quaternion.hpp"

namespace dshumanoid {
namespace {

double smoothstep(double s) {
  s = std::min(std::max(s, 0.0), 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

bool closing(Manipulation m) {
  return m == Manipulation::Grasp || m == Manipulation::Lift || m == Manipulation::Hold || m == Manipulation::Place;
}

// The lift waits while either hand's squeeze is below this share of F_d (a slip raised F_d), at most
// one lift_duration in all: raising the hands before the grip holds only slides them up the object.
constexpr double kLiftSqueezeShare = 0.9;
// Place: the wrists' net force low-passed with this time constant [s] before it says "set down"
constexpr double kPlaceFilterTime = 0.05;
// ... and Hold's, the load Place starts from [s]
constexpr double kHeldLoadTime = 0.5;
// The squeeze the force tracking reads, low-passed with this time constant [s]: read raw, a jolt at a foot's
// touch-down started a chatter at half the control rate (the palm's contact force 12 / 62 N on alternate
// ticks while carrying, MuJoCo): the servos' velocity lead (servo_damping) amplifies a command alternating
// tick by tick about 40 times, which closed the loop through the stiff contact
constexpr double kSqueezeFilterTime = 0.02;

}  // namespace

GraspBehaviour::GraspBehaviour(const GraspBehaviourSettings& settings, const std::array<Pose, 2>& standing_hand)
    : s_(settings),
      grasp_(s_.virtual_object, s_.grasp_ds, s_.box),
      force_(s_.force),
      standing_hand_(standing_hand),
      standing_hand_origin_(standing_hand) {
  reset(Pose{});
}

void GraspBehaviour::reset(const Pose& object) {
  standing_hand_ = standing_hand_origin_;
  grasp_.reset(grasp_state_, standing_hand_, object.q);
  hold_pose_ = object;
  force_.reset(force_state_);
  out_ = GraspBehaviourOutput{};
  out_.desired_hand = standing_hand_;
  out_.virtual_object = grasp_state_.virtual_object;
  for (int h = 0; h < 2; ++h) out_.hand_target[h] = standing_hand_[h].x;
  gripped_ = loaded_ = false;
  squeeze_read_ = false;
}

void GraspBehaviour::resync(const std::array<Pose, 2>& commanded_hand) {
  for (int h = 0; h < 2; ++h) {
    grasp_state_.ds.hand[h].x = commanded_hand[h].x - force_state_.offset[h];
    grasp_state_.ds.hand[h].q = commanded_hand[h].q;
  }
}

void GraspBehaviour::enter(Manipulation mode, double /*t: the lift keeps its own clock*/) {
  // Release keeps the squeeze offsets: they decay at open_rate (a reset would jump the targets by them)
  if (mode == Manipulation::Grasp) {
    force_.reset(force_state_);
    squeeze_read_ = false;
  }
  if (mode == Manipulation::Approach || mode == Manipulation::Grasp) out_.object_lost = out_.object_taken = false;
  if (mode == Manipulation::Lift) {
    gripped_ = false;  // the grip is taken at the lift's first tick
    common_offset_ = 0.5 * (force_state_.offset[kLeft] + force_state_.offset[kRight]);
  }
  if (mode == Manipulation::Hold) {
    loaded_ = false;  // the load at Hold's first tick
    pulled_for_ = 0.0;
  }
  const Pose& vobj = grasp_state_.virtual_object;
  if (mode == Manipulation::Release) hold_pose_ = vobj;  // open the hands where they are
  if (mode == Manipulation::Place) {
    place_start_z_ = hold_pose_.x.z();
    out_.place_descent = 0.0;
    out_.placed = false;
    out_.place_shift.setZero();
    out_.place_level.setZero();
    place_turned_ = 0.0;
    place_aimed_ = false;
    place_loaded_ = false;  // the load the hands carry now, at Place's first tick
  }
  if (mode == Manipulation::Lift) {
    lift_start_ = vobj.x;
    lift_clock_ = lift_paused_ = 0.0;
    out_.lift_progress = 0.0;
    hold_pose_ = vobj;
  }
}

void GraspBehaviour::carry(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const Quat q = quat_from_matrix(R);
  auto pose = [&](Pose& p) {
    p.x = R * p.x + t;
    p.q = quat_normalize(quat_multiply(q, p.q));
  };
  for (int h = 0; h < 2; ++h) {
    pose(standing_hand_[h]);
    pose(grasp_state_.ds.hand[h]);
    pose(out_.desired_hand[h]);
    pose(out_.grasp_points[h]);
    out_.hand_target[h] = R * out_.hand_target[h] + t;
    force_state_.offset[h] = R * force_state_.offset[h];
    force_state_.desired_force[h] = R * force_state_.desired_force[h];
  }
  pose(grasp_state_.virtual_object);
  pose(out_.virtual_object);
  pose(hold_pose_);
  lift_start_ = R * lift_start_ + t;
  common_offset_ = R * common_offset_;
  hold_load_ = R * hold_load_;  // vertical in practice; a yaw leaves it
  place_load_ = R * place_load_;
  held_net_ = R * held_net_;
  place_net_ = R * place_net_;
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
                                                   const Eigen::Vector3d& forward,
                                                   const std::array<Pose, 2>* measured_hand,
                                                   const std::array<Pose, 2>* commanded_hand) {
  (void)t;  // the lift runs on its own clock (it waits for the squeeze)
  // the virtual object's target: the object, or the lifted / held / released pose
  Pose target = object;
  Twist target_twist = object_twist;
  if (mode == Manipulation::Lift) {
    // the last tick's squeeze against F_d: a slip raised F_d and the hands have not caught up yet
    bool short_of_squeeze = false;
    for (int h = 0; h < 2; ++h)
      short_of_squeeze |= out_.measured_force[h].norm() < kLiftSqueezeShare * force_state_.desired_force[h].norm();
    if (short_of_squeeze && lift_paused_ < s_.lift_duration)
      lift_paused_ += dt;
    else
      lift_clock_ += dt;
    const double s = std::min(1.0, lift_clock_ / s_.lift_duration);
    out_.lift_progress = s;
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
    // compliance: a pull on the object (the hands' net force on it beyond the load they carried at
    // Hold's start: static, hands + pull + weight = 0) moves the hold pose along it; without one it stays
    const Eigen::Vector3d net = measured_force[kLeft] + measured_force[kRight];
    if (!loaded_) {
      hold_load_ = held_net_ = net;
      loaded_ = true;
    }
    out_.external_force = hold_load_ - net;
    held_net_ += (dt / (kHeldLoadTime + dt)) * (net - held_net_);
    const double n = out_.external_force.norm();
    // a pull or a push alike: exempting pushes toward the chest left the robot pushed as hard as it is pulled
    pulled_for_ = n > s_.hold.max_pull ? pulled_for_ + dt : 0.0;
    if (pulled_for_ >= s_.hold.pull_time - 1e-12) out_.object_taken = true;
    target_twist = Twist{};
    if (n > s_.hold.deadband && !led_) target_twist.v = s_.hold.admittance * (1.0 - s_.hold.deadband / n) * out_.external_force;
    const double speed = target_twist.v.norm();
    if (speed > s_.hold.max_speed) target_twist.v *= s_.hold.max_speed / speed;
    if (commanded_hand) {
      // anti-windup: the IK leaves the hands behind the targets (joint limits, the body, balance):
      // the hold pose yields no further that way, else it runs off and the lag reads as a lost hold
      const Eigen::Vector3d ahead = 0.5 * (out_.hand_target[kLeft] + out_.hand_target[kRight]) -
                                    0.5 * ((*commanded_hand)[kLeft].x + (*commanded_hand)[kRight].x);
      const double a = ahead.norm();
      if (a > s_.hold.follow_lag) {
        const Eigen::Vector3d u = ahead / a;
        const double along = target_twist.v.dot(u);
        if (along > 0.0) target_twist.v -= along * u;
      }
    }
    hold_pose_.x += target_twist.v * dt;
    target = hold_pose_;  // its velocity fed forward (eq. 13): the hands do not lag it and overshoot at a let-go
  } else if (mode == Manipulation::Place) {
    // down until a support takes place_share of the load the hands carry as Place begins (Hold's start is
    // too old: after a walk the wrists read several newtons off it and the box was let go 10 cm up), on
    // the reading low-passed over kPlaceFilterTime (the wrists ring after the robot stops)
    const Eigen::Vector3d net = measured_force[kLeft] + measured_force[kRight];
    if (!place_loaded_) {  // the load held: Hold's reading low-passed (one tick's read 10 N high)
      place_load_ = place_net_ = held_net_;
      place_loaded_ = true;
    }
    place_net_ += (dt / (kPlaceFilterTime + dt)) * (net - place_net_);
    out_.external_force = place_load_ - place_net_;
    const double load = std::max(place_load_.z(), 1e-9);
    out_.placed = out_.placed || out_.external_force.z() >= s_.hold.place_share * load ||
                  out_.place_descent >= s_.hold.place_depth - 1e-12;
    target_twist = Twist{};
    if (!place_aimed_) {  // the level goal: the object's offset from the place point, clipped
      place_aimed_ = true;
      if (has_place_point_) {
        Eigen::Vector3d d(place_point_.x() - object.x.x(), place_point_.y() - object.x.y(), 0.0);
        const double n = d.norm();
        if (n > s_.hold.place_reach) d *= s_.hold.place_reach / n;
        out_.place_shift = d;
      }
      place_goal_ = hold_pose_.x + out_.place_shift;
      if (s_.hold.place_level_rate > 0.0) {  // the object's axis nearest the vertical, turned onto it
        const Eigen::Matrix3d R = quat_to_matrix(object.q);
        int k = 0;
        for (int i = 1; i < 3; ++i)
          if (std::abs(R(2, i)) > std::abs(R(2, k))) k = i;
        const Eigen::Vector3d up = R(2, k) >= 0.0 ? Eigen::Vector3d(R.col(k)) : Eigen::Vector3d(-R.col(k));
        const Eigen::Vector3d axis = up.cross(Eigen::Vector3d::UnitZ());
        const double n = axis.norm();
        if (n > 1e-9) out_.place_level = std::atan2(n, up.z()) / n * axis;
      }
    }
    if (!out_.placed) {
      const double angle = out_.place_level.norm(), to_turn = angle - place_turned_;
      if (to_turn > 1e-9) {  // turned back at place_level_rate, about the hold pose
        const double a = std::min(to_turn, s_.hold.place_level_rate * dt);
        const Eigen::Vector3d u = out_.place_level / angle;
        hold_pose_.q = quat_normalize(quat_multiply(quat_exp(0.5 * a * u), hold_pose_.q));
        place_turned_ += a;
        target_twist.w = (to_turn > a ? s_.hold.place_level_rate : 0.0) * u;
      }
      Eigen::Vector3d level(place_goal_.x() - hold_pose_.x.x(), place_goal_.y() - hold_pose_.x.y(), 0.0);
      const double to_go = level.norm(), level_step = s_.hold.place_speed * dt;
      if (to_go > 1e-9) {  // level first: lowered while moving, the box would be dragged on the support
        const double a = std::min(to_go, level_step);
        hold_pose_.x += (a / to_go) * level;
        target_twist.v = (to_go > level_step ? s_.hold.place_speed / to_go : 0.0) * level;
      } else if (to_turn <= 1e-9) {  // then down
        const double step = std::min(s_.hold.place_speed * dt, s_.hold.place_depth - out_.place_descent);
        hold_pose_.x.z() -= step;
        out_.place_descent = place_start_z_ - hold_pose_.x.z();
        target_twist.v.z() = -s_.hold.place_speed;
      }
    }
    target = hold_pose_;
  }
  if (mode != Manipulation::Hold && mode != Manipulation::Place) out_.external_force.setZero();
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
    const double a = squeeze_read_ ? 1.0 - std::exp(-dt / kSqueezeFilterTime) : 1.0;
    for (int h = 0; h < 2; ++h) squeeze_force_[h] += a * (out_.measured_force[h] - squeeze_force_[h]);
    squeeze_read_ = true;
    targets = force_.step(force_state_, desired, squeeze_force_, dt);
    if (mode != Manipulation::Grasp) {
      // the squeeze only: the offsets' common shift stays where Lift found it (a pull moves the hold pose)
      const Eigen::Vector3d drift = 0.5 * (force_state_.offset[kLeft] + force_state_.offset[kRight]) - common_offset_;
      for (int h = 0; h < 2; ++h) {
        force_state_.offset[h] -= drift;
        targets[h] -= drift;
      }
    }
  } else {
    const double decay = std::exp(-s_.open_rate * dt);
    for (int h = 0; h < 2; ++h) {
      force_state_.offset[h] *= decay;
      force_state_.desired_force[h].setZero();
      targets[h] = desired[h] + force_state_.offset[h];
    }
  }

  // Lift and Hold, from the measured hands: a slip raises the squeeze, a large one loses the object;
  // the grip is taken as the lift starts, so hands rising along an object that stays on its support
  // (too heavy or slippery for the squeeze) is a slip too
  const bool carrying_load = mode == Manipulation::Hold || mode == Manipulation::Lift;
  if (carrying_load && measured_hand) {
    const std::array<Pose, 2>& hand = *measured_hand;
    // in the left hand's frame: the robot turning with the object in its hands (walking) is no slip
    const Eigen::Matrix3d R_hand = quat_to_matrix(hand[kLeft].q);
    const Eigen::Vector3d rel = R_hand.transpose() * (object.x - 0.5 * (hand[kLeft].x + hand[kRight].x));
    const Eigen::Matrix3d rel_R = R_hand.transpose() * quat_to_matrix(object.q);
    if (!gripped_) {
      grip_offset_ = slip_anchor_ = rel;
      grip_rotation_ = slip_rotation_ = rel_R;
      gripped_ = true;
    }
    out_.slip = (rel - grip_offset_).norm();
    out_.slip_angle = rotation_log(grip_rotation_.transpose() * rel_R).norm();
    if ((rel - slip_anchor_).norm() > s_.hold.slip_distance ||
        rotation_log(slip_rotation_.transpose() * rel_R).norm() > s_.hold.slip_angle) {
      // lifting, the load on the grip only grows until the object leaves its support: a slip there
      // asks for the limit at once (x slip_gain per slip_distance reaches it only at lost_distance)
      const double limit = std::max(1.0, s_.hold.max_squeeze / s_.force.F_max);
      force_state_.force_scale =
          mode == Manipulation::Lift ? limit : std::min(force_state_.force_scale * s_.hold.slip_gain, limit);
      slip_anchor_ = rel;
      slip_rotation_ = rel_R;
    }
    // lost: slipped that far with nothing left to squeeze harder, or twice that far in any case (a
    // slide the raised squeeze stopped is a grip, not a loss)
    const bool at_max_squeeze = s_.force.F_max * force_state_.force_scale >= s_.hold.max_squeeze - 1e-9;
    // walking, the estimated base carries ~2 cm of odometry error into the measured hands (and the steps
    // jolt the grip): only twice lost_distance is a loss (a 0.5 kg box read 4.9 cm, 2.9 cm in MuJoCo, in 3 m)
    const double over = at_max_squeeze && !walking_ ? 1.0 : 2.0;
    if (out_.slip > over * s_.hold.lost_distance || out_.slip_angle > over * s_.hold.lost_angle) out_.object_lost = true;
  } else {
    out_.slip = out_.slip_angle = 0.0;
  }
  out_.squeeze_limit = squeeze ? s_.force.F_max * force_state_.force_scale : 0.0;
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
