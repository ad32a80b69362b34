#include "dshumanoid/ds/grasp_ds.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/quaternion_ds.hpp"
#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {
namespace {

const char* hand_name(int h) { return h == kLeft ? "left" : "right"; }

// what: e.g. "left hand grasp"; strings are built only on failure (hot path).
void check_pose(const Pose& p, const char* hand, const char* what) {
  require_finite(p.x, hand, what);
  require_finite(p.q, hand, what);
  if (std::abs(p.q.norm() - 1.0) > 1e-6)
    throw std::invalid_argument(std::string(hand) + what + " quaternion must be unit (w, x, y, z), norm " +
                                std::to_string(p.q.norm()));
}

void check_dt(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be positive and finite, got " + std::to_string(dt));
}

}  // namespace

void SyncVariable::step(double target, double rate, double dt) {
  check_dt(dt);
  if (!(rate > 0.0)) throw std::invalid_argument("sync rate must be positive");
  const double e0 = tau - target;
  const double c = tau_dot + rate * e0;
  const double decay = std::exp(-rate * dt);
  tau = target + (e0 + c * dt) * decay;
  tau_dot = (tau_dot - rate * c * dt) * decay;
  if (tau < 0.0 || tau > 1.0) {
    tau = std::clamp(tau, 0.0, 1.0);
    tau_dot = 0.0;
  }
}

GraspDs::GraspDs(const GraspDsParameters& parameters) : p_(parameters) {
  for (int h = 0; h < 2; ++h) {
    require_symmetric_negative_definite(p_.A_x[h], 3, std::string("grasp-DS A_x of the ") + hand_name(h) + " hand (condition 5)");
    require_symmetric_negative_definite(p_.A_q[h], 3, std::string("grasp-DS A_q of the ") + hand_name(h) + " hand (condition 8)");
  }
  if (!(p_.sync_rate > 0.0) || !std::isfinite(p_.sync_rate))
    throw std::invalid_argument("grasp-DS sync_rate must be positive, got " + std::to_string(p_.sync_rate));
}

Eigen::Vector3d GraspDs::position_velocity(const Eigen::Vector3d& x, const Eigen::Vector3d& x_v,
                                           const Eigen::Vector3d& xdot_v, const Eigen::Vector3d& x_star,
                                           double tau, double tau_dot, const Eigen::Matrix3d& A) {
  // eq. 3 rearranged: the attractor a = tau x_v + (1 - tau) x* moves at a_dot.
  const Eigen::Vector3d a = tau * x_v + (1.0 - tau) * x_star;
  const Eigen::Vector3d a_dot = tau * xdot_v + tau_dot * (x_v - x_star);
  return a_dot + A * (x - a);
}

Eigen::Vector3d GraspDs::orientation_velocity(const Quat& q, const Quat& q_v, const Eigen::Vector3d& w_v,
                                              const Quat& q_star, int tau_q, const Eigen::Matrix3d& A) {
  if (tau_q == 1) return w_v + A * orientation_error(q, q_v);
  return A * orientation_error(q, q_star);
}

std::array<Twist, 2> GraspDs::velocity(const GraspDsState& state, const GraspTargets& targets) const {
  std::array<Twist, 2> out;
  for (int h = 0; h < 2; ++h) {
    const char* hand = h == kLeft ? "left hand" : "right hand";
    check_pose(state.hand[h], hand, " desired pose");
    check_pose(targets.grasp[h], hand, " grasp");
    check_pose(targets.standing[h], hand, " standing");
    require_finite(targets.grasp_twist[h].v, hand, " grasp velocity");
    require_finite(targets.grasp_twist[h].w, hand, " grasp angular velocity");
    out[h].v = position_velocity(state.hand[h].x, targets.grasp[h].x, targets.grasp_twist[h].v, targets.standing[h].x,
                                 state.tau_x.tau, state.tau_x.tau_dot, p_.A_x[h]);
    out[h].w = orientation_velocity(state.hand[h].q, targets.grasp[h].q, targets.grasp_twist[h].w, targets.standing[h].q,
                                    state.tau_q, p_.A_q[h]);
  }
  return out;
}

std::array<Twist, 2> GraspDs::step(GraspDsState& state, const GraspTargets& targets, double dt) const {
  check_dt(dt);
  state.tau_q = targets.reachable ? 1 : 0;
  const std::array<Twist, 2> twist = velocity(state, targets);
  for (int h = 0; h < 2; ++h) {
    state.hand[h].x += twist[h].v * dt;  // eq. 16
    state.hand[h].q = quat_normalize(quat_integrate(state.hand[h].q, twist[h].w, dt));
  }
  state.tau_x.step(targets.reachable ? 1.0 : 0.0, p_.sync_rate, dt);
  return twist;
}

