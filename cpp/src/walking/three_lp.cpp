#include "dshumanoid/walking/three_lp.hpp"
#include "dshumanoid/io/format.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {
namespace {

void require_finite_value(double v, const std::string& what) {
  if (!std::isfinite(v)) throw std::invalid_argument(what + " must be finite, got " + format_number(v));
}

void require_positive(double v, const std::string& what) {
  require_finite_value(v, what);
  if (!(v > 0.0)) throw std::invalid_argument(what + " must be positive, got " + format_number(v));
}

void require_non_negative(double v, const std::string& what) {
  require_finite_value(v, what);
  if (v < 0.0) throw std::invalid_argument(what + " must not be negative, got " + format_number(v));
}

void require_finite_vector(const Eigen::Vector2d& v, const char* what, const char* field) {
  for (int i = 0; i < 2; ++i)
    if (!std::isfinite(v[i]))
      throw std::invalid_argument(std::string(what) + " " + field + "[" + std::to_string(i) + "] must be finite, got " +
                                  format_number(v[i]));
}

void require_axis(int a) {
  if (a != 0 && a != 1) throw std::invalid_argument("3LP axis must be 0 (x) or 1 (y), got " + std::to_string(a));
}

void require_phase_time(double duration, double t, const char* phase) {
  require_positive(duration, std::string("3LP ") + phase + " duration");
  require_finite_value(t, std::string("3LP ") + phase + " time t");
  if (t < 0.0 || t > duration * (1.0 + 1e-12))
    throw std::invalid_argument(std::string("3LP ") + phase + " time t must be in [0, duration = " + format_number(duration) +
                                "], got " + format_number(t));
}

// The hip of a leg whose top body is `top`: where the axes of its first two joints on the chain to
// the sole body meet (hip pitch and roll on the iCub; the midpoint of their closest points), or the
// first joint's origin when the second axis is parallel or absent.
Eigen::Vector3d hip_point(const RobotModel& model, const RobotData& data, int top, int sole_body) {
  int second = -1;
  for (int b = sole_body; b != top; b = model.body_parent[b])
    if (model.body_parent[b] == top) second = b;
  const Eigen::Vector3d o1 = data.world_p_body[top];
  if (second < 0) return o1;
  const Eigen::Vector3d a1 = data.world_axis[top], a2 = data.world_axis[second], o2 = data.world_p_body[second];
  const double c = a1.dot(a2), denominator = 1.0 - c * c;
  if (denominator < 1e-9) return o1;
  const Eigen::Vector3d w = o1 - o2;
  const double t1 = (c * a2.dot(w) - a1.dot(w)) / denominator, t2 = (a2.dot(w) - c * a1.dot(w)) / denominator;
  return 0.5 * ((o1 + t1 * a1) + (o2 + t2 * a2));
}

// The falling mode grows as exp(omega t): a long enough phase leaves the doubles.
template <class Matrix>
void require_finite_transition(const Matrix& E, const char* phase, double t) {
  if (!E.allFinite())
    throw std::runtime_error(std::string("3LP ") + phase + " transition over t = " + format_number(t) +
                             " s overflowed (the falling mode grows exponentially): use a shorter phase");
}

// Index names of the augmented states (three_lp.hpp documents the order).
enum Ss { kS = 0, kP, kSd, kPd, kH, kRH, kM, kRM, kF, kT, kWH, kWM };
enum Ds { kDsS = 0, kDsP, kDsSd, kDsPd, kTr, kLd, kDsF, kDsT, kWs, kWtr, kWld };

}  // namespace

void ThreeLpParameters::check() const {
  require_positive(m1, "3LP parameter m1 (upper-body mass)");
  require_positive(m2, "3LP parameter m2 (leg mass)");
  require_positive(h1, "3LP parameter h1 (pelvis height)");
  require_positive(h2, "3LP parameter h2 (leg mass below the hip)");
  require_non_negative(h3, "3LP parameter h3 (upper-body mass above the pelvis)");
  require_non_negative(pw, "3LP parameter pw (half hip width)");
  require_non_negative(I2, "3LP parameter I2 (leg inertia)");
  require_positive(g, "3LP parameter g (gravity)");
  if (!(h2 < h1))
    throw std::invalid_argument("3LP parameter h2 (leg mass below the hip) must be less than h1 (pelvis height): h2 = " +
                                format_number(h2) + ", h1 = " + format_number(h1));
}

