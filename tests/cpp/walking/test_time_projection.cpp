// Time-projection control: with the paper's iCub (T 0.4 s, no double support, c 1.1) K(phase)
// reproduces the reference's table within 0.06, the closed-loop step-to-step eigenvalues are below 0.3,
// other step times need other gains (K2 at phase 0: 1.50 / 4.13 at T 0.3 / 0.5 s), the projection is
// consistent with the model (a perturbed step, fed back at any phase, lands where the LQR policy
// puts it), double support is handled, bad settings and a Riccati iteration that does not converge
// give named errors, and the run-time call allocates nothing.
//
// This binary links tests/cpp/support/allocation_counter.cpp (counting operator new and malloc).

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dshumanoid/walking/gait.hpp"
#include "dshumanoid/walking/time_projection.hpp"
#include "support/allocation_counter.hpp"
#include "support/expect_error.hpp"

namespace {

using dshumanoid::StepError;
using dshumanoid::ThreeLp;
using dshumanoid::TimeProjection;
using dshumanoid::TimeProjectionData;
using dshumanoid::TimeProjectionSettings;

TimeProjectionSettings timing(double step_time, double ds_fraction) {
  TimeProjectionSettings s;
  s.timing.step_time = step_time;
  s.timing.double_support_fraction = ds_fraction;
  return s;
}

// The reference's gain table (Walking.cpp's fit for the 27.6 kg iCub, T 0.4 s, no double support,
// c 1.1) on [swing - stance, pelvis - stance, swing velocity, pelvis velocity].
TEST(TimeProjection, ReproducesTheReferenceTable) {
  const TimeProjection tp(ThreeLp{});
  const struct {
    double phase;
    Eigen::RowVector4d K;
  } table[] = {{0.0, {0.229, 2.539, 0.033, 0.640}}, {0.5, {0.099, 0.796, 0.015, 0.292}}, {1.0, {0.999, -0.993, 0.015, -0.028}}};
  for (const auto& row : table) {
    const Eigen::RowVector4d K = tp.gain(row.phase);
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(K[j], row.K[j], 0.06) << "phase " << row.phase << " entry " << j;
  }
  // and the model's own values to 3 digits (recomputed independently from the 3LP equations)
  EXPECT_LT((tp.gain(0.0) - Eigen::RowVector4d(0.243, 2.481, 0.0335, 0.651)).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((tp.gain(0.5) - Eigen::RowVector4d(0.093, 0.754, 0.0145, 0.289)).cwiseAbs().maxCoeff(), 1.5e-3);
  EXPECT_EQ(tp.gain(1.0), Eigen::RowVector4d(1.0, -1.0, 0.0, 0.0));
}

TEST(TimeProjection, ClosedLoopShrinksErrorsFast) {
  const TimeProjection tp(ThreeLp{});
  const Eigen::Vector4cd ev = tp.closed_loop_eigenvalues();
  for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(ev[i]), 0.3) << i;
  EXPECT_NEAR(std::abs(ev[0]), 0.254, 2e-3);  // errors shrink ~4x per step
  EXPECT_NEAR(std::abs(ev[3]), 0.0, 1e-9);   // the new swing foot starts at rest
  EXPECT_GT(tp.riccati_iterations(), 1);
  // The Riccati solution satisfies its equation.
  const auto& A = tp.step_matrix();
  const auto& B = tp.step_input();
  const auto& P = tp.riccati_solution();
  const auto& K = tp.lqr_gain();
  const double R = std::pow(10.0, 1.1) / std::pow(ThreeLp{}.parameters().total_mass() * 9.81, 2);
  const Eigen::Matrix4d residual = P - A.transpose() * P * A + A.transpose() * P * B * K;
  Eigen::Matrix4d Tz;
  Tz << -1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  const Eigen::Vector4d qz(1 / (0.49 * 0.49), 1 / (0.49 * 0.49), 1 / (9.81 * 0.49), 1 / (9.81 * 0.49));
  EXPECT_LT((residual - Tz.transpose() * qz.asDiagonal() * Tz).cwiseAbs().maxCoeff(), 1e-9 * P.cwiseAbs().maxCoeff());
  EXPECT_LT((K - B.transpose() * P * A / (R + B.dot(P * B))).cwiseAbs().maxCoeff(), 1e-9 * K.cwiseAbs().maxCoeff());
}

TEST(TimeProjection, EveryStepTimeHasItsOwnGains) {
  const ThreeLp model;
  const TimeProjection fast(model, timing(0.3, 0.0)), slow(model, timing(0.5, 0.0));
  EXPECT_NEAR(fast.gain(0.0)[1], 1.50, 0.02);
  EXPECT_NEAR(slow.gain(0.0)[1], 4.13, 0.02);
  EXPECT_GT(std::abs(fast.gain(0.5)[1] - slow.gain(0.5)[1]), 0.3);
}

// The projection is the model's: perturb a nominal step at time t, feed the foot back with K(t),
// and the swing foot lands where the LQR policy (applied from the step start to the projected error)
// would have put it, whatever t.
TEST(TimeProjection, GainIsTheProjectedPolicysLanding) {
  const ThreeLp model;
  for (double ds : {0.0, 0.2}) {
    const TimeProjection tp(model, timing(0.4, ds));
    const double t_ss = tp.settings().timing.single_support();
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 1.0);
    for (double phase : {0.0, 0.2, 0.55, 0.7}) {
      if (phase * 0.4 >= t_ss) continue;
      // an error x0 at the step start under the LQR policy reaches x(t) = M(t) x0 and lands at
      // [1 -1 0 0] x(T_ss); K(t) x(t) must give that landing.
      Eigen::Vector4d x0(0.01 * n(rng), 0.01 * n(rng), 0.0, 0.05 * n(rng));
      const double h = -tp.lqr_gain().dot(x0);
      const double r = tp.ramp_state_gain().dot(x0) + tp.ramp_torque_gain() * h;
      dshumanoid::ThreeLpState s0;
      s0.set_axis(0, x0);
      dshumanoid::ThreeLpInputs in;
      in.hip_torque[0] = h;
      in.hip_torque_ramp[0] = r;
      const auto at_t = model.single_support(s0, in, t_ss, phase * 0.4);
      const auto td = model.single_support(s0, in, t_ss, t_ss);
      EXPECT_NEAR(td.swing_velocity[0], 0.0, 1e-12);
      const double landing = td.swing[0] - td.pelvis[0];
      const double predicted = tp.gain(phase).dot(at_t.axis(0));
      // the table is linear in phase between samples: exact at the nodes (0.2, 0.55, 0.7 are nodes)
      EXPECT_NEAR(predicted, landing, 1e-9) << "ds " << ds << " phase " << phase;
    }
  }
}

