// 3LP model: the single-support coefficients and eigenvalues against the published iCub numbers, each
// phase's matrix-exponential transition against an RK4 integration of the same ODE (accelerations()),
// the step and relabel, static checks of the double-support load shift, the refit from a URDF (a
// synthetic robot with known answers, and the iCub's), and bad input naming what is wrong.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>

#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"
#include "dshumanoid/walking/three_lp.hpp"
#include "support/expect_error.hpp"
#include "support/icub_posture.hpp"

namespace {

using dshumanoid::StepTiming;
using dshumanoid::ThreeLp;
using dshumanoid::ThreeLpInputs;
using dshumanoid::ThreeLpParameters;
using dshumanoid::ThreeLpState;

// Reference: the iCub sagittal single-support equations of the 3LP papers (27.6 kg), relative to the
// stance foot: p'' = 16.018 p + 3.4065 s + 0.0353 H2 + 0.0803 (M3 + T1) + 0.0394 F1,
// s'' = 21.778 p - 30.306 s - 0.9934 H2 - 0.0353 (M3 + T1) - 0.0173 F1.
TEST(ThreeLp, SingleSupportCoefficientsMatchThePublishedIcub) {
  const ThreeLp model(ThreeLpParameters::paper_icub());
  const auto& C = model.single_support_coefficients();  // rows (s'', p''), cols (s, p, H2, M3 + T1, F1)
  const double pelvis[5] = {3.4065, 16.018, 0.0353, 0.0803, 0.0394};
  const double swing[5] = {-30.306, 21.778, -0.9934, -0.0353, -0.0173};
  // The published parameters are rounded to 3 digits (I2 = 0.159 +- 0.0005 alone moves the H2 terms
  // by 0.25 %); the coefficients agree to 0.3 %.
  for (int j = 0; j < 5; ++j) {
    EXPECT_NEAR(C(1, j), pelvis[j], 3e-3 * std::abs(pelvis[j])) << "p'' column " << j;
    EXPECT_NEAR(C(0, j), swing[j], 3e-3 * std::abs(swing[j])) << "s'' column " << j;
  }
}

TEST(ThreeLp, EigenvaluesAreFallingAndSwinging) {
  const ThreeLp model;
  const Eigen::Vector4cd ev = model.single_support_eigenvalues();
  EXPECT_NEAR(ev[0].real(), -4.19, 0.005);
  EXPECT_NEAR(ev[3].real(), 4.19, 0.005);
  EXPECT_NEAR(std::abs(ev[0].imag()) + std::abs(ev[3].imag()), 0.0, 1e-12);
  for (int i : {1, 2}) {
    EXPECT_NEAR(ev[i].real(), 0.0, 1e-9);
    EXPECT_NEAR(std::abs(ev[i].imag()), 5.64, 0.01);
  }
  // Falling is slower than a point-mass pendulum at the pelvis height (the legs' mass sits lower).
  EXPECT_LT(ev[3].real(), std::sqrt(9.81 / 0.49));
}

ThreeLpState random_state(std::mt19937& rng, int side) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ThreeLpState s;
  s.swing = 0.2 * Eigen::Vector2d(u(rng), u(rng));
  s.pelvis = 0.05 * Eigen::Vector2d(u(rng), u(rng));
  s.swing_velocity = 0.5 * Eigen::Vector2d(u(rng), u(rng));
  s.pelvis_velocity = 0.3 * Eigen::Vector2d(u(rng), u(rng));
  s.side = side;
  return s;
}

ThreeLpInputs random_inputs(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ThreeLpInputs in;
  in.hip_torque = 5.0 * Eigen::Vector2d(u(rng), u(rng));
  in.hip_torque_ramp = 10.0 * Eigen::Vector2d(u(rng), u(rng));
  in.ankle_torque = 3.0 * Eigen::Vector2d(u(rng), u(rng));
  in.ankle_torque_ramp = 3.0 * Eigen::Vector2d(u(rng), u(rng));
  in.leading_ankle_torque = 3.0 * Eigen::Vector2d(u(rng), u(rng));
  in.pelvis_force = 20.0 * Eigen::Vector2d(u(rng), u(rng));
  in.torso_torque = 4.0 * Eigen::Vector2d(u(rng), u(rng));
  return in;
}