void StepTiming::check() const {
  require_positive(step_time, "step timing step_time");
  require_finite_value(double_support_fraction, "step timing double_support_fraction");
  if (double_support_fraction < 0.0 || double_support_fraction >= 1.0)
    throw std::invalid_argument("step timing double_support_fraction must be in [0, 1), got " +
                                format_number(double_support_fraction));
}

Eigen::Vector4d ThreeLpState::axis(int a) const {
  require_axis(a);
  return {swing[a], pelvis[a], swing_velocity[a], pelvis_velocity[a]};
}

void ThreeLpState::set_axis(int a, const Eigen::Vector4d& x) {
  require_axis(a);
  swing[a] = x[0];
  pelvis[a] = x[1];
  swing_velocity[a] = x[2];
  pelvis_velocity[a] = x[3];
}

void ThreeLpState::check(const char* what) const {
  require_finite_vector(swing, what, "swing");
  require_finite_vector(pelvis, what, "pelvis");
  require_finite_vector(swing_velocity, what, "swing_velocity");
  require_finite_vector(pelvis_velocity, what, "pelvis_velocity");
  if (side != 1 && side != -1)
    throw std::invalid_argument(std::string(what) + " side must be +1 (left leg swings) or -1, got " +
                                std::to_string(side));
}

void ThreeLpInputs::check(const char* what) const {
  require_finite_vector(hip_torque, what, "hip_torque");
  require_finite_vector(hip_torque_ramp, what, "hip_torque_ramp");
  require_finite_vector(ankle_torque, what, "ankle_torque");
  require_finite_vector(ankle_torque_ramp, what, "ankle_torque_ramp");
  require_finite_vector(leading_ankle_torque, what, "leading_ankle_torque");
  require_finite_vector(pelvis_force, what, "pelvis_force");
  require_finite_vector(torso_torque, what, "torso_torque");
}

