#include "dshumanoid/walking/time_projection.hpp"
#include "dshumanoid/io/format.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace dshumanoid {
namespace {

// Error-system columns of the augmented single-support state (three_lp.hpp): H2 constant and ramp.
constexpr int kHipConstant = 4, kHipRamp = 5;

[[noreturn]] void bad_phase(double phase) {
  throw std::invalid_argument("time projection phase must be in [0, 1], got " + format_number(phase));
}

}  // namespace

void TimeProjectionSettings::check() const {
  timing.check();
  if (!std::isfinite(lqr_exponent))
    throw std::invalid_argument("time projection lqr_exponent must be finite, got " + format_number(lqr_exponent));
  if (!(max_adjustment > 0.0) || !std::isfinite(max_adjustment))
    throw std::invalid_argument("time projection max_adjustment must be positive and finite, got " + format_number(max_adjustment));
  if (table_size < 2 || table_size > kMaxTableSize)
    throw std::invalid_argument("time projection table_size must be in [2, " + std::to_string(kMaxTableSize) + "], got " +
                                std::to_string(table_size));
  if (max_riccati_iterations < 1 || max_riccati_iterations > kMaxRiccatiIterations)
    throw std::invalid_argument("time projection max_riccati_iterations must be in [1, " +
                                std::to_string(kMaxRiccatiIterations) + "], got " + std::to_string(max_riccati_iterations));
  if (!(riccati_tolerance > 0.0) || !std::isfinite(riccati_tolerance))
    throw std::invalid_argument("time projection riccati_tolerance must be positive and finite, got " +
                                format_number(riccati_tolerance));
}

TimeProjection::TimeProjection(const ThreeLp& model, const TimeProjectionSettings& settings) : settings_(settings) {
  settings_.check();
  const ThreeLpParameters& p = model.parameters();
  const double t_ss = settings_.timing.single_support(), t_ds = settings_.timing.double_support();
  const double T = settings_.timing.step_time;

  // Single support of the error system: x(t) = Ex x0 + Eh h + Er r.
  auto ss_blocks = [&](double t, Eigen::Matrix4d& Ex, Eigen::Vector4d& Eh, Eigen::Vector4d& Er) {
    const SingleSupportMatrix E = model.single_support_transition(t_ss, t);
    Ex = E.topLeftCorner<4, 4>();
    Eh = E.block<4, 1>(0, kHipConstant);
    Er = E.block<4, 1>(0, kHipRamp);
  };
  auto ds_block = [&](double t) -> Eigen::Matrix4d {
    if (t <= 0.0) return Eigen::Matrix4d::Identity();
    return model.double_support_transition(t_ds, t).topLeftCorner<4, 4>();
  };
  Eigen::Matrix4d Ex;
  Eigen::Vector4d Eh, Er;
  ss_blocks(t_ss, Ex, Eh, Er);
  const double ramp_effect = Er[2];  // landing swing velocity per unit ramp
  if (!(std::abs(ramp_effect) > 1e-12))
    throw std::runtime_error("time projection: the hip-torque ramp does not move the landing velocity (" +
                             format_number(ramp_effect) + ")");
  Lx_ = -Ex.row(2) / ramp_effect;
  Lh_ = -Eh[2] / ramp_effect;
  const Eigen::Matrix4d A_td = Ex + Er * Lx_;
  const Eigen::Vector4d B_td = Eh + Er * Lh_;
  Eigen::Matrix4d J;  // relabel: (s, p, s', p') -> (-s, p - s, 0, p')
  J << -1, 0, 0, 0, -1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1;
  const Eigen::Matrix4d D = ds_block(t_ds);
  A_ = J * D * A_td;
  B_ = J * D * B_td;

  // LQR weights on z = [p - s, p, s', p'] = Tz x.
  Eigen::Matrix4d Tz;
  Tz << -1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  const Eigen::Vector4d qz(1.0 / (p.h1 * p.h1), 1.0 / (p.h1 * p.h1), 1.0 / (p.g * p.h1), 1.0 / (p.g * p.h1));
  const Eigen::Matrix4d Q = Tz.transpose() * qz.asDiagonal() * Tz;
  const double Mg = p.total_mass() * p.g;
  const double R = std::pow(10.0, settings_.lqr_exponent) / (Mg * Mg);
  Eigen::Matrix4d P = Q;
  double change = 0.0;
  bool converged = false;
  for (iterations_ = 1; iterations_ <= settings_.max_riccati_iterations; ++iterations_) {
    const double s = R + B_.dot(P * B_);
    const Eigen::RowVector4d K = (B_.transpose() * P * A_) / s;
    Eigen::Matrix4d next = Q + A_.transpose() * P * (A_ - B_ * K);
    next = 0.5 * (next + next.transpose());
    change = (next - P).cwiseAbs().maxCoeff() / std::max(next.cwiseAbs().maxCoeff(), 1e-300);
    P = next;
    if (!std::isfinite(change)) break;
    if (change <= settings_.riccati_tolerance) {
      converged = true;
      break;
    }
  }
  if (!converged)
    throw std::runtime_error("time projection: the Riccati iteration did not converge in " +
                             std::to_string(settings_.max_riccati_iterations) + " iterations (last relative change " +
                             format_number(change) + ", riccati_tolerance " + format_number(settings_.riccati_tolerance) + ")");
  P_ = P;
  K_ = (B_.transpose() * P_ * A_) / (R + B_.dot(P_ * B_));
  const double radius = closed_loop_eigenvalues().cwiseAbs().maxCoeff();
  if (!(radius < 1.0))
    throw std::runtime_error("time projection: the LQR closed loop is not stable (spectral radius " + format_number(radius) + ")");

  // Closed-loop transition from the step start to t in single support: inputs h = -K x0 and
  // r = L_x x0 + L_h h ride along as states.
  auto closed_loop_to = [&](double t) -> Eigen::Matrix4d {
    Eigen::Matrix4d Ex_t;
    Eigen::Vector4d Eh_t, Er_t;
    ss_blocks(t, Ex_t, Eh_t, Er_t);
    return Ex_t - Eh_t * K_ + Er_t * (Lx_ - Lh_ * K_);
  };
  const Eigen::RowVector4d select(1.0, -1.0, 0.0, 0.0);  // landing swing - pelvis
  const Eigen::RowVector4d landing = select * (A_td - B_td * K_);
  const int n = settings_.table_size;
  table_.resize(n, 4);
  for (int i = 0; i < n; ++i) {
    const double t = T * static_cast<double>(i) / (n - 1);
    if (std::abs(t - t_ss) <= 1e-9 * T) {
      table_.row(i) = select;  // touch-down: the limit of both sides
    } else if (t < t_ss) {
      table_.row(i) = closed_loop_to(t).transpose().fullPivLu().solve(landing.transpose()).transpose();
    } else {
      table_.row(i) = ds_block(t - t_ss).transpose().fullPivLu().solve(select.transpose()).transpose();
    }
  }
}