// RK4 of the phase ODE with the time-dependent inputs evaluated directly (no augmented states).
ThreeLpState rk4(const ThreeLp& model, bool double_support, ThreeLpState x, const ThreeLpInputs& in, double duration,
                 double t_end, int steps) {
  const double h = t_end / steps;
  auto f = [&](const ThreeLpState& s, double t) {
    ThreeLpState d = s;
    for (int a = 0; a < 2; ++a) {
      const Eigen::Vector2d acc = model.accelerations(double_support, a, s, in, duration, t);
      // double support: the leading foot stands still; its velocity entry is carried, not integrated
      d.set_axis(a, Eigen::Vector4d(double_support ? 0.0 : s.swing_velocity[a], s.pelvis_velocity[a], acc[0], acc[1]));
    }
    return d;
  };
  auto add = [](const ThreeLpState& s, const ThreeLpState& d, double k) {
    ThreeLpState r = s;
    for (int a = 0; a < 2; ++a) r.set_axis(a, s.axis(a) + k * d.axis(a));
    return r;
  };
  for (int i = 0; i < steps; ++i) {
    const double t = i * h;
    const ThreeLpState k1 = f(x, t);
    const ThreeLpState k2 = f(add(x, k1, h / 2), t + h / 2);
    const ThreeLpState k3 = f(add(x, k2, h / 2), t + h / 2);
    const ThreeLpState k4 = f(add(x, k3, h), t + h);
    for (int a = 0; a < 2; ++a)
      x.set_axis(a, x.axis(a) + h / 6 * (k1.axis(a) + 2 * k2.axis(a) + 2 * k3.axis(a) + k4.axis(a)));
  }
  return x;
}

double max_difference(const ThreeLpState& a, const ThreeLpState& b) {
  double d = 0.0;
  for (int i = 0; i < 2; ++i) d = std::max(d, (a.axis(i) - b.axis(i)).cwiseAbs().maxCoeff());
  return d;
}

TEST(ThreeLp, SingleSupportTransitionEqualsRk4) {
  const ThreeLp model;
  std::mt19937 rng(3);
  for (int trial = 0; trial < 6; ++trial) {
    const int side = trial % 2 ? -1 : 1;
    const ThreeLpState x0 = random_state(rng, side);
    const ThreeLpInputs in = random_inputs(rng);
    const double duration = 0.3 + 0.05 * trial;
    for (double t : {duration, 0.37 * duration}) {
      const ThreeLpState exact = model.single_support(x0, in, duration, t);
      const ThreeLpState numeric = rk4(model, false, x0, in, duration, t, 4000);
      EXPECT_LT(max_difference(exact, numeric), 1e-9) << "trial " << trial << " t " << t;
      EXPECT_EQ(exact.side, side);
    }
  }
}

TEST(ThreeLp, DoubleSupportTransitionEqualsRk4) {
  const ThreeLp model;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    const ThreeLpState x0 = random_state(rng, trial % 2 ? -1 : 1);
    const ThreeLpInputs in = random_inputs(rng);
    const double duration = 0.04 + 0.03 * trial;
    for (double t : {duration, 0.61 * duration}) {
      const ThreeLpState exact = model.double_support(x0, in, duration, t);
      const ThreeLpState numeric = rk4(model, true, x0, in, duration, t, 2000);
      EXPECT_LT(max_difference(exact, numeric), 1e-9) << "trial " << trial << " t " << t;
      EXPECT_LT((exact.swing - x0.swing).cwiseAbs().maxCoeff(), 1e-14) << "the leading foot moved";
    }
  }
}

TEST(ThreeLp, TransitionsCompose) {
  // expm(A t1) expm(A t2) = expm(A (t1 + t2)) within a phase (a check of the augmented ramps' time base).
  const ThreeLp model;
  const auto E = model.single_support_transition(0.4, 0.4);
  const auto E1 = model.single_support_transition(0.4, 0.15);
  const auto E2 = model.single_support_transition(0.4, 0.25);
  EXPECT_LT((E - E1 * E2).cwiseAbs().maxCoeff(), 1e-10 * E.cwiseAbs().maxCoeff());
  EXPECT_EQ(model.single_support_transition(0.4, 0.0), dshumanoid::SingleSupportMatrix::Identity());
}