GraspPoints box_grasp_points(const BoxGraspParameters& parameters, BoxGraspState& state,
                             const Pose& virtual_object, const Twist& virtual_object_twist,
                             const Eigen::Vector3d& left_hand, const Eigen::Vector3d& right_hand,
                             const Eigen::Vector3d& forward, bool closing, double dt) {
  check_dt(dt);
  check_pose(virtual_object, "virtual object", "");
  require_finite(virtual_object_twist.v, "virtual object velocity");
  require_finite(virtual_object_twist.w, "virtual object angular velocity");
  require_finite(left_hand, "left hand position");
  require_finite(right_hand, "right hand position");
  require_finite(forward, "forward direction");
  if (!(parameters.size.minCoeff() > 0.0)) throw std::invalid_argument("box size must be positive");
  if (!std::isfinite(parameters.hand_drop)) throw std::invalid_argument("box hand_drop must be finite");
  if (!std::isfinite(parameters.support_clearance)) throw std::invalid_argument("box support_clearance must be finite");
  if (forward.norm() < 1e-9) throw std::invalid_argument("forward direction must be non-zero");
  const Eigen::Matrix3d R = quat_to_matrix(virtual_object.q);
  const Eigen::Vector3d fwd = forward.normalized();
  Eigen::Vector3d across = left_hand - right_hand;
  if (across.norm() < 1e-9) across = Eigen::Vector3d::UnitZ().cross(fwd);  // the robot's left
  across.normalize();

  // Grasp the two faces whose normal is best aligned with the hands, with hysteresis.
  Eigen::Vector3d score;
  for (int i = 0; i < 3; ++i) score[i] = std::abs(R.col(i).dot(across));
  int best;
  score.maxCoeff(&best);
  if (state.axis >= 0 && state.axis < 3 && score[best] < score[state.axis] + parameters.axis_hysteresis) best = state.axis;
  state.axis = best;
  const Eigen::Vector3d n = R.col(best) * (R.col(best).dot(across) >= 0.0 ? 1.0 : -1.0);  // toward the left hand

  // Approach offset: relaxes to 0 at closing_rate while closing, back to full otherwise.
  const double k = parameters.closing_rate;
  const double expansion_dot = closing ? -k * state.expansion : k * (1.0 - state.expansion);
  const double half = 0.5 * parameters.size[best] + parameters.approach_offset * state.expansion;
  const double half_dot = parameters.approach_offset * expansion_dot;

  // Grasp frame x: the other object axis nearest to the robot's forward direction.
  int other = -1;
  double other_score = -1.0;
  for (int i = 0; i < 3; ++i) {
    if (i == best) continue;
    if (std::abs(R.col(i).dot(fwd)) > other_score) other_score = std::abs(R.col(i).dot(fwd)), other = i;
  }
  const Eigen::Vector3d x_axis = R.col(other) * (R.col(other).dot(fwd) >= 0.0 ? 1.0 : -1.0);

  GraspPoints out;
  out.axis = best;
  for (int h = 0; h < 2; ++h) {
    const double side = h == kLeft ? 1.0 : -1.0;
    Eigen::Matrix3d R_grasp;
    const Eigen::Vector3d z_axis = -side * n;  // palm normal into the object
    R_grasp.col(0) = x_axis;
    R_grasp.col(1) = z_axis.cross(x_axis);
    R_grasp.col(2) = z_axis;
    // the grasp frames' y: up for the left hand, down for the right (a box upright): "below" is -side y
    const Eigen::Vector3d face = side * half * n, down = -side * R_grasp.col(1);
    double drop = parameters.hand_drop;
    if (drop > 0.0 && down.z() < -1e-6) {
      // no lower than support_clearance above the object's lowest point: the hand must not land on its support
      const double bottom = -0.5 * (R.row(2).transpose().cwiseAbs().dot(parameters.size));
      drop = std::min(drop, std::max(0.0, (face.z() - bottom - parameters.support_clearance) / -down.z()));
    }
    const Eigen::Vector3d r = face + drop * down;
    out.pose[h].x = virtual_object.x + r;
    out.twist[h].v = virtual_object_twist.v + virtual_object_twist.w.cross(r) + side * half_dot * n;
    out.twist[h].w = virtual_object_twist.w;
    out.pose[h].q = quat_from_matrix(R_grasp * parameters.grasp_R_hand[h]);
  }
  state.expansion = closing ? state.expansion * std::exp(-k * dt) : 1.0 - (1.0 - state.expansion) * std::exp(-k * dt);
  return out;
}

}  // namespace dshumanoid