TEST(TimeProjection, DoubleSupportAndTouchdown) {
  const ThreeLp model;
  const TimeProjection tp(model, timing(0.4, 0.2));
  // touch-down at phase 0.8: the foot is where it is
  EXPECT_EQ(tp.gain(0.8), Eigen::RowVector4d(1.0, -1.0, 0.0, 0.0));
  // continuous into it from single support
  EXPECT_LT((tp.gain(0.795) - Eigen::RowVector4d(1.0, -1.0, 0.0, 0.0)).cwiseAbs().maxCoeff(), 0.02);
  // in double support the landing (s - p at touch-down) is recovered from the state
  dshumanoid::ThreeLpState td;
  td.swing << 0.1, 0.0;
  td.pelvis << 0.04, 0.0;
  td.pelvis_velocity << 0.3, 0.0;
  const auto later = model.double_support(td, dshumanoid::ThreeLpInputs{}, 0.08, 0.06);
  EXPECT_NEAR(tp.gain(0.95).dot(later.axis(0)), td.swing[0] - td.pelvis[0], 1e-9);
  // with double support the phase-0 gains move only a little (the step-to-step map changes)
  EXPECT_LT((tp.gain(0.0) - TimeProjection(model).gain(0.0)).cwiseAbs().maxCoeff(), 0.1);
}