TEST(ThreeLp, LateralSwingLegHangsBelowItsHip) {
  // Static lateral equilibrium with no torques: the swing foot d pw beside the pelvis and the
  // whole-body centre of mass over the stance foot.
  const ThreeLpParameters p;
  const ThreeLp model(p);
  for (int side : {1, -1}) {
    ThreeLpState s;
    s.side = side;
    const double M = p.total_mass();
    s.pelvis[1] = -side * p.pw * p.m2 * p.h2 / p.h1 / (M - p.m2 * p.h2 / p.h1);
    s.swing[1] = s.pelvis[1] + side * p.pw;
    const Eigen::Vector2d acc = model.accelerations(false, 1, s, ThreeLpInputs{}, 0.4, 0.1);
    EXPECT_NEAR(acc[0], 0.0, 1e-12);
    EXPECT_NEAR(acc[1], 0.0, 1e-12);
    const double stance_leg = (s.pelvis[1] - side * p.pw) * (1.0 - p.h2 / p.h1);
    EXPECT_NEAR(p.m1 * s.pelvis[1] + p.m2 * stance_leg + p.m2 * s.swing[1], 0.0, 1e-12);
    // and sagittally the same state is not special: no lateral offset leaks into x
    EXPECT_NEAR(model.accelerations(false, 0, s, ThreeLpInputs{}, 0.4, 0.1).norm(), 0.0, 1e-12);
  }
}

TEST(ThreeLp, DoubleSupportBalancesBetweenTheFeet) {
  // Halfway through the load shift, the pelvis halfway between the feet is in equilibrium; with all
  // the weight on one foot, the pelvis over that foot is nearly so (only the legs' own weight remains).
  const ThreeLpParameters p;
  const ThreeLp model(p);
  ThreeLpState s;
  s.swing << 0.2, 0.13;
  s.pelvis = 0.5 * s.swing;
  EXPECT_NEAR(model.accelerations(true, 0, s, ThreeLpInputs{}, 0.1, 0.05).norm(), 0.0, 1e-12);
  EXPECT_NEAR(model.accelerations(true, 1, s, ThreeLpInputs{}, 0.1, 0.05).norm(), 0.0, 1e-12);
  // a trailing ankle torque pushes the pelvis toward +a at the start of double support, not at the end
  ThreeLpInputs in;
  in.ankle_torque << 2.0, 0.0;
  const double start = model.accelerations(true, 0, s, in, 0.1, 0.0)[1] - model.accelerations(true, 0, s, {}, 0.1, 0.0)[1];
  const double end = model.accelerations(true, 0, s, in, 0.1, 0.1)[1] - model.accelerations(true, 0, s, {}, 0.1, 0.1)[1];
  EXPECT_GT(start, 0.0);
  EXPECT_NEAR(end, 0.0, 1e-12);
}

TEST(ThreeLp, StepIsSingleThenDoubleSupportThenRelabel) {
  const ThreeLp model;
  std::mt19937 rng(11);
  const ThreeLpState x0 = random_state(rng, 1);
  const ThreeLpInputs in = random_inputs(rng);
  StepTiming timing;
  timing.double_support_fraction = 0.25;
  const auto step = model.step(x0, in, timing);
  const ThreeLpState td = model.single_support(x0, in, 0.3, 0.3);
  EXPECT_LT(max_difference(step.touchdown, td), 1e-13);
  EXPECT_LT(max_difference(step.end, model.double_support(td, in, 0.1, 0.1)), 1e-13);
  EXPECT_EQ(step.next.side, -1);
  for (int a = 0; a < 2; ++a) {
    EXPECT_DOUBLE_EQ(step.next.swing[a], -step.end.swing[a]);
    EXPECT_DOUBLE_EQ(step.next.pelvis[a], step.end.pelvis[a] - step.end.swing[a]);
    EXPECT_EQ(step.next.swing_velocity[a], 0.0);
    EXPECT_EQ(step.next.pelvis_velocity[a], step.end.pelvis_velocity[a]);
  }
  EXPECT_LT(max_difference(model.state_at(x0, in, timing, 0.75), td), 1e-13);
  EXPECT_LT(max_difference(model.state_at(x0, in, timing, 1.0), step.end), 1e-13);
  // no double support: the touchdown is the end
  const auto plain = model.step(x0, in, StepTiming{});
  EXPECT_EQ(max_difference(plain.end, plain.touchdown), 0.0);
}

