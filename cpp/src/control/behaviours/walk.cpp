// The walk behaviour (see walk.hpp).
#include "dshumanoid/control/behaviours/walk.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dshumanoid/io/format.hpp"

namespace dshumanoid {

const char* to_string(WalkState state) {
  switch (state) {
    case WalkState::Idle: return "idle";
    case WalkState::Start: return "start";
    case WalkState::Walk: return "walk";
    case WalkState::Stiff: return "stiff";
    case WalkState::Stop: return "stop";
  }
  return "unknown";
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kTableRows = 201;      // nominal gait samples over a step's phase
constexpr double kStopSpeed = 0.01;
// the landing is frozen from this phase on: K changes fast near touch-down, and a foot target still
// moving then would land with speed
constexpr double kFreezePhase = 0.8;
// the feedback never puts the swing foot closer than this fraction of the step width beside the stance
// foot (the legs would collide)
constexpr double kMinWidthFraction = 0.6;  // a decaying velocity below this (per component) is zero [m/s, rad/s]
constexpr double kMaxLandingCorrection = 0.05;  // the learnt landing correction's clip per axis [m]
constexpr double kMaxLandingSpeed = 1.0;  // the feedback moves the landing at most this fast per axis [m/s]

void require(bool ok, const std::string& field, const std::string& range, double value) {
  if (!ok)
    throw std::invalid_argument("WalkParameters." + field + " must be " + range + ", got " + format_number(value));
}

Eigen::Matrix2d rot2(double yaw) {
  Eigen::Matrix2d R;
  R << std::cos(yaw), -std::sin(yaw), std::sin(yaw), std::cos(yaw);
  return R;
}

Quat yaw_quat(double yaw) { return Quat(std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw)); }

// The whole-body CoM of a 3LP state (upper body over the pelvis, each leg's mass h2 below its hip on
// the hip-foot line), relative to the stance foot; lateral hips at p +- side pw.
Eigen::Matrix<double, 1, 8> table_row(const ThreeLpParameters& m, const ThreeLpState& s) {
  const double r = m.h2 / m.h1, M = m.total_mass();
  Eigen::Matrix<double, 1, 8> row;
  for (int a = 0; a < 2; ++a) {
    const double off = a == 1 ? s.side * m.pw : 0.0;
    const double hip_swing = s.pelvis[a] + off, hip_stance = s.pelvis[a] - off;
    const double com = (m.m1 * s.pelvis[a] + m.m2 * hip_stance * (1.0 - r) + m.m2 * (hip_swing + (s.swing[a] - hip_swing) * r)) / M;
    const double com_v = (m.m1 * s.pelvis_velocity[a] + m.m2 * s.pelvis_velocity[a] * (1.0 - r) +
                          m.m2 * (s.pelvis_velocity[a] * (1.0 - r) + s.swing_velocity[a] * r)) / M;
    row(a) = com;
    row(2 + a) = s.swing[a];
    row(4 + a) = com_v;
    row(6 + a) = s.swing_velocity[a];
  }
  return row;
}

}  // namespace

