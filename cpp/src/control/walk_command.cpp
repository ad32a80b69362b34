#include "dshumanoid/control/walk_command.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dshumanoid {

namespace {

void require(bool ok, const char* what, const char* field, double value, const char* rule) {
  if (!ok)
    throw std::invalid_argument(std::string(what) + ": " + field + " must be " + rule + ", got " + std::to_string(value));
}

WalkDsParameters ds_parameters(const WalkToSettings& s, const Eigen::Vector3d& limits) {
  WalkDsParameters p;
  p.A = -s.gain * Eigen::Matrix2d::Identity();
  p.target = s.target;
  p.heading_gain = s.heading_gain;
  p.max_speed = std::min(s.max_speed, std::max(limits.x(), limits.y()));  // each axis's limit: within_limits
  p.max_turn_rate = std::min(s.max_turn_rate, limits.z());
  return p;
}

// v (robot axes) shortened along itself into the per-axis limits: the walk-DS's direction kept (a slower sideways
// limit capped the speed in every direction before: 0.05 m/s forward with walk-to-grasp's limits)
Eigen::Vector2d within_limits(const Eigen::Vector2d& v, const Eigen::Vector3d& limits) {
  double scale = 1.0;
  for (int a = 0; a < 2; ++a)
    if (std::abs(v[a]) > limits[a]) scale = std::min(scale, limits[a] / std::abs(v[a]));
  return scale * v;
}

Eigen::Vector2d to_robot(const Eigen::Vector2d& v, double heading) {
  const double c = std::cos(heading), s = std::sin(heading);
  return Eigen::Vector2d(c * v.x() + s * v.y(), -s * v.x() + c * v.y());
}

}  // namespace

const char* to_string(WalkCommandMode mode) {
  switch (mode) {
    case WalkCommandMode::Manual: return "manual";
    case WalkCommandMode::WalkTo: return "walk_to";
    case WalkCommandMode::Guided: return "guided";
  }
  return "?";
}

void WalkToSettings::check() const {
  const char* w = "walk_to";
  require(std::isfinite(target.x()) && std::isfinite(target.y()), w, "target", target.x() + target.y(), "finite");
  require(std::isfinite(heading), w, "heading", heading, "finite");
  require(gain > 0.0 && std::isfinite(gain), w, "gain", gain, "positive and finite");
  require(max_speed > 0.0 && std::isfinite(max_speed), w, "max_speed", max_speed, "positive and finite");
  require(heading_gain > 0.0 && std::isfinite(heading_gain), w, "heading_gain", heading_gain, "positive and finite");
  require(max_turn_rate > 0.0 && std::isfinite(max_turn_rate), w, "max_turn_rate", max_turn_rate, "positive and finite");
  require(arrive_radius > 0.0 && std::isfinite(arrive_radius), w, "arrive_radius", arrive_radius, "positive and finite");
  require(heading_tolerance > 0.0 && std::isfinite(heading_tolerance), w, "heading_tolerance", heading_tolerance,
          "positive and finite");
}

void GuidedWalkSettings::check() const {
  const char* w = "guided walk";
  require(gain >= 0.0 && std::isfinite(gain), w, "gain", gain, ">= 0 and finite");
  require(deadband >= 0.0 && std::isfinite(deadband), w, "deadband", deadband, ">= 0 and finite");
  require(turn_gain >= 0.0 && std::isfinite(turn_gain), w, "turn_gain", turn_gain, ">= 0 and finite");
  require(average_time >= 0.0 && std::isfinite(average_time), w, "average_time", average_time, ">= 0 and finite");
  require(arm_compliance >= 0.0 && std::isfinite(arm_compliance), w, "arm_compliance", arm_compliance,
          ">= 0 and finite");
  require(arm_force_deadband >= 0.0 && std::isfinite(arm_force_deadband), w, "arm_force_deadband",
          arm_force_deadband, ">= 0 and finite");
  require(arm_time_constant > 0.0 && std::isfinite(arm_time_constant), w, "arm_time_constant", arm_time_constant,
          "positive and finite");
  require(max_arm_offset >= 0.0 && std::isfinite(max_arm_offset), w, "max_arm_offset", max_arm_offset,
          ">= 0 and finite");
}

WalkCommandSource::WalkCommandSource(const Eigen::Vector3d& limits, double dt)
    : limits_(limits), dt_(dt), ds_(WalkDsParameters{}) {
  if (!(limits.allFinite() && (limits.array() >= 0.0).all()))
    throw std::invalid_argument("walk command source: limits must be finite and >= 0");
  require(dt > 0.0 && std::isfinite(dt), "walk command source", "dt", dt, "positive and finite");
}