Eigen::Vector4cd TimeProjection::closed_loop_eigenvalues() const {
  Eigen::Vector4cd ev = Eigen::EigenSolver<Eigen::Matrix4d>(closed_loop()).eigenvalues();
  std::sort(ev.data(), ev.data() + 4,
            [](const std::complex<double>& a, const std::complex<double>& b) { return std::abs(a) > std::abs(b); });
  return ev;
}

Eigen::RowVector4d TimeProjection::gain(double phase) const {
  if (!(phase >= 0.0 && phase <= 1.0)) bad_phase(phase);  // NaN fails both
  const double u = phase * static_cast<double>(table_.rows() - 1);
  const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), table_.rows() - 2);
  const double w = u - static_cast<double>(i);
  return (1.0 - w) * table_.row(i) + w * table_.row(i + 1);
}

void TimeProjection::footstep_adjustment(double phase, const StepError& error, TimeProjectionData& data) const {
  for (int a = 0; a < 2; ++a)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(error(r, a)))
        throw std::invalid_argument("time projection error[" + std::to_string(r) + ", " + std::to_string(a) +
                                    "] must be finite, got " + format_number(error(r, a)));
  data.gain = gain(phase);
  data.phase = phase;
  data.raw_adjustment = (data.gain * error).transpose();
  const double limit = settings_.max_adjustment;
  for (int a = 0; a < 2; ++a) {
    data.adjustment[a] = std::clamp(data.raw_adjustment[a], -limit, limit);
    data.clipped[a] = data.adjustment[a] != data.raw_adjustment[a];
  }
}

Eigen::Vector2d TimeProjection::footstep_adjustment(double phase, const StepError& error) const {
  TimeProjectionData data;
  footstep_adjustment(phase, error, data);
  return data.adjustment;
}

}  // namespace dshumanoid