ThreeLpParameters three_lp_parameters_from_robot(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                                                 const std::string& left_sole, const std::string& right_sole, double g) {
  const int soles[2] = {model.frame_id(left_sole), model.frame_id(right_sole)};
  const std::string names[2] = {left_sole, right_sole};
  RobotData data = model.create_data();
  forward_kinematics(model, data, q);  // validates q
  // Top leg body: the child of the floating base on the chain from the sole's body.
  int top[2];
  for (int i = 0; i < 2; ++i) {
    int b = model.frames[soles[i]].body;
    if (b == 0) throw std::invalid_argument("3LP refit: sole frame '" + names[i] + "' is on the floating base, not on a leg");
    while (model.body_parent[b] != 0) b = model.body_parent[b];
    top[i] = b;
  }
  if (top[0] == top[1])
    throw std::invalid_argument("3LP refit: sole frames '" + left_sole + "' and '" + right_sole +
                                "' hang from the same leg (body '" + model.body_names[top[0]] + "')");
  auto in_subtree = [&](int b, int root) {
    for (; b > 0; b = model.body_parent[b])
      if (b == root) return true;
    return false;
  };
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d hip[2], com[2];
  double mass[2] = {0.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    hip[i] = hip_point(model, data, top[i], model.frames[soles[i]].body);
    com[i].setZero();
  }
  Eigen::Vector3d upper_com = Eigen::Vector3d::Zero();
  double upper_mass = 0.0;
  std::vector<Eigen::Vector3d> body_com(model.nbodies);
  for (int b = 0; b < model.nbodies; ++b) {
    body_com[b] = data.world_p_body[b] + data.world_R_body[b] * model.body_com[b];
    const double m = model.body_mass[b];
    int leg = -1;
    for (int i = 0; i < 2; ++i)
      if (in_subtree(b, top[i])) leg = i;
    if (leg < 0) {
      upper_mass += m;
      upper_com += m * body_com[b];
    } else {
      mass[leg] += m;
      com[leg] += m * body_com[b];
    }
  }
  for (int i = 0; i < 2; ++i) {
    if (!(mass[i] > 0.0))
      throw std::invalid_argument("3LP refit: the leg of sole frame '" + names[i] + "' has no mass");
    com[i] /= mass[i];
  }
  if (!(upper_mass > 0.0)) throw std::invalid_argument("3LP refit: the robot has no mass outside its legs");
  upper_com /= upper_mass;
  // Lateral axis: hip to hip, horizontal; the sagittal swing turns about it.
  Eigen::Vector3d lateral = hip[0] - hip[1];
  lateral -= lateral.dot(up) * up;
  const double hip_width = lateral.norm();
  if (!(hip_width > 1e-6))
    throw std::invalid_argument("3LP refit: the hips of '" + left_sole + "' and '" + right_sole + "' coincide");
  lateral /= hip_width;
  double inertia[2] = {0.0, 0.0};
  for (int b = 0; b < model.nbodies; ++b)
    for (int i = 0; i < 2; ++i) {
      if (!in_subtree(b, top[i])) continue;
      const Eigen::Matrix3d I_world = data.world_R_body[b] * model.body_inertia[b] * data.world_R_body[b].transpose();
      const Eigen::Vector3d r = body_com[b] - com[i];
      const Eigen::Vector3d r_perp = r - r.dot(lateral) * lateral;
      inertia[i] += lateral.dot(I_world * lateral) + model.body_mass[b] * r_perp.squaredNorm();
    }
  ThreeLpParameters p;
  p.m2 = 0.5 * (mass[0] + mass[1]);
  p.m1 = model.total_mass - mass[0] - mass[1];
  p.pw = 0.5 * hip_width;
  double h1 = 0.0, h2 = 0.0, hip_height = 0.0;
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d sole = frame_position(model, data, soles[i]);
    h1 += 0.5 * (hip[i] - sole).dot(up);
    h2 += 0.5 * (hip[i] - com[i]).dot(up);
    hip_height += 0.5 * hip[i].dot(up);
  }
  p.h1 = h1;
  p.h2 = h2;
  p.h3 = upper_com.dot(up) - hip_height;
  p.I2 = 0.5 * (inertia[0] + inertia[1]);
  p.g = g;
  p.check();
  return p;
}

ThreeLp::ThreeLp(const ThreeLpParameters& parameters) : p_(parameters) {
  p_.check();
  const double m1 = p_.m1, m2 = p_.m2, h1 = p_.h1, h2 = p_.h2, h3 = p_.h3, I2 = p_.I2, g = p_.g;
  const double M = p_.total_mass();
  // Unknowns (s'', p''); rows: stance-leg moment balance (with the upright torso), swing-leg one.
  Eigen::Matrix2d mass;
  mass << m2 * h2, I2 / h1 + m1 * (h1 + h3) + m2 * (h1 - h2) * (h1 - h2) / h1 + m2 * (h1 - h2),
      -(I2 / h1 + m2 * h2 * h2 / h1), I2 / h1 - m2 * h2 * (1.0 - h2 / h1);
  Eigen::Matrix<double, 2, 5> rhs;  // columns (s, p, H2, M3 + T1, F1)
  rhs << 0.0, g * (M - m2 * h2 / h1), -1.0, 1.0, h1,  //
      m2 * g * h2 / h1, -m2 * g * h2 / h1, 1.0, 0.0, 0.0;
  ss_ = mass.fullPivLu().solve(rhs);
  const double D = 2.0 * I2 / h1 + 2.0 * m2 * (h1 - h2) * (h1 - h2) / h1 + m1 * (h1 + h3);
  ds_ << g * (M - 2.0 * m2 * h2 / h1), m2 * g * h2 / h1, -M * g, 1.0, h1;
  ds_ /= D;
}

double ThreeLp::lateral_hip_offset(int side) const {
  if (side != 1 && side != -1) throw std::invalid_argument("3LP side must be +1 or -1, got " + std::to_string(side));
  return -side * p_.pw * p_.m2 * p_.g * p_.h2 / p_.h1;
}

