// The walk command sources (walk-DS to a target, guided by the hands) alone: direction, saturation at
// the walking limits, arrival, the hold offset, the deadband, bad settings, no allocation per update.
#include <gtest/gtest.h>

#include <cmath>

#include "dshumanoid/control/walk_command.hpp"
#include "support/allocation_counter.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

const Eigen::Vector3d kLimits(0.3, 0.3, 1.0);
constexpr double kDt = 0.005;

WalkCommandInput at(double x, double y, double heading) {
  WalkCommandInput in;
  in.com = Eigen::Vector2d(x, y);
  in.heading = heading;
  return in;
}

}  // namespace

TEST(WalkCommand, WalkToHeadsForTheTargetSaturatedAndTurnsTowardIt) {
  WalkCommandSource src(kLimits, kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(2.0, 0.0);
  src.walk_to(s);
  // facing the target: forward at the DS's saturation, no turn
  WalkCommandOutput o = src.update(at(0.0, 0.0, 0.0));
  EXPECT_EQ(o.mode, WalkCommandMode::WalkTo);
  EXPECT_NEAR(o.velocity.x(), s.max_speed, 1e-12);
  EXPECT_NEAR(o.velocity.y(), 0.0, 1e-12);
  EXPECT_NEAR(o.velocity.z(), 0.0, 1e-12);
  EXPECT_NEAR(o.distance, 2.0, 1e-12);
  EXPECT_FALSE(o.arrived);
  // facing left (+90 deg): the motion is to the robot's right, and it turns right at max_turn_rate
  o = src.update(at(0.0, 0.0, M_PI / 2));
  EXPECT_NEAR(o.velocity.x(), 0.0, 1e-12);
  EXPECT_NEAR(o.velocity.y(), -s.max_speed, 1e-12);
  EXPECT_NEAR(o.velocity.z(), -s.max_turn_rate, 1e-12);
  // near the target the DS is linear: -gain (x - x*)
  o = src.update(at(1.94, 0.0, 0.0));
  EXPECT_NEAR(o.velocity.x(), 0.06, 1e-12);
}

TEST(WalkCommand, WalkToTurnsInPlaceAtTheTargetThenArrives) {
  WalkCommandSource src(kLimits, kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(1.0, 1.0);
  s.heading = M_PI / 2;
  src.walk_to(s);
  WalkCommandOutput o = src.update(at(1.01, 1.0, 0.0));  // inside the radius, facing +x
  EXPECT_FALSE(o.arrived);
  EXPECT_EQ(o.velocity.head<2>().norm(), 0.0);
  EXPECT_NEAR(o.velocity.z(), s.max_turn_rate, 1e-12);   // -2 (0 - pi/2) saturated
  o = src.update(at(1.01, 1.0, M_PI / 2 - 0.05));
  EXPECT_TRUE(o.arrived);
  EXPECT_EQ(o.velocity.norm(), 0.0);
}

// Within 4 arrive radii the last centimetres are stepped in any direction while the robot turns to the final
// heading, not toward that motion (the CoM's sway about the target swung the heading +-0.7 rad).
TEST(WalkCommand, NearTheTargetItFacesTheFinalHeadingNotTheMotion) {
  WalkCommandSource src(kLimits, kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(1.0, 1.0);
  s.heading = 0.0;
  src.walk_to(s);
  // 0.1 m to the left of the target (2 radii), facing the final heading: steps right, no turn
  WalkCommandOutput o = src.update(at(1.0, 1.1, 0.0));
  EXPECT_FALSE(o.arrived);
  EXPECT_LT(o.velocity.y(), -0.01);
  EXPECT_NEAR(o.velocity.z(), 0.0, 1e-12);
  // turned 0.1 rad off the heading there: turns back to it (toward -0.1 rad of motion it would turn right)
  o = src.update(at(1.0, 1.1, -0.1));
  EXPECT_NEAR(o.velocity.z(), s.heading_gain * 0.1, 1e-12);
  // 0.5 m away (10 radii): it turns toward its motion as before
  o = src.update(at(1.0, 1.5, 0.0));
  EXPECT_LT(o.velocity.z(), -0.1);
}

// Not facing the motion (carrying with another robot): far from the target it walks backward facing the final
// heading, no turn; facing the motion, the same start turns the robot around.
TEST(WalkCommand, NotFacingTheMotionItWalksBackwardWithoutTurning) {
  WalkCommandSource src(kLimits, kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(-1.0, 0.0);  // 1 m behind a robot facing +x
  s.heading = 0.0;
  s.face_motion = false;
  src.walk_to(s);
  WalkCommandOutput o = src.update(at(0.0, 0.0, 0.0));
  EXPECT_LT(o.velocity.x(), -0.05) << "backward";
  EXPECT_NEAR(o.velocity.y(), 0.0, 1e-12);
  EXPECT_NEAR(o.velocity.z(), 0.0, 1e-12);
  s.face_motion = true;
  src.walk_to(s);
  o = src.update(at(0.0, 0.0, 0.0));
  EXPECT_GT(std::abs(o.velocity.z()), 0.1) << "facing the motion it turns around";
}

TEST(WalkCommand, WalkToSaturatesAtTheWalkingLimits) {
  WalkCommandSource src(Eigen::Vector3d(0.05, 0.02, 0.3), kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(5.0, 5.0);
  s.max_speed = 1.0;
  s.max_turn_rate = 2.0;
  src.walk_to(s);
  const WalkCommandOutput& o = src.update(at(0.0, 0.0, 0.0));
  EXPECT_LE(std::abs(o.velocity.x()), 0.05 + 1e-12);
  EXPECT_LE(std::abs(o.velocity.y()), 0.02 + 1e-12);
  EXPECT_NEAR(o.velocity.z(), 0.3, 1e-12);
}

TEST(WalkCommand, WalkToKeepsItsForwardSpeedWhenTheSidewaysLimitIsLower) {
  // walk-to-grasp's limits: sideways 0.05 m/s capped the walk-DS at 0.05 m/s forward too
  WalkCommandSource src(Eigen::Vector3d(0.15, 0.05, 0.3), kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(2.0, 0.0);
  s.max_speed = 0.12;
  src.walk_to(s);
  WalkCommandOutput o = src.update(at(0.0, 0.0, 0.0));
  EXPECT_NEAR(o.velocity.x(), 0.12, 1e-12);
  EXPECT_NEAR(o.velocity.y(), 0.0, 1e-12);
  // the target 60 deg to the left: shortened along the DS's direction until vy is at its limit
  o = src.update(at(0.0, 0.0, -M_PI / 3));
  EXPECT_NEAR(o.velocity.y(), 0.05, 1e-12);
  EXPECT_NEAR(o.velocity.x() / o.velocity.y(), std::cos(M_PI / 3) / std::sin(M_PI / 3), 1e-9) << "direction kept";
  // not facing the motion: the same shortening, stepping backward and to the side
  s.face_motion = false;
  s.heading = 0.0;
  s.target = Eigen::Vector2d(-1.0, -1.0);
  src.walk_to(s);
  o = src.update(at(0.0, 0.0, 0.0));
  EXPECT_NEAR(o.velocity.x(), -0.05, 1e-12);
  EXPECT_NEAR(o.velocity.y(), -0.05, 1e-12);
}

TEST(WalkCommand, GuidedFollowsTheHandsBeyondTheirHoldOffset) {
  WalkCommandSource src(kLimits, kDt);
  GuidedWalkSettings g;
  g.gain = 3.0;
  g.deadband = 0.01;
  g.average_time = 0.0;  // each sample as it is (the average: its own test)
  src.guide(g);
  WalkCommandInput in = at(0.0, 0.0, M_PI / 2);  // facing +y
  // the servos' sag: the hands 2 cm below and 1 cm behind the command at the start: the hold offset
  for (int h = 0; h < 2; ++h) {
    in.commanded_hand[h] = Eigen::Vector3d(0.2 * h, 0.3, 0.8);
    in.measured_hand[h] = in.commanded_hand[h] + Eigen::Vector3d(0.0, -0.01, -0.02);
  }
  EXPECT_EQ(src.update(in).velocity.norm(), 0.0);
  // pulled 5 cm along +y (the robot's forward): 3 (0.05 - 0.01) forward, no turn
  for (int h = 0; h < 2; ++h) in.measured_hand[h].y() += 0.05;
  WalkCommandOutput o = src.update(in);
  EXPECT_NEAR(o.hand_displacement.x(), 0.05, 1e-12);
  EXPECT_NEAR(o.velocity.x(), 0.12, 1e-12);
  EXPECT_NEAR(o.velocity.y(), 0.0, 1e-12);
  EXPECT_NEAR(o.velocity.z(), 0.0, 1e-12);
  // pulled ahead and to the left (-x in the world): it turns left, toward the pull's direction (pi/4) as strongly
  // as the pull asks to walk (3 (0.0707 - 0.01) m/s of the 0.3 m/s limit)
  for (int h = 0; h < 2; ++h) in.measured_hand[h].x() -= 0.05;
  o = src.update(in);
  EXPECT_NEAR(o.velocity.z(), 3.0 * (std::sqrt(2.0) * 0.05 - 0.01) / 0.3 * M_PI / 4, 1e-9);
  EXPECT_GT(o.velocity.y(), 0.0);
  // the same direction just past the deadband: a few millimetres' direction is noise, barely a turn
  for (int h = 0; h < 2; ++h) {
    in.measured_hand[h] = in.commanded_hand[h] + Eigen::Vector3d(0.0, -0.01, -0.02);
    in.measured_hand[h] += Eigen::Vector3d(-0.008, 0.008, 0.0);
  }
  o = src.update(in);
  EXPECT_GT(o.velocity.z(), 0.0);
  EXPECT_LT(o.velocity.z(), 0.1 * M_PI / 4);
  // pulled from the left (-x in the world) and a little behind (-y): it turns left as for a pull from the side
  // (pi/2, not the pull's 104 deg); pulled straight back it walks backward without turning
  for (int h = 0; h < 2; ++h) {
    in.measured_hand[h] = in.commanded_hand[h] + Eigen::Vector3d(0.0, -0.01, -0.02);
    in.measured_hand[h] += Eigen::Vector3d(-0.04, -0.01, 0.0);
  }
  o = src.update(in);
  EXPECT_LT(o.velocity.x(), 0.0);
  EXPECT_NEAR(o.velocity.z(), 3.0 * (std::hypot(0.04, 0.01) - 0.01) / 0.3 * M_PI / 2, 1e-9);
  for (int h = 0; h < 2; ++h) {
    in.measured_hand[h] = in.commanded_hand[h] + Eigen::Vector3d(0.0, -0.01, -0.02);
    in.measured_hand[h] += Eigen::Vector3d(-0.005, -0.06, 0.0);
  }
  o = src.update(in);
  EXPECT_LT(o.velocity.x(), -0.1);
  EXPECT_EQ(o.velocity.z(), 0.0);
  // inside the deadband: nothing
  for (int h = 0; h < 2; ++h) in.measured_hand[h] = in.commanded_hand[h] + Eigen::Vector3d(0.0, -0.01 + 0.008, -0.02);
  EXPECT_EQ(src.update(in).velocity.norm(), 0.0);
}

TEST(WalkCommand, GuidedCountsTheArmAdmittancesOffsetAsDisplacement) {
  // the yielding arms move the commanded hands with the pull, so measured - commanded misses it: the
  // admittance's offset is added back
  WalkCommandSource src(kLimits, kDt);
  GuidedWalkSettings g;
  g.gain = 2.0;
  g.deadband = 0.01;
  g.average_time = 0.0;
  src.guide(g);
  WalkCommandInput in = at(0.0, 0.0, 0.0);  // facing +x
  for (int h = 0; h < 2; ++h) in.measured_hand[h] = in.commanded_hand[h] = Eigen::Vector3d(0.2, 0.1 - 0.2 * h, 0.8);
  EXPECT_EQ(src.update(in).velocity.norm(), 0.0);
  in.arm_offset[0] = Eigen::Vector3d(0.04, 0.0, 0.5);  // z is not a walk direction
  in.arm_offset[1] = Eigen::Vector3d(0.06, 0.0, 0.0);
  const WalkCommandOutput& o = src.update(in);
  EXPECT_NEAR(o.hand_displacement.x(), 0.05, 1e-12);
  EXPECT_NEAR(o.hand_displacement.y(), 0.0, 1e-12);
  EXPECT_NEAR(o.velocity.x(), 2.0 * (0.05 - 0.01), 1e-12);
}

TEST(WalkCommand, GuidedAveragesTheStepsSwayOut) {
  WalkCommandSource src(kLimits, kDt);
  GuidedWalkSettings g;
  g.average_time = 0.8;
  src.guide(g);
  WalkCommandInput in = at(0.0, 0.0, 0.0);
  src.update(in);  // the hold offset: zero
  // the hands swaying +-4 cm sideways with the two-step period (0.8 s), pulled 3 cm forward
  WalkCommandOutput o;
  for (int k = 1; k <= 400; ++k) {
    const double y = 0.04 * std::sin(2.0 * M_PI * k * kDt / 0.8);
    for (int h = 0; h < 2; ++h) in.measured_hand[h] = Eigen::Vector3d(0.03, y, 0.0);
    o = src.update(in);
  }
  EXPECT_NEAR(o.hand_displacement.x(), 0.03, 1e-12);
  EXPECT_NEAR(o.hand_displacement.y(), 0.0, 1e-12);
  EXPECT_NEAR(o.velocity.x(), 3.0 * 0.02, 1e-12);
  EXPECT_NEAR(o.velocity.z(), 0.0, 1e-12);
  g.average_time = 10.0;
  expect_error([&] { src.guide(g); }, {"guided walk: average_time must be at most 5.12", "got 10"});
}

TEST(WalkCommand, GuidedWithGainZeroDoesNotFollow) {
  WalkCommandSource src(kLimits, kDt);
  GuidedWalkSettings g;
  g.gain = 0.0;
  g.average_time = 0.0;
  src.guide(g);
  WalkCommandInput in = at(0.0, 0.0, 0.0);
  src.update(in);
  for (int h = 0; h < 2; ++h) in.measured_hand[h].x() += 0.2;
  EXPECT_EQ(src.update(in).velocity.norm(), 0.0);
}

TEST(WalkCommand, UpdatesAllocateNothing) {
  WalkCommandSource src(kLimits, kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(1.0, 0.5);
  src.walk_to(s);
  WalkCommandInput in = at(0.0, 0.0, 0.3);
  src.update(in);
  dsh_test::AllocationWindow w;
  for (int i = 0; i < 100; ++i) {
    in.com.x() += 0.01;
    dsh_test::do_not_optimize(src.update(in));
  }
  w.stop();
  EXPECT_EQ(w.total(), 0);
}

TEST(WalkCommand, BadSettingsNameTheField) {
  WalkCommandSource src(kLimits, kDt);
  WalkToSettings s;
  s.target = Eigen::Vector2d(NAN, 0.0);
  expect_error([&] { src.walk_to(s); }, {"walk_to: target must be finite"});
  s = WalkToSettings{};
  s.max_speed = 0.0;
  expect_error([&] { src.walk_to(s); }, {"walk_to: max_speed must be positive and finite, got 0"});
  s = WalkToSettings{};
  s.arrive_radius = -1.0;
  expect_error([&] { src.walk_to(s); }, {"walk_to: arrive_radius must be positive and finite, got -1"});
  EXPECT_EQ(src.mode(), WalkCommandMode::Manual);  // nothing changed on error
  GuidedWalkSettings g;
  g.gain = -1.0;
  expect_error([&] { src.guide(g); }, {"guided walk: gain must be >= 0 and finite, got -1"});
  g = GuidedWalkSettings{};
  g.deadband = INFINITY;
  expect_error([&] { src.guide(g); }, {"guided walk: deadband must be >= 0 and finite, got inf"});
  g = GuidedWalkSettings{};
  g.arm_compliance = -0.001;
  expect_error([&] { src.guide(g); }, {"guided walk: arm_compliance must be >= 0 and finite, got -0.001"});
  g = GuidedWalkSettings{};
  g.arm_time_constant = 0.0;
  expect_error([&] { src.guide(g); }, {"guided walk: arm_time_constant must be positive and finite, got 0"});
  g = GuidedWalkSettings{};
  g.max_arm_offset = NAN;
  expect_error([&] { src.guide(g); }, {"guided walk: max_arm_offset must be >= 0 and finite, got nan"});
  expect_error([&] { WalkCommandSource(Eigen::Vector3d(0.1, -0.1, 1.0), kDt); },
               {"walk command source: limits must be finite and >= 0"});
}
