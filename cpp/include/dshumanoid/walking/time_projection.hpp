#pragma once
// Time-projection footstep control on the 3LP model (Faraji et al., the reference's walking):
//
// 1. Step-to-step error map of one axis (x and y have the same linear block; the hip offsets only
//    move the nominal gait): the error x = [swing - stance, pelvis - stance, swing velocity, pelvis
//    velocity] at a step start, the swing-hip torque H2 = h + r t/T_ss as input. The ramp r is spent
//    on a zero landing velocity (r = L_x x + L_h h), leaving h; then double support and the relabel:
//    x+ = A x + B h.
// 2. Discrete LQR on it, by Riccati iteration: weights on z = [pelvis - swing, pelvis - stance,
//    swing velocity, pelvis velocity], Q = diag(1/h1^2, 1/h1^2, 1/(g h1), 1/(g h1)), R = 10^c / (M g)^2
//    (the 3LP code's Qx and R, c = 1.1): h = -K x.
// 3. Projection: the error x(t) measured at time t of the step is taken back to the start-of-step
//    error x0 that the LQR policy would have carried to it, x(t) = M(t) x0 (M: the closed-loop
//    transition, inputs included), and the landing it leads to is predicted, x(T_ss) = M(T_ss) x0.
//    The output is the change of the swing foot's landing position relative to the pelvis,
//    [1, -1, 0, 0] x(T_ss) = K(t) x(t) with K(t) = [1, -1, 0, 0] M(T_ss) M(t)^-1: a phase-varying
//    gain on [swing - stance, pelvis - stance, swing velocity, pelvis velocity]. At touch-down K is
//    [1, -1, 0, 0] (the foot is where it is); in double support the landing is recovered from the
//    double-support state. Only that footstep is fed back (a position-controlled robot keeps its clock).
//
// The gain is tabulated over the phase at construction for the given step time and double-support
// fraction and linearly interpolated at run time: gain() and footstep_adjustment() allocate nothing.

#include <Eigen/Core>
#include <array>

#include "dshumanoid/walking/three_lp.hpp"

namespace dshumanoid {

struct TimeProjectionSettings {
  // Bounds that keep a construction to seconds (each table row is one matrix exponential).
  static constexpr int kMaxTableSize = 100000;
  static constexpr int kMaxRiccatiIterations = 1000000;

  StepTiming timing;              // step time 0.4 s, no double support (the reference's)
  double lqr_exponent = 1.1;      // c in R = 10^c / (M g)^2 (the 3LP code's)
  double max_adjustment = 0.1;    // footstep change clipped to +-this per axis [m] (the reference's)
  int table_size = 201;           // gain samples over the phase [0, 1], in [2, kMaxTableSize]
  int max_riccati_iterations = 10000;  // in [1, kMaxRiccatiIterations]
  double riccati_tolerance = 1e-12;  // convergence: max |P_k+1 - P_k| <= tolerance max |P_k+1|

  /// std::invalid_argument naming the field.
  void check() const;
};

/// Errors per axis: rows [swing - stance, pelvis - stance, swing velocity, pelvis velocity] (measured
/// minus the nominal gait's) [m, m/s], columns x, y.
using StepError = Eigen::Matrix<double, 4, 2>;

/// The last footstep_adjustment call (per caller; written without allocating).
struct TimeProjectionData {
  double phase = 0.0;
  Eigen::RowVector4d gain = Eigen::RowVector4d::Zero();          // K(phase)
  Eigen::Vector2d raw_adjustment = Eigen::Vector2d::Zero();      // K e per axis, unclipped [m]
  Eigen::Vector2d adjustment = Eigen::Vector2d::Zero();          // clipped [m]
  std::array<bool, 2> clipped{false, false};                     // per axis
};

class TimeProjection {
 public:
  /// Builds the step map, solves the LQR (std::runtime_error naming the iteration count and the last
  /// relative change when the Riccati iteration does not converge, or when the closed loop is not
  /// stable), and tabulates K(phase). std::invalid_argument naming the field on bad settings.
  explicit TimeProjection(const ThreeLp& model, const TimeProjectionSettings& settings = {});

  const TimeProjectionSettings& settings() const { return settings_; }
  /// Step-to-step error map x+ = A x + B h (per axis).
  const Eigen::Matrix4d& step_matrix() const { return A_; }
  const Eigen::Vector4d& step_input() const { return B_; }
  /// The zero-landing-velocity ramp r = L_x x + L_h h.
  const Eigen::RowVector4d& ramp_state_gain() const { return Lx_; }
  double ramp_torque_gain() const { return Lh_; }
  /// LQR gain: h = -K x [N m per m, N m per m/s].
  const Eigen::RowVector4d& lqr_gain() const { return K_; }
  /// Riccati solution P (in x coordinates) and the iterations it took.
  const Eigen::Matrix4d& riccati_solution() const { return P_; }
  int riccati_iterations() const { return iterations_; }
  /// A - B K and its eigenvalues (one is 0: the new swing foot starts at rest).
  Eigen::Matrix4d closed_loop() const { return A_ - B_ * K_; }
  Eigen::Vector4cd closed_loop_eigenvalues() const;
  /// Row i: K at phase i / (table_size - 1).
  const Eigen::Matrix<double, Eigen::Dynamic, 4>& gain_table() const { return table_; }

  /// K(phase), phase in [0, 1] of the step (std::invalid_argument otherwise); no allocation.
  Eigen::RowVector4d gain(double phase) const;
  /// Change of the swing foot's landing position relative to the pelvis per axis, K(phase) e,
  /// clipped to +-max_adjustment [m]; std::invalid_argument for a bad phase or a non-finite error.
  /// No allocation.
  Eigen::Vector2d footstep_adjustment(double phase, const StepError& error) const;
  void footstep_adjustment(double phase, const StepError& error, TimeProjectionData& data) const;

 private:
  TimeProjectionSettings settings_;
  Eigen::Matrix4d A_, P_;
  Eigen::Vector4d B_;
  Eigen::RowVector4d K_, Lx_;
  double Lh_ = 0.0;
  int iterations_ = 0;
  Eigen::Matrix<double, Eigen::Dynamic, 4> table_;
};

}  // namespace dshumanoid