Eigen::Vector4cd ThreeLp::single_support_eigenvalues() const {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  A(0, 2) = A(1, 3) = 1.0;
  A.block<2, 2>(2, 0) = ss_.leftCols<2>();
  Eigen::Vector4cd ev = Eigen::EigenSolver<Eigen::Matrix4d>(A).eigenvalues();
  std::sort(ev.data(), ev.data() + 4, [](const std::complex<double>& a, const std::complex<double>& b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return ev;
}

Eigen::Vector2d ThreeLp::accelerations(bool double_support, int axis, const ThreeLpState& state,
                                       const ThreeLpInputs& inputs, double duration, double t) const {
  require_axis(axis);
  state.check("3LP state");
  inputs.check("3LP inputs");
  require_phase_time(duration, t, double_support ? "double support" : "single support");
  const Eigen::Vector4d x = state.axis(axis);
  const double ramp = t / duration;
  if (!double_support) {
    double H2 = inputs.hip_torque[axis] + inputs.hip_torque_ramp[axis] * ramp;
    if (axis == 1) H2 += lateral_hip_offset(state.side);
    const double M3 = inputs.ankle_torque[axis] + inputs.ankle_torque_ramp[axis] * ramp;
    Eigen::Matrix<double, 5, 1> v;
    v << x[0], x[1], H2, M3 + inputs.torso_torque[axis], inputs.pelvis_force[axis];
    return ss_ * v;
  }
  const double trailing = (inputs.ankle_torque[axis] + inputs.ankle_torque_ramp[axis]) * (1.0 - ramp);
  const double leading = inputs.leading_ankle_torque[axis] * ramp;
  Eigen::Matrix<double, 5, 1> v;
  v << x[1], x[0], ramp * x[0], trailing + leading + inputs.torso_torque[axis], inputs.pelvis_force[axis];
  return {0.0, ds_.dot(v)};
}

SingleSupportMatrix ThreeLp::single_support_system(double duration) const {
  require_positive(duration, "3LP single support duration");
  SingleSupportMatrix A = SingleSupportMatrix::Zero();
  A(kS, kSd) = A(kP, kPd) = 1.0;
  for (int r = 0; r < 2; ++r) {  // r 0: s'', 1: p''
    const int row = kSd + r;
    A(row, kS) = ss_(r, 0);
    A(row, kP) = ss_(r, 1);
    A(row, kH) = A(row, kWH) = ss_(r, 2);
    A(row, kM) = A(row, kWM) = A(row, kT) = ss_(r, 3);
    A(row, kF) = ss_(r, 4);
  }
  A(kWH, kRH) = A(kWM, kRM) = 1.0 / duration;
  return A;
}

DoubleSupportMatrix ThreeLp::double_support_system(double duration) const {
  require_positive(duration, "3LP double support duration");
  DoubleSupportMatrix A = DoubleSupportMatrix::Zero();
  A(kDsP, kDsPd) = 1.0;
  A(kDsPd, kDsP) = ds_(0);
  A(kDsPd, kDsS) = ds_(1);
  A(kDsPd, kWs) = ds_(2);
  A(kDsPd, kTr) = A(kDsPd, kWld) = A(kDsPd, kDsT) = ds_(3);
  A(kDsPd, kWtr) = -ds_(3);  // trailing ankle M_tr(0) (1 - tau)
  A(kDsPd, kDsF) = ds_(4);
  A(kWs, kDsS) = A(kWtr, kTr) = A(kWld, kLd) = 1.0 / duration;
  return A;
}

SingleSupportMatrix ThreeLp::single_support_transition(double duration, double t) const {
  require_phase_time(duration, t, "single support");
  const SingleSupportMatrix E = (single_support_system(duration) * t).exp();
  require_finite_transition(E, "single support", t);
  return E;
}

DoubleSupportMatrix ThreeLp::double_support_transition(double duration, double t) const {
  require_phase_time(duration, t, "double support");
  const DoubleSupportMatrix E = (double_support_system(duration) * t).exp();
  require_finite_transition(E, "double support", t);
  return E;
}

Eigen::Matrix<double, kSingleSupportStates, 1> ThreeLp::single_support_initial(int axis, const ThreeLpState& start,
                                                                             const ThreeLpInputs& inputs) const {
  require_axis(axis);
  start.check("3LP single-support start");
  inputs.check("3LP inputs");
  Eigen::Matrix<double, kSingleSupportStates, 1> z = Eigen::Matrix<double, kSingleSupportStates, 1>::Zero();
  z.head<4>() = start.axis(axis);
  z[kH] = inputs.hip_torque[axis] + (axis == 1 ? lateral_hip_offset(start.side) : 0.0);
  z[kRH] = inputs.hip_torque_ramp[axis];
  z[kM] = inputs.ankle_torque[axis];
  z[kRM] = inputs.ankle_torque_ramp[axis];
  z[kF] = inputs.pelvis_force[axis];
  z[kT] = inputs.torso_torque[axis];
  return z;
}

Eigen::Matrix<double, kDoubleSupportStates, 1> ThreeLp::double_support_initial(int axis, const ThreeLpState& touchdown,
                                                                             const ThreeLpInputs& inputs) const {
  require_axis(axis);
  touchdown.check("3LP double-support start");
  inputs.check("3LP inputs");
  Eigen::Matrix<double, kDoubleSupportStates, 1> z = Eigen::Matrix<double, kDoubleSupportStates, 1>::Zero();
  z.head<4>() = touchdown.axis(axis);
  z[kTr] = inputs.ankle_torque[axis] + inputs.ankle_torque_ramp[axis];
  z[kLd] = inputs.leading_ankle_torque[axis];
  z[kDsF] = inputs.pelvis_force[axis];
  z[kDsT] = inputs.torso_torque[axis];
  return z;
}

ThreeLpState ThreeLp::single_support(const ThreeLpState& start, const ThreeLpInputs& inputs, double duration,
                                     double t) const {
  const SingleSupportMatrix E = single_support_transition(duration, t);
  ThreeLpState out = start;
  for (int a = 0; a < 2; ++a) out.set_axis(a, (E * single_support_initial(a, start, inputs)).head<4>());
  return out;
}

ThreeLpState ThreeLp::double_support(const ThreeLpState& touchdown, const ThreeLpInputs& inputs, double duration,
                                     double t) const {
  const DoubleSupportMatrix E = double_support_transition(duration, t);
  ThreeLpState out = touchdown;
  for (int a = 0; a < 2; ++a) out.set_axis(a, (E * double_support_initial(a, touchdown, inputs)).head<4>());
  return out;
}

ThreeLpState ThreeLp::relabel(const ThreeLpState& end) {
  end.check("3LP state to relabel");
  ThreeLpState next;
  next.swing = -end.swing;
  next.pelvis = end.pelvis - end.swing;
  next.swing_velocity.setZero();
  next.pelvis_velocity = end.pelvis_velocity;
  next.side = -end.side;
  return next;
}

ThreeLpStep ThreeLp::step(const ThreeLpState& start, const ThreeLpInputs& inputs, const StepTiming& timing) const {
  timing.check();
  ThreeLpStep out;
  out.touchdown = single_support(start, inputs, timing.single_support(), timing.single_support());
  out.end = timing.double_support() > 0.0
                ? double_support(out.touchdown, inputs, timing.double_support(), timing.double_support())
                : out.touchdown;
  out.next = relabel(out.end);
  return out;
}

ThreeLpState ThreeLp::state_at(const ThreeLpState& start, const ThreeLpInputs& inputs, const StepTiming& timing,
                               double phase) const {
  timing.check();
  require_finite_value(phase, "3LP step phase");
  if (phase < 0.0 || phase > 1.0) throw std::invalid_argument("3LP step phase must be in [0, 1], got " + format_number(phase));
  const double t = phase * timing.step_time, t_ss = timing.single_support();
  if (t <= t_ss) return single_support(start, inputs, t_ss, t);
  const ThreeLpState touchdown = single_support(start, inputs, t_ss, t_ss);
  return double_support(touchdown, inputs, timing.double_support(), std::min(t - t_ss, timing.double_support()));
}

}  // namespace dshumanoid