void WalkCommandSource::walk_to(const WalkToSettings& settings) {
  settings.check();
  WalkDsParameters p = ds_parameters(settings, limits_);
  p.max_speed = std::max(p.max_speed, 1e-9);      // a zero walking limit: the DS still valid, the request 0
  p.max_turn_rate = std::max(p.max_turn_rate, 1e-9);
  ds_ = WalkDs(p);                                 // WalkDs checks A and the gains
  to_ = settings;
  out_ = WalkCommandOutput{};
  out_.mode = WalkCommandMode::WalkTo;
}

void WalkCommandSource::guide(const GuidedWalkSettings& settings) {
  settings.check();
  const double n = std::round(settings.average_time / dt_);
  if (n > kMaxWindow)
    throw std::invalid_argument("guided walk: average_time must be at most " + std::to_string(kMaxWindow * dt_) +
                                " s (" + std::to_string(kMaxWindow) + " updates), got " +
                                std::to_string(settings.average_time));
  guided_ = settings;
  hold_taken_ = false;
  window_size_ = std::max(1, static_cast<int>(n));
  window_count_ = window_next_ = 0;
  window_sum_.setZero();
  out_ = WalkCommandOutput{};
  out_.mode = WalkCommandMode::Guided;
}

namespace {
// within this many arrive radii of the target the walk-DS no longer turns the robot toward its motion
constexpr double kNearTarget = 4.0;
// guided: a pull beyond kPullFromBehind off the heading is from behind (walked backwards, no turn); the turn's
// direction is clamped at +-kHalfPi (a pull from the side and behind turns the robot as one from the side) [rad]
constexpr double kPullFromBehind = 0.75 * 3.141592653589793, kHalfPi = 0.5 * 3.141592653589793;
}  // namespace

Eigen::Vector3d WalkCommandSource::saturate(const Eigen::Vector3d& v) const {
  return v.cwiseMax(-limits_).cwiseMin(limits_);
}

const WalkCommandOutput& WalkCommandSource::update(const WalkCommandInput& in) {
  if (out_.mode == WalkCommandMode::WalkTo) {
    const Eigen::Vector2d e = in.com - to_.target;
    out_.distance = e.norm();
    const double heading_error = wrap_angle(in.heading - to_.heading);
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    const double w_max = std::min(to_.max_turn_rate, limits_.z());
    if (out_.distance > kNearTarget * to_.arrive_radius && to_.face_motion) {
      const Eigen::Vector2d vw = ds_.velocity(in.com);
      v.head<2>() = within_limits(to_robot(vw, in.heading), limits_);
      v.z() = ds_.heading_rate(in.heading, vw);
    } else {
      // near it (or not facing the motion): stepped in any direction, facing the final heading (turned toward
      // this motion near it, the CoM's sway about the target swung the heading +-0.7 rad and the robot fell);
      // at the target: turned in place to it
      if (out_.distance > to_.arrive_radius)
        v.head<2>() = within_limits(to_robot(ds_.velocity(in.com), in.heading), limits_);
      v.z() = std::clamp(-to_.heading_gain * heading_error, -w_max, w_max);
    }
    out_.arrived = out_.distance <= to_.arrive_radius && std::abs(heading_error) <= to_.heading_tolerance;
    out_.velocity = out_.arrived ? Eigen::Vector3d::Zero() : saturate(v);
  } else if (out_.mode == WalkCommandMode::Guided) {
    if (!hold_taken_) {
      for (int h = 0; h < 2; ++h) hold_offset_[h] = in.measured_hand[h] - in.commanded_hand[h];
      hold_taken_ = true;
    }
    Eigen::Vector2d sample = Eigen::Vector2d::Zero();
    for (int h = 0; h < 2; ++h)
      sample += 0.5 * (in.measured_hand[h] - in.commanded_hand[h] - hold_offset_[h] + in.arm_offset[h]).head<2>();
    // running mean over the window (world axes)
    if (window_count_ == window_size_) window_sum_ -= window_[window_next_];
    else ++window_count_;
    window_[window_next_] = sample;
    window_sum_ += sample;
    window_next_ = (window_next_ + 1) % window_size_;
    const Eigen::Vector2d d = to_robot(window_sum_ / window_count_, in.heading);
    out_.hand_displacement = d;
    const double n = d.norm();
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    if (n > guided_.deadband && guided_.gain > 0.0) {
      v.head<2>() = guided_.gain * (n - guided_.deadband) / n * d;
      // turn toward the pull, as strongly as it asks to walk: just past the deadband the direction of a few
      // millimetres is the sway's noise (the yaw rate switched between +-0.5 rad/s every second while a person
      // led the robot holding a box). A pull from behind (beyond 135 deg) is walked backwards, not turned
      // around; one from the side and behind turns the robot as one from the side: past a person's turn, the
      // box pulled sideways and a little back, the robot walked backward and sideways for 6 s and fell
      const double share = limits_.x() > 0.0 ? std::min(1.0, v.head<2>().norm() / limits_.x()) : 0.0;
      const double direction = std::atan2(d.y(), d.x());
      if (std::abs(direction) < kPullFromBehind)
        v.z() = share * guided_.turn_gain * std::clamp(direction, -kHalfPi, kHalfPi);
    }
    out_.velocity = saturate(v);
  }
  return out_;
}

}  // namespace dshumanoid