TEST(ThreeLp, BadParametersAreNamed) {
  auto with = [](auto change) {
    ThreeLpParameters p;
    change(p);
    return p;
  };
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.m1 = -1.0; })); }, {"m1", "positive", "-1"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.m2 = 0.0; })); }, {"m2", "positive"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.h1 = NAN; })); }, {"h1", "finite"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.h2 = 0.6; })); }, {"h2", "less than h1", "0.6", "0.49"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.h3 = -0.1; })); }, {"h3", "negative"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.pw = INFINITY; })); }, {"pw", "finite"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.I2 = -0.2; })); }, {"I2", "negative"});
  expect_error([&] { ThreeLp(with([](ThreeLpParameters& p) { p.g = 0.0; })); }, {"g (gravity)", "positive"});
  const ThreeLp model;
  StepTiming timing;
  timing.double_support_fraction = 1.0;
  expect_error([&] { model.step(ThreeLpState{}, ThreeLpInputs{}, timing); }, {"double_support_fraction", "[0, 1)"});
  timing = StepTiming{};
  timing.step_time = -0.4;
  expect_error([&] { model.step(ThreeLpState{}, ThreeLpInputs{}, timing); }, {"step_time", "positive"});
  ThreeLpState bad;
  bad.side = 0;
  expect_error([&] { model.single_support(bad, ThreeLpInputs{}, 0.4, 0.4); }, {"side", "+1"});
  bad = ThreeLpState{};
  bad.pelvis_velocity[1] = NAN;
  expect_error([&] { model.single_support(bad, ThreeLpInputs{}, 0.4, 0.4); }, {"pelvis_velocity[1]", "finite"});
  ThreeLpInputs in;
  in.hip_torque_ramp[0] = INFINITY;
  expect_error([&] { model.single_support(ThreeLpState{}, in, 0.4, 0.4); }, {"hip_torque_ramp[0]", "finite"});
  expect_error([&] { model.single_support(ThreeLpState{}, ThreeLpInputs{}, 0.4, 0.5); }, {"time t", "[0, duration = 0.4]"});
  expect_error([&] { model.double_support(ThreeLpState{}, ThreeLpInputs{}, 0.0, 0.0); }, {"double support duration", "positive"});
  expect_error<std::runtime_error>([&] { model.single_support(ThreeLpState{}, ThreeLpInputs{}, 500.0, 500.0); },
                                   {"single support transition over t = 500 s overflowed"});
  expect_error([&] { model.accelerations(false, 2, ThreeLpState{}, ThreeLpInputs{}, 0.4, 0.0); }, {"axis", "0 (x) or 1 (y)"});
  expect_error([&] { model.state_at(ThreeLpState{}, ThreeLpInputs{}, StepTiming{}, 1.5); }, {"phase", "[0, 1]", "1.5"});
}

// A robot with known 3LP parameters: an upper-body mass m1 at h3 above the base origin (the pelvis,
// between the hips), legs of two point-like masses with their own inertia, soles h1 below the hips.
std::string synthetic_robot() {
  // hip pitch (axis y) 0.03 beside the base, hip roll (axis x) 0.04 further out: the hip at 0.07
  auto leg = [](const char* p, double y) {
    const std::string s(p);
    return "<joint name='" + s + "_hip_pitch' type='revolute'><parent link='base'/><child link='" + s +
           "_hip'/><origin xyz='0 " + std::to_string(3 * y / 7) +
           " 0'/><axis xyz='0 1 0'/><limit lower='-2' upper='2' effort='10' velocity='5'/></joint>"
           "<link name='" + s + "_hip'/>"
           "<joint name='" + s + "_hip_roll' type='revolute'><parent link='" + s + "_hip'/><child link='" + s +
           "_thigh'/><origin xyz='0 " + std::to_string(4 * y / 7) +
           " 0'/><axis xyz='1 0 0'/><limit lower='-2' upper='2' effort='10' velocity='5'/></joint>"
           "<link name='" + s + "_thigh'><inertial><origin xyz='0.01 0 -0.1'/><mass value='2'/>"
           "<inertia ixx='0.018' iyy='0.02' izz='0.005' ixy='0' ixz='0' iyz='0'/></inertial></link>"
           "<joint name='" + s + "_knee' type='revolute'><parent link='" + s + "_thigh'/><child link='" + s +
           "_shank'/><origin xyz='0 0 -0.25'/><axis xyz='0 1 0'/><limit lower='-2' upper='2' effort='10' velocity='5'/></joint>"
           "<link name='" + s + "_shank'><inertial><origin xyz='-0.02 0 -0.12'/><mass value='1'/>"
           "<inertia ixx='0.004' iyy='0.006' izz='0.003' ixy='0' ixz='0' iyz='0'/></inertial></link>"
           "<joint name='" + s + "_sole_fixed' type='fixed'><parent link='" + s + "_shank'/><child link='" + s +
           "_sole'/><origin xyz='0 0 -0.25'/></joint><link name='" + s + "_sole'/>";
  };
  return "<robot name='three_lp_test'><link name='base'><inertial><origin xyz='0 0 0.2'/><mass value='10'/>"
         "<inertia ixx='0.1' iyy='0.1' izz='0.1' ixy='0' ixz='0' iyz='0'/></inertial></link>" +
         leg("l", 0.07) + leg("r", -0.07) + "</robot>";
}

