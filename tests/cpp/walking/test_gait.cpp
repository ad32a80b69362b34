// Periodic 3LP gait: after its two steps the state is back (1e-10), each step lands where planned
// with zero swing velocity, the steps mirror each other without lateral speed, the gait moves at the
// commanded speed, and bad commands are named.

#include <gtest/gtest.h>

#include <cmath>

#include "dshumanoid/walking/gait.hpp"
#include "support/expect_error.hpp"

namespace {

using dshumanoid::GaitCommand;
using dshumanoid::PeriodicGait;
using dshumanoid::ThreeLp;
using dshumanoid::ThreeLpState;

double max_difference(const ThreeLpState& a, const ThreeLpState& b) {
  double d = 0.0;
  for (int i = 0; i < 2; ++i) d = std::max(d, (a.axis(i) - b.axis(i)).cwiseAbs().maxCoeff());
  return d;
}

GaitCommand command(double vx, double vy, double ds_fraction) {
  GaitCommand c;
  c.velocity << vx, vy;
  c.timing.double_support_fraction = ds_fraction;
  return c;
}

TEST(PeriodicGait, IsPeriodicAndLandsAsPlanned) {
  const ThreeLp model;
  GaitCommand with_cop = command(0.25, -0.1, 0.15);
  with_cop.ankle_torque << 1.5, -0.8;
  with_cop.ankle_torque_ramp << -1.0, 0.5;
  with_cop.pelvis_force << 3.0, -2.0;
  with_cop.torso_torque << 0.5, 0.2;
  with_cop.step_width = 0.12;
  for (const GaitCommand& c : {command(0.0, 0.0, 0.0), command(0.3, 0.0, 0.0), command(-0.2, 0.15, 0.2),
                               command(0.4, 0.0, 0.1), with_cop}) {
    const PeriodicGait gait = dshumanoid::periodic_gait(model, c);
    const double b = gait.step_width, T = c.timing.step_time;
    EXPECT_LT(gait.residual, 1e-10);
    ThreeLpState s = gait.start[0];
    for (int k = 0; k < 2; ++k) {
      const double side = k == 0 ? 1.0 : -1.0;
      EXPECT_EQ(s.side, static_cast<int>(side));
      EXPECT_LT(max_difference(s, gait.start[k]), 1e-10) << "step " << k;
      EXPECT_NEAR(s.swing[0], -c.velocity[0] * T, 1e-12);
      EXPECT_NEAR(s.swing[1], side * b - c.velocity[1] * T, 1e-10);
      const auto step = model.step(s, gait.inputs[k], c.timing);
      EXPECT_LT(max_difference(step.touchdown, gait.touchdown[k]), 1e-10);
      EXPECT_LT(step.touchdown.swing_velocity.cwiseAbs().maxCoeff(), 1e-10) << "landing velocity, step " << k;
      EXPECT_NEAR(step.touchdown.swing[0], c.velocity[0] * T, 1e-10);
      EXPECT_NEAR(step.touchdown.swing[1], side * b + c.velocity[1] * T, 1e-10);
      s = step.next;
    }
    EXPECT_LT(max_difference(s, gait.start[0]), 1e-10) << "vx " << c.velocity[0] << " vy " << c.velocity[1];
    EXPECT_EQ(s.side, 1);
  }
}

TEST(PeriodicGait, MirrorsWithoutLateralSpeedAndMovesAtTheCommand) {
  const ThreeLp model;
  const PeriodicGait gait = dshumanoid::periodic_gait(model, command(0.3, 0.0, 0.1));
  const auto& a = gait.start[0];
  const auto& b = gait.start[1];
  EXPECT_NEAR(a.pelvis[0], b.pelvis[0], 1e-12);
  EXPECT_NEAR(a.pelvis[1], -b.pelvis[1], 1e-12);
  EXPECT_NEAR(a.pelvis_velocity[1], -b.pelvis_velocity[1], 1e-12);
  EXPECT_NEAR(gait.inputs[0].hip_torque[1], -gait.inputs[1].hip_torque[1], 1e-9);
  EXPECT_NEAR(gait.inputs[0].hip_torque[0], gait.inputs[1].hip_torque[0], 1e-9);
  EXPECT_NEAR(a.swing[1], 2 * model.parameters().pw, 1e-12);  // default width: feet below the hips
  // The pelvis travels one step length v T per step: its mean velocity over a step is v.
  const int n = 400;
  double mean = 0.0;
  for (int i = 0; i < n; ++i) mean += model.state_at(a, gait.inputs[0], gait.timing, (i + 0.5) / n).pelvis_velocity[0] / n;
  EXPECT_NEAR(mean, 0.3, 1e-3);
  // Standing in place: the pelvis stays between the feet; walking forward it swings ahead.
  const PeriodicGait still = dshumanoid::periodic_gait(model, command(0.0, 0.0, 0.0));
  EXPECT_NEAR(still.start[0].pelvis[0], 0.0, 1e-12);
  EXPECT_NEAR(still.start[0].pelvis_velocity[0], 0.0, 1e-12);
  EXPECT_GT(a.pelvis_velocity[0], 0.0);
}

TEST(PeriodicGait, BadCommandsAreNamed) {
  const ThreeLp model;
  GaitCommand c;
  c.velocity[1] = NAN;
  expect_error([&] { dshumanoid::periodic_gait(model, c); }, {"velocity[1]", "finite"});
  c = GaitCommand{};
  c.step_width = -0.1;
  expect_error([&] { dshumanoid::periodic_gait(model, c); }, {"step_width", "-0.1"});
  c = GaitCommand{};
  c.timing.step_time = 0.0;
  expect_error([&] { dshumanoid::periodic_gait(model, c); }, {"step_time", "positive"});
  c = GaitCommand{};
  c.torso_torque[0] = INFINITY;
  expect_error([&] { dshumanoid::periodic_gait(model, c); }, {"torso_torque[0]"});
}

}  // namespace