double WalkBehaviour::blend(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

double WalkBehaviour::lift(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return 0.5 * (1.0 - std::cos(2.0 * kPi * s));
}

WalkBehaviour::WalkBehaviour(const WalkParameters& parameters, const ThreeLpParameters& model, double dt,
                             double standing_width)
    : p_(parameters),
      model_(model),
      projection_(model_,
                  [&] {
                    TimeProjectionSettings s;
                    s.timing.step_time = parameters.step_time;
                    s.max_adjustment = parameters.max_footstep_adjustment;
                    return s;
                  }()),
      dt_(dt) {
  require(std::isfinite(dt) && dt > 0.0, "dt", "> 0 [s]", dt);
  require(std::isfinite(p_.swing_height) && p_.swing_height >= 0.0 && p_.swing_height <= 0.2, "swing_height",
          "in [0, 0.2] [m]", p_.swing_height);
  require(std::isfinite(p_.com_lead) && std::abs(p_.com_lead) <= 1.0, "com_lead", "in [-1, 1] [s]", p_.com_lead);
  require(std::isfinite(p_.trunk_tilt_gain) && p_.trunk_tilt_gain >= 0.0 && p_.trunk_tilt_gain <= 5.0, "trunk_tilt_gain",
          "in [0, 5]", p_.trunk_tilt_gain);
  require(std::isfinite(p_.swing_level_gain) && p_.swing_level_gain >= 0.0 && p_.swing_level_gain <= 5.0, "swing_level_gain",
          "in [0, 5]", p_.swing_level_gain);
  require(std::isfinite(p_.sideways_lift) && p_.sideways_lift >= 0.0 && p_.sideways_lift <= 1.0, "sideways_lift",
          "in [0, 1] [m/m]", p_.sideways_lift);
  for (int i = 0; i < 3; ++i) {
    require(std::isfinite(p_.speed_limits[i]) && p_.speed_limits[i] >= 0.0 && p_.speed_limits[i] <= 2.0,
            "speed_limits[" + std::to_string(i) + "]", "in [0, 2] [m/s or rad/s]", p_.speed_limits[i]);
    require(std::isfinite(p_.velocity_rate[i]) && p_.velocity_rate[i] > 0.0 && p_.velocity_rate[i] <= 1000.0,
            "velocity_rate[" + std::to_string(i) + "]", "in (0, 1000] [1/s]", p_.velocity_rate[i]);
  }
  require(p_.feedback_after_steps >= 0, "feedback_after_steps", ">= 0", p_.feedback_after_steps);
  require(p_.start_steps >= 0, "start_steps", ">= 0", p_.start_steps);
  require(p_.stop_steps >= 1, "stop_steps", ">= 1", p_.stop_steps);
  require(std::isfinite(p_.step_width) && p_.step_width >= 0.0 && p_.step_width <= 1.0, "step_width",
          "in [0, 1] [m] (0: as the feet stand)", p_.step_width);
  require(std::isfinite(p_.swing_weight) && p_.swing_weight > 0.0, "swing_weight", "> 0", p_.swing_weight);
  require(std::isfinite(p_.feedback_deadband) && p_.feedback_deadband >= 0.0 && p_.feedback_deadband <= 1.0,
          "feedback_deadband", "in [0, 1] [m]", p_.feedback_deadband);
  require(std::isfinite(p_.error_bias_rate) && p_.error_bias_rate >= 0.0 && p_.error_bias_rate <= 1.0, "error_bias_rate",
          "in [0, 1]", p_.error_bias_rate);
  require(std::isfinite(p_.compliance) && p_.compliance >= 0.0 && p_.compliance <= 1.0, "compliance", "in [0, 1]",
          p_.compliance);
  require(std::isfinite(p_.compliance_deadband) && p_.compliance_deadband >= 0.0 && p_.compliance_deadband <= 1.0,
          "compliance_deadband", "in [0, 1] [m/s]", p_.compliance_deadband);
  require(std::isfinite(p_.landing_correction_rate) && p_.landing_correction_rate >= 0.0 && p_.landing_correction_rate <= 1.0,
          "landing_correction_rate", "in [0, 1]", p_.landing_correction_rate);
  require(std::isfinite(standing_width) && standing_width > 0.0, "standing width", "> 0 [m]", standing_width);
  width_ = p_.step_width > 0.0 ? p_.step_width : standing_width;
  // the periodic gait is linear in the velocity and the step width: four gaits span every command
  const Eigen::Vector2d base[4] = {Eigen::Vector2d::Zero(), Eigen::Vector2d(table_speed_, 0.0),
                                   Eigen::Vector2d(0.0, table_speed_), Eigen::Vector2d::Zero()};
  for (int b = 0; b < 4; ++b) {
    GaitCommand c;
    c.velocity = base[b];
    c.timing.step_time = p_.step_time;
    c.step_width = width_ + (b == 3 ? kWidthStep : 0.0);
    const PeriodicGait g = periodic_gait(model_, c);
    for (int k = 0; k < 2; ++k) {
      table_[b][k].resize(kTableRows, 8);
      for (int i = 0; i < kTableRows; ++i)
        table_[b][k].row(i) = table_row(model_.parameters(),
                                        model_.state_at(g.start[k], g.inputs[k], c.timing, double(i) / (kTableRows - 1)));
    }
  }
}

void WalkBehaviour::nominal(double phase, int side, const Eigen::Vector2d& v, Eigen::Vector2d& com,
                            Eigen::Vector2d& swing, Eigen::Vector2d& com_velocity, Eigen::Vector2d& swing_velocity) const {
  const int k = side > 0 ? 0 : 1;
  const double x = std::clamp(phase, 0.0, 1.0) * (kTableRows - 1);
  const int i = std::min(static_cast<int>(x), kTableRows - 2);
  const double f = x - i;
  auto at = [&](int b) -> Eigen::Matrix<double, 1, 8> {
    return (1.0 - f) * table_[b][k].row(i) + f * table_[b][k].row(i + 1);
  };
  const Eigen::Matrix<double, 1, 8> r0 = at(0);
  const Eigen::Matrix<double, 1, 8> r = r0 + (v.x() / table_speed_) * (at(1) - r0) + (v.y() / table_speed_) * (at(2) - r0) +
                                        (std::abs(v.y()) * p_.step_time / kWidthStep) * (at(3) - r0);
  com = r.segment<2>(0).transpose();
  swing = r.segment<2>(2).transpose();
  com_velocity = r.segment<2>(4).transpose();
  swing_velocity = r.segment<2>(6).transpose();
}

Eigen::Vector2d WalkBehaviour::com_target(const Eigen::Vector2d& c, double a) const {
  const Eigen::Vector2d c_static = Eigen::Vector2d(0.0, 0.5 * side_ * width_) + com_bias_;
  return c_static + a * (c + com_bias_ + Eigen::Vector2d(p_.com_lead * out_.velocity.x(), 0.0) - c_static);
}

void WalkBehaviour::start(double t, const std::array<Eigen::Vector3d, 2>& foot, const std::array<Quat, 2>& foot_q,
                          double heading, const Eigen::Vector3d& com) {
  out_ = WalkOutput{};
  out_.state = WalkState::Start;
  out_.requested = requested_;
  out_.foot = foot;
  out_.foot_q = foot_q;
  foot_q0_ = foot_q;
  foot_yaw_ = {0.0, 0.0};
  heading0_ = heading;
  stop_requested_ = false;
  state_start_ = t;
  amplitude_start_ = 0.0;
  lift_height_ = p_.swing_height;
  side_ = 1;  // the left foot swings first: the right one is the stance foot
  out_.stance = 1;
  stance_ = foot[1];
  yaw_ = heading0_;
  landing_yaw_ = yaw_;
  liftoff_yaw_ = 0.0;
  step_start_ = t;
  liftoff_ = rot2(yaw_).transpose() * (foot[0] - foot[1]).head<2>();
  swing_offset_ = liftoff_ - Eigen::Vector2d(0.0, side_ * width_);
  swing_offset_velocity_.setZero();
  com_offset_.setZero();
  velocity_error_sum_.setZero();
  velocity_error_count_ = 0;
  landing_correction_ = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  for (auto& side : bias_seen_) side.fill(false);
  for (auto& side : bias_) side.fill(StepError::Zero());
  com_bias_ = rot2(heading).transpose() * (com - 0.5 * (foot[0] + foot[1])).head<2>();
  out_.com = com.head<2>();
}

void WalkBehaviour::request(const Eigen::Vector3d& v) {
  if (!v.allFinite()) throw std::invalid_argument("WalkBehaviour.request: the velocity (vx, vy, yaw rate) must be finite");
  requested_ = v.cwiseMax(-p_.speed_limits).cwiseMin(p_.speed_limits);
  out_.requested = requested_;
  stop_requested_ = false;
  if (out_.state == WalkState::Stiff) out_.state = WalkState::Walk;
}

void WalkBehaviour::request_stop() {
  stop_requested_ = true;
  requested_.setZero();
  out_.requested = requested_;
}

// A step boundary at t0: the swing foot lands and becomes the stance foot; the state machine moves
// on; the next step's velocity and turn are fixed.
void WalkBehaviour::begin_step(double t0, const WalkMeasurement& m) {
  const int swing = side_ > 0 ? 0 : 1, stance = 1 - swing;
  const Eigen::Vector3d old_stance = stance_;
  // the landing foot's measured place against the intended one (the command plus its correction), each
  // in its own stance sole's frame: the robot's heading drifts from the command's while it turns
  if (p_.landing_correction_rate > 0.0 && out_.swing_lifted && m.sole[0].allFinite() && m.sole[1].allFinite() &&
      m.sole_rotation[stance].allFinite()) {
    const Eigen::Matrix3d R_cmd = quat_to_matrix(out_.foot_q[stance]);
    const Eigen::Vector3d measured_sole = m.sole_rotation[stance].transpose() * (m.sole[swing] - m.sole[stance]);
    const Eigen::Vector3d commanded_sole = R_cmd.transpose() * (out_.foot[swing] - stance_);
    const Eigen::Matrix2d Rt = rot2(yaw_).transpose();
    const Eigen::Vector2d commanded = Rt * (out_.foot[swing] - stance_).head<2>();
    const Eigen::Vector2d measured = commanded + Rt * (R_cmd * (measured_sole - commanded_sole)).head<2>();
    const Eigen::Vector2d intended = commanded + landing_correction_[swing];
    landing_correction_[swing] = (landing_correction_[swing] + p_.landing_correction_rate * (measured - intended))
                                     .cwiseMax(-kMaxLandingCorrection)
                                     .cwiseMin(kMaxLandingCorrection);
  }
  stance_ = out_.foot[swing];
  stance_.z() = old_stance.z();
  out_.foot[swing] = stance_;
  foot_yaw_[swing] = landing_yaw_ - heading0_;
  out_.foot_q[swing] = quat_normalize(quat_multiply(yaw_quat(foot_yaw_[swing]), foot_q0_[swing]));
  yaw_ = landing_yaw_;
  liftoff_yaw_ = foot_yaw_[stance];
  out_.landing_offset.setZero();  // the new step's feedback starts from its nominal landing
  side_ = -side_;
  out_.stance = swing;
  ++out_.steps;
  step_start_ = t0;
  // the state machine (at step boundaries only: a stance switch is the only safe moment)
  const double ramp_done = t0 - state_start_ + 1e-9;
  switch (out_.state) {
    case WalkState::Start:
      if (stop_requested_) {
        out_.state = WalkState::Stop;
        amplitude_start_ = out_.amplitude;
        state_start_ = t0;
      } else if (out_.steps >= p_.start_steps) {
        out_.state = WalkState::Walk;
        state_start_ = t0;
      }
      break;
    case WalkState::Walk:
      if (stop_requested_) {
        out_.state = WalkState::Stiff;
        state_start_ = t0;
      }
      break;
    case WalkState::Stiff:
      if (out_.velocity.cwiseAbs().maxCoeff() < kStopSpeed) {
        out_.velocity.setZero();
        out_.state = WalkState::Stop;
        amplitude_start_ = 1.0;
        state_start_ = t0;
      }
      break;
    case WalkState::Stop:
      if (ramp_done >= p_.stop_steps * p_.step_time) {
        out_.state = WalkState::Idle;
        out_.amplitude = 0.0;
        out_.phase = 0.0;
        state_start_ = t0;
        return;
      }
      break;
    case WalkState::Idle: break;
  }
  out_.swing_lifted = out_.state == WalkState::Walk || out_.state == WalkState::Stiff;
  if (out_.swing_lifted) ++out_.lifted_steps;
  // this step's velocity: a first-order approach of the request (zero unless walking)
  const Eigen::Vector3d target = out_.state == WalkState::Walk ? requested_ : Eigen::Vector3d::Zero();
  // the damper: the last lifted step's mean CoM velocity error beyond the deadband is walked along
  out_.compliance_velocity.setZero();
  if (out_.state == WalkState::Walk && p_.compliance > 0.0 && velocity_error_count_ > 0) {
    const Eigen::Vector2d mean = velocity_error_sum_ / velocity_error_count_;
    for (int ax = 0; ax < 2; ++ax)
      out_.compliance_velocity[ax] =
          p_.compliance * std::copysign(std::max(0.0, std::abs(mean[ax]) - p_.compliance_deadband), mean[ax]);
  }
  velocity_error_sum_.setZero();
  velocity_error_count_ = 0;
  for (int i = 0; i < 3; ++i) {
    out_.velocity[i] += (1.0 - std::exp(-p_.velocity_rate[i] * p_.step_time)) * (target[i] - out_.velocity[i]);
    if (i < 2) out_.velocity[i] = std::clamp(out_.velocity[i] + out_.compliance_velocity[i], -p_.speed_limits[i], p_.speed_limits[i]);
    if (target[i] == 0.0 && std::abs(out_.velocity[i]) < kStopSpeed) out_.velocity[i] = 0.0;
  }
  landing_yaw_ = yaw_ + out_.velocity.z() * p_.step_time;
  lift_height_ = std::max(p_.swing_height, p_.sideways_lift * 2.0 * std::abs(out_.velocity.y()) * p_.step_time);
  liftoff_ = rot2(yaw_).transpose() * (old_stance - stance_).head<2>();
  swing_offset_ = liftoff_ - Eigen::Vector2d(0.0, side_ * width_);
  swing_offset_velocity_.setZero();
  // the CoM target goes on from where it is: its offset from the new step's nominal start
  Eigen::Vector2d c, s, cv, sv;
  nominal(0.0, side_, out_.velocity.head<2>(), c, s, cv, sv);
  const double a = out_.state == WalkState::Stop ? amplitude_start_ * std::max(0.0, 1.0 - (t0 - state_start_) / (p_.stop_steps * p_.step_time))
                                                 : (out_.state == WalkState::Start ? out_.amplitude : 1.0);
  com_offset_ = rot2(yaw_).transpose() * (out_.com - stance_.head<2>()) - com_target(c, a);
}

const WalkOutput& WalkBehaviour::update(double t, const WalkMeasurement& m) {
  if (out_.state == WalkState::Idle) return out_;
  const double T = p_.step_time;
  if (t - step_start_ >= T - 1e-9) {
    begin_step(step_start_ + T, m);
    if (out_.state == WalkState::Idle) return out_;
  }
  const double tau = std::max(0.0, t - step_start_);
  const double ph = std::clamp(tau / T, 0.0, 1.0);
  out_.phase = ph;
  double a = 1.0;
  if (out_.state == WalkState::Start)
    a = p_.start_steps > 0 ? amplitude_start_ + (1.0 - amplitude_start_) * std::min(1.0, (t - state_start_) / (p_.start_steps * T))
                           : 1.0;
  else if (out_.state == WalkState::Stop)
    a = amplitude_start_ * std::max(0.0, 1.0 - (t - state_start_) / (p_.stop_steps * T));
  out_.amplitude = a;
  const int swing = side_ > 0 ? 0 : 1, stance = 1 - swing;

  // nominal motion, the sway and the swing path scaled from standing (CoM between the feet) by a
  Eigen::Vector2d c, s, cv, sv, c0, s0, cv0, sv0;
  const Eigen::Vector2d v = out_.velocity.head<2>();
  nominal(ph, side_, v, c, s, cv, sv);
  nominal(0.0, side_, v, c0, s0, cv0, sv0);
  const Eigen::Vector2d s_static(0.0, side_ * width_);
  const Eigen::Vector2d com_nom = com_target(c, a), com_v_nom = a * cv;
  const Eigen::Vector2d path = s_static + a * (s - s_static), path0 = s_static + a * (s0 - s_static);

  // footstep feedback from the measured CoM relative to the measured stance sole
  const Eigen::Matrix2d R = rot2(yaw_);
  const double w = blend(ph);
  const Eigen::Vector2d rel = R.transpose() * (m.com - m.sole[stance]).head<2>();
  const Eigen::Vector2d e_p = rel - com_nom, e_pv = R.transpose() * m.com_velocity.head<2>() - com_v_nom;
  for (int ax = 0; ax < 2; ++ax)
    out_.error.col(ax) << swing_offset_[ax], e_p[ax], swing_offset_velocity_[ax], e_pv[ax];
  // the recurring part of the CoM error (rows 1, 3) at this phase and side, learnt while lifting
  const int bin = static_cast<int>(std::lround(ph * (kBiasBins - 1)));
  StepError& bias = bias_[stance][bin];
  out_.error_bias = bias_seen_[stance][bin] ? bias : StepError::Zero();
  if (out_.swing_lifted && p_.error_bias_rate > 0.0 && out_.error.allFinite()) {
    for (int row : {1, 3})
      bias.row(row) = bias_seen_[stance][bin] ? Eigen::RowVector2d(bias.row(row) + p_.error_bias_rate * (out_.error.row(row) - bias.row(row)))
                                              : Eigen::RowVector2d(out_.error.row(row));
    bias_seen_[stance][bin] = true;
  }
  if (p_.error_bias_rate > 0.0) {
    out_.error.row(1) -= out_.error_bias.row(1);
    out_.error.row(3) -= out_.error_bias.row(3);
  }
  if (out_.swing_lifted && out_.error.allFinite()) {
    velocity_error_sum_ += out_.error.row(3).transpose();
    ++velocity_error_count_;
  }
  // the last lifted step of a stop (velocity decayed to zero) lands beside the stance foot: no feedback
  const bool last_step = out_.state == WalkState::Stiff && out_.velocity.isZero();
  out_.feedback_on = p_.footstep_feedback && out_.swing_lifted && !last_step &&
                     out_.lifted_steps > p_.feedback_after_steps && out_.error.allFinite();
  if (out_.feedback_on && ph >= kFreezePhase) {
    // landing frozen: keep the last tick's adjustment
  } else if (out_.feedback_on) {
    projection_.footstep_adjustment(ph, out_.error, projection_data_);
    const double fade = a * (1.0 - std::exp(-std::pow(tau / (T / 3.0), 2)));
    const double clip = p_.max_footstep_adjustment;
    out_.footstep_adjustment = fade * projection_data_.adjustment;
    const Eigen::Vector2d e_pelvis = out_.error.row(1).transpose();
    const Eigen::Vector2d last = out_.landing_offset;
    out_.landing_offset = fade * (e_pelvis.cwiseMax(-clip).cwiseMin(clip) + projection_data_.adjustment);
    for (int ax = 0; ax < 2; ++ax) {
      const double x = out_.landing_offset[ax];
      out_.landing_offset[ax] = std::copysign(std::max(0.0, std::abs(x) - p_.feedback_deadband), x);
    }
    // a jump of the measured error (a contact switch in the estimate) must not make the foot target jump:
    // the IK would lose its hard tasks following it
    const double max_change = kMaxLandingSpeed * dt_;
    out_.landing_offset = last + (out_.landing_offset - last).cwiseMax(-max_change).cwiseMin(max_change);
    Eigen::Vector2d c1, s1, cv1, sv1;
    nominal(1.0, side_, v, c1, s1, cv1, sv1);
    const double lateral = side_ * (s1.y() + out_.landing_offset.y()), narrowest = kMinWidthFraction * width_;
    if (lateral < narrowest) out_.landing_offset.y() += side_ * (narrowest - lateral);
  } else {
    out_.footstep_adjustment.setZero();
    out_.landing_offset.setZero();
  }

  // swing foot: the nominal path, blended from the lift-off to the (moved) landing
  const Eigen::Vector2d swing_rel =
      out_.swing_lifted ? Eigen::Vector2d(path + (1.0 - w) * (liftoff_ - path0) + w * out_.landing_offset) : liftoff_;
  // the swing error for the next tick: its offset from the nominal path, and that offset's velocity from
  // the blend alone (the landing's own change left out: differencing it would feed the feedback back
  // into itself at every tick)
  swing_offset_ = swing_rel - path;
  const double dw = out_.swing_lifted ? 30.0 * ph * ph * (1.0 - ph) * (1.0 - ph) / T : 0.0;
  swing_offset_velocity_ = dw * (out_.landing_offset - (liftoff_ - path0));
  out_.landing_correction = out_.swing_lifted ? landing_correction_[swing] : Eigen::Vector2d::Zero();
  out_.foot[swing].head<2>() = stance_.head<2>() + R * (swing_rel - w * out_.landing_correction);
  out_.foot[swing].z() = stance_.z() + (out_.swing_lifted ? lift_height_ * lift(ph) : 0.0);
  const double swing_yaw = liftoff_yaw_ + w * (landing_yaw_ - heading0_ - liftoff_yaw_);
  out_.foot_q[swing] = quat_normalize(quat_multiply(yaw_quat(swing_yaw), foot_q0_[swing]));
  out_.foot[stance] = stance_;
  out_.com = stance_.head<2>() + R * (com_nom + (1.0 - w) * com_offset_);
  out_.yaw = heading0_ + 0.5 * (foot_yaw_[stance] + swing_yaw);
  return out_;
}

}  // namespace dshumanoid