TEST(ThreeLpRefit, SyntheticRobotGivesItsOwnParameters) {
  const auto model = dshumanoid::load_urdf_string(synthetic_robot());
  Eigen::VectorXd q = model.neutral();
  q[2] = 0.5;
  // Leg: thigh 2 kg at (0.01, -0.1), shank 1 kg at (-0.02, -0.37) below the hip (x, z): straight legs.
  const double m = 3.0, x_c = (2 * 0.01 + 1 * -0.02) / m, z_c = (2 * -0.1 + 1 * -0.37) / m;
  const double I = 0.02 + 0.006 + 2 * (std::pow(0.01 - x_c, 2) + std::pow(-0.1 - z_c, 2)) +
                   1 * (std::pow(-0.02 - x_c, 2) + std::pow(-0.37 - z_c, 2));
  for (double yaw : {0.0, 2.1}) {
    q.segment<4>(3) = Eigen::Vector4d(std::cos(yaw / 2), 0, 0, std::sin(yaw / 2));  // (w, x, y, z)
    const ThreeLpParameters p = dshumanoid::three_lp_parameters_from_robot(model, q, "l_sole", "r_sole", 9.8);
    EXPECT_NEAR(p.m1, 10.0, 1e-12) << "yaw " << yaw;
    EXPECT_NEAR(p.m2, 3.0, 1e-12);
    EXPECT_NEAR(p.h1, 0.5, 1e-12);
    EXPECT_NEAR(p.h2, -z_c, 1e-12);
    EXPECT_NEAR(p.h3, 0.2, 1e-12);
    EXPECT_NEAR(p.pw, 0.07, 1e-12);
    EXPECT_NEAR(p.I2, I, 1e-12);
    EXPECT_EQ(p.g, 9.8);
  }
  // Bent knees lower the hips: h1 shrinks by exactly the knee geometry.
  q.segment<4>(3) = Eigen::Vector4d(1, 0, 0, 0);
  const double bend = 0.4;
  q[7 + model.joint_id("l_knee")] = q[7 + model.joint_id("r_knee")] = bend;
  const ThreeLpParameters bent = dshumanoid::three_lp_parameters_from_robot(model, q, "l_sole", "r_sole");
  EXPECT_NEAR(bent.h1, 0.25 + 0.25 * std::cos(bend), 1e-12);
}

TEST(ThreeLpRefit, BadFramesAreNamed) {
  const auto model = dshumanoid::load_urdf_string(synthetic_robot());
  const Eigen::VectorXd q = model.neutral();
  expect_error([&] { dshumanoid::three_lp_parameters_from_robot(model, q, "l_foot", "r_sole"); }, {"l_foot"});
  expect_error([&] { dshumanoid::three_lp_parameters_from_robot(model, q, "l_sole", "l_sole"); }, {"same leg", "l_hip"});
  expect_error([&] { dshumanoid::three_lp_parameters_from_robot(model, q, "base", "r_sole"); }, {"'base'", "floating base"});
  expect_error([&] { dshumanoid::three_lp_parameters_from_robot(model, Eigen::VectorXd::Zero(3), "l_sole", "r_sole"); },
               {"size"});
}

TEST(ThreeLpRefit, IcubUrdf) {
  const auto& model = dsh_test::icub_model();
  const Eigen::VectorXd q = dsh_test::icub_standing_posture(model);
  const ThreeLpParameters p = dshumanoid::three_lp_parameters_from_robot(model, q);
  EXPECT_NEAR(p.total_mass(), model.total_mass, 1e-9);
  EXPECT_NEAR(model.total_mass, 33.06, 0.01);
  // Plausible against the paper's lighter iCub (m2 6.34, h1 0.49, pw 0.068): same robot family.
  EXPECT_GT(p.m2, 4.0);
  EXPECT_LT(p.m2, 9.0);
  EXPECT_GT(p.h1, 0.4);
  EXPECT_LT(p.h1, 0.55);
  EXPECT_GT(p.pw, 0.04);
  EXPECT_LT(p.pw, 0.09);
  EXPECT_GT(p.h3, 0.0);
  std::printf("iCub URDF refit: m1 %.4f m2 %.4f h1 %.4f h2 %.4f h3 %.4f pw %.4f I2 %.4f\n", p.m1, p.m2, p.h1, p.h2, p.h3,
              p.pw, p.I2);
  const ThreeLp refit(p);  // valid parameters
  std::printf("iCub URDF refit eigenvalues: %.4f, %.4f i\n", refit.single_support_eigenvalues()[3].real(),
              std::abs(refit.single_support_eigenvalues()[1].imag()));
}

}  // namespace