TEST(TimeProjection, AdjustmentIsClippedPerAxis) {
  TimeProjectionSettings s;
  s.max_adjustment = 0.05;
  const TimeProjection tp(ThreeLp{}, s);
  StepError e = StepError::Zero();
  e(1, 0) = 0.01;   // pelvis 1 cm ahead: x adjustment 2.48 cm, within the clip
  e(3, 1) = -0.5;   // lateral pelvis velocity error: clipped
  TimeProjectionData data;
  tp.footstep_adjustment(0.0, e, data);
  EXPECT_NEAR(data.raw_adjustment[0], tp.gain(0.0)[1] * 0.01, 1e-15);
  EXPECT_EQ(data.adjustment[0], data.raw_adjustment[0]);
  EXPECT_FALSE(data.clipped[0]);
  EXPECT_NEAR(data.raw_adjustment[1], -0.5 * tp.gain(0.0)[3], 1e-15);
  EXPECT_EQ(data.adjustment[1], -0.05);
  EXPECT_TRUE(data.clipped[1]);
  EXPECT_EQ(tp.footstep_adjustment(0.0, e), data.adjustment);
  EXPECT_EQ(TimeProjection(ThreeLp{}).settings().max_adjustment, 0.1);
}

TEST(TimeProjection, BadSettingsAndInputsAreNamed) {
  const ThreeLp model;
  auto with = [](auto change) {
    TimeProjectionSettings s;
    change(s);
    return s;
  };
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.max_adjustment = 0.0; })); }, {"max_adjustment", "positive"});
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.table_size = 1; })); }, {"table_size", "[2, 100000]", "1"});
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.table_size = 1 << 30; })); }, {"table_size", "1073741824"});
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.max_riccati_iterations = 0; })); },
               {"max_riccati_iterations", "[1, 1000000]"});
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.lqr_exponent = NAN; })); }, {"lqr_exponent"});
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.timing.double_support_fraction = -0.1; })); },
               {"double_support_fraction"});
  expect_error([&] { TimeProjection(model, with([](auto& s) { s.riccati_tolerance = 0.0; })); }, {"riccati_tolerance"});
  expect_error<std::runtime_error>([&] { TimeProjection(model, with([](auto& s) { s.max_riccati_iterations = 3; })); },
                                   {"Riccati iteration did not converge in 3 iterations", "relative change"});
  const TimeProjection tp(model);
  expect_error([&] { tp.gain(-0.01); }, {"phase", "[0, 1]"});
  expect_error([&] { tp.gain(NAN); }, {"phase"});
  StepError e = StepError::Zero();
  e(2, 1) = INFINITY;
  expect_error([&] { tp.footstep_adjustment(0.5, e); }, {"error[2, 1]", "finite"});
}

TEST(TimeProjection, RunTimeCallAllocatesNothing) {
  const TimeProjection tp(ThreeLp{});
  TimeProjectionData data;
  StepError e = StepError::Constant(0.01);
  double acc = 0.0;
  dsh_test::AllocationWindow window;
  for (int i = 0; i <= 1000; ++i) {
    tp.footstep_adjustment(i / 1000.0, e, data);
    acc += data.adjustment[0] + tp.gain(i / 1000.0)[1] + tp.footstep_adjustment(i / 1000.0, e)[1];
  }
  window.stop();
  EXPECT_EQ(window.total(), 0);
  dsh_test::do_not_optimize(acc);
  // the counter works here
  dsh_test::AllocationWindow check;
  Eigen::VectorXd v = Eigen::VectorXd::Ones(32);
  check.stop();
  EXPECT_GE(check.total(), 1);
  dsh_test::do_not_optimize(v);
}

}  // namespace