// ---- the controller's hook (GraspController::step, after the estimate): a source drives the walk

#include "dshumanoid/control/controller.hpp"
#include "dshumanoid/math/quaternion.hpp"

namespace dshumanoid {

void GraspController::apply_walk_command() {
  WalkCommandInput in;
  in.arm_offset = arm_offset_;
  in.com = data_.measured_com.head<2>();
  Eigen::Vector3d f = R_w_ * (quat_to_matrix(quat_normalize(data_.estimate.q.segment<4>(3))) * description_.base_forward);
  in.heading = std::atan2(f.y(), f.x());
  // the measured hands carried to the commanded base (the arms' own deflection: a plan ahead of or behind
  // the robot, or its lean, is not a pull; measured world hands walked the robot backwards, tested)
  const Eigen::Matrix3d R_meas = R_w_ * quat_to_matrix(quat_normalize(data_.estimate.q.segment<4>(3)));
  const Eigen::Vector3d p_meas = R_w_ * data_.estimate.q.head<3>() + p_w_;
  const Eigen::Matrix3d R_cmd = quat_to_matrix(quat_normalize(q_cmd_.segment<4>(3)));
  const Eigen::Vector3d p_cmd = q_cmd_.head<3>();
  for (int h = 0; h < 2; ++h) {
    in.measured_hand[h] = R_cmd * (R_meas.transpose() * (data_.measured_hand[h].x - p_meas)) + p_cmd;
    in.commanded_hand[h] = data_.commanded_hand[h].x;
  }
  const WalkCommandOutput& o = walk_command_->update(in);
  data_.walk_command = o;
  if (o.mode == WalkCommandMode::WalkTo && o.arrived) {
    walk_->request_stop();  // there: stop in place, the source done
    data_.walk_requested = false;
    walk_command_->clear();
    return;
  }
  walk_->request(o.velocity);
  if (data_.locomotion == Locomotion::Stand) data_.walk_requested = true;
}

void GraspController::request_walk_to(const WalkToSettings& settings) { walk_command_->walk_to(settings); }

void GraspController::request_guided_walk(const GuidedWalkSettings& settings) { walk_command_->guide(settings); }

// Guided walking's arm admittance: the idle hands' targets yield to the horizontal force on each hand (its
// wrist F/T, bias-free: the bias is held while guided); holding an object, both yield alike to the pull on
// the object (Hold's external force: the hands' net force beyond the load they took, the squeeze cancels);
// anything else (another grasp phase, no guidance) lets them settle back at the same rate.
void GraspController::update_arm_admittance() {
  const double dt = s_.dt;
  const bool guided = walk_command_->mode() == WalkCommandMode::Guided;
  const bool idle = data_.manipulation == Manipulation::Idle, holding = data_.manipulation == Manipulation::Hold;
  const GuidedWalkSettings& g = walk_command_->guided_settings();
  const double a = dt / (g.arm_time_constant + dt);
  for (int h = 0; h < 2; ++h) {
    Eigen::Vector3d goal = Eigen::Vector3d::Zero();
    if (guided && (idle || holding)) {
      // hand_force: the hand's force on the world (the pull on it is its opposite); external_force: on the
      // held object, last tick's
      Eigen::Vector3d pull = idle ? Eigen::Vector3d(-data_.hand_force[h]) : data_.grasp.external_force;
      pull.z() = 0.0;
      const double n = pull.norm();
      if (n > g.arm_force_deadband) goal = g.arm_compliance * (n - g.arm_force_deadband) / n * pull;
      if (goal.norm() > g.max_arm_offset) goal *= g.max_arm_offset / goal.norm();
    }
    arm_offset_[h] += a * (goal - arm_offset_[h]);
  }
  data_.arm_offset = arm_offset_;
}

}  // namespace dshumanoid
