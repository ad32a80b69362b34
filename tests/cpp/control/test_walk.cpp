// The walk behaviour alone (states, swing trajectory, contact switch, feedback gating, bad input) and
// inside the controller (the locomotion region, no allocation in a walking tick).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dshumanoid/control/behaviours/walk.hpp"
#include "dshumanoid/control/controller.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "support/allocation_counter.hpp"
#include "support/expect_error.hpp"
#include "support/icub_posture.hpp"

using namespace dshumanoid;

namespace {

constexpr double kDt = 0.005, kWidth = 0.136;

std::array<Eigen::Vector3d, 2> standing_feet() {
  return {Eigen::Vector3d(0.0, 0.5 * kWidth, 0.0), Eigen::Vector3d(0.0, -0.5 * kWidth, 0.0)};
}
const std::array<Quat, 2> kFlat{Quat(1, 0, 0, 0), Quat(1, 0, 0, 0)};

// The robot as the walk commands it: its CoM on the target, its soles on theirs (no error).
struct Follower {
  WalkMeasurement m;
  Eigen::Vector2d last_com = Eigen::Vector2d::Zero();
  bool first = true;
  void follow(const WalkOutput& w) {
    m.com.head<2>() = w.com;
    m.com_velocity.head<2>() = first ? Eigen::Vector2d::Zero() : Eigen::Vector2d((w.com - last_com) / kDt);
    last_com = w.com;
    first = false;
    m.sole = w.foot;
    for (int k = 0; k < 2; ++k) m.sole_rotation[k] = quat_to_matrix(w.foot_q[k]);
  }
};

struct WalkRun {
  std::vector<WalkState> states;  // each change
  std::vector<double> t;
  std::vector<WalkOutput> out;
};

// Ticks from t0 for `seconds`, following the commanded motion; `at(t)` may request things.
template <class At>
void tick(WalkBehaviour& w, Follower& f, double t0, double seconds, WalkRun& run, At&& at) {
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int k = 0; k < n; ++k) {
    const double t = t0 + k * kDt;
    at(t);
    const WalkOutput& o = w.update(t, f.m);
    f.follow(o);
    if (run.states.empty() || run.states.back() != o.state) run.states.push_back(o.state);
    run.t.push_back(t);
    run.out.push_back(o);
  }
}

}  // namespace

TEST(WalkBehaviour, StartsWalksAndStopsInPlaceThroughItsStates) {
  WalkBehaviour w(WalkParameters{}, ThreeLpParameters::paper_icub(), kDt, kWidth);
  EXPECT_EQ(w.state(), WalkState::Idle);
  w.request(Eigen::Vector3d(0.1, 0.0, 0.0));
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  WalkRun run;
  tick(w, f, 0.0, 30.0, run, [&](double t) {
    if (std::abs(t - 8.0) < 0.5 * kDt) w.request_stop();
  });
  const std::vector<WalkState> expected = {WalkState::Start, WalkState::Walk, WalkState::Stiff, WalkState::Stop,
                                           WalkState::Idle};
  ASSERT_EQ(run.states.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i)
    EXPECT_EQ(run.states[i], expected[i]) << "state " << i << ": " << to_string(run.states[i]);
  const WalkOutput& end = w.output();
  // stopped with the feet side by side at the step width (within what the feedback made of the CoM
  // target's velocity changes while the velocity decayed), 8 s of ~0.1 m/s ahead
  EXPECT_NEAR(end.foot[0].x(), end.foot[1].x(), 5e-3);
  EXPECT_NEAR(end.foot[0].y() - end.foot[1].y(), kWidth, 5e-3);
  EXPECT_GT(end.foot[0].x(), 0.4);
  EXPECT_EQ(end.foot[0].z(), 0.0);
  EXPECT_EQ(end.foot[1].z(), 0.0);
  // the velocity approached the request and decayed to zero; the stance foot alternated each step
  double vmax = 0.0;
  int switches = 0;
  for (std::size_t i = 1; i < run.out.size(); ++i) {
    vmax = std::max(vmax, run.out[i].velocity.x());
    if (run.out[i].stance != run.out[i - 1].stance) ++switches;
  }
  EXPECT_GT(vmax, 0.09);
  EXPECT_LE(vmax, 0.1 + 1e-12);
  EXPECT_EQ(switches, end.steps) << "one contact switch per step";
}

TEST(WalkBehaviour, TheSwingFootLiftsAndLandsWithZeroVelocityAndStaysFlat) {
  WalkParameters p;
  p.swing_height = 0.02;
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.request(Eigen::Vector3d(0.2, 0.0, 0.5));
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  WalkRun run;
  tick(w, f, 0.0, 6.0, run, [](double) {});
  // one full step in Walk: the ticks between two contact switches
  std::size_t a = 0, b = 0;
  for (std::size_t i = 1; i < run.out.size(); ++i)
    if (run.out[i].stance != run.out[i - 1].stance && run.out[i].state == WalkState::Walk && run.out[i].steps >= 6) {
      if (a == 0) a = i;
      else if (b == 0) b = i;
    }
  ASSERT_GT(b, a + 10);
  const int swing = run.out[a].stance == 0 ? 1 : 0;
  auto pos = [&](std::size_t i) { return run.out[i].foot[swing]; };
  // lift-off: where the foot stood, at rest
  EXPECT_LT((pos(a) - run.out[a - 1].foot[swing]).norm(), 1e-3) << "no jump at the contact switch";
  EXPECT_LT((pos(a + 1) - pos(a)).norm() / kDt, 0.05) << "lift-off velocity [m/s]";
  // landing: on the ground, at rest, where the next step's stance foot is
  EXPECT_NEAR(pos(b - 1).z(), 0.0, 2e-4);
  EXPECT_LT((pos(b - 1) - pos(b - 2)).norm() / kDt, 0.05) << "landing velocity [m/s]";
  EXPECT_LT((run.out[b].foot[swing] - pos(b - 1)).norm(), 1e-3);
  double top = 0.0;
  for (std::size_t i = a; i < b; ++i) top = std::max(top, pos(i).z());
  EXPECT_NEAR(top, p.swing_height, 1e-4);
  // the sole stays flat (a pure yaw) and turns by yaw rate x step time over the step
  for (std::size_t i = a; i < b; ++i) {
    const Eigen::Matrix3d R = quat_to_matrix(run.out[i].foot_q[swing]);
    EXPECT_NEAR(R(2, 2), 1.0, 1e-12);
  }
  const Eigen::Matrix3d R0 = quat_to_matrix(run.out[a].foot_q[swing]);
  const Eigen::Matrix3d R1 = quat_to_matrix(run.out[b - 1].foot_q[swing]);
  const double turned = std::atan2(R1(1, 0), R1(0, 0)) - std::atan2(R0(1, 0), R0(0, 0));
  EXPECT_NEAR(turned, 2.0 * run.out[a].velocity.z() * p.step_time, 0.02)
      << "the swing foot turns from one step behind the stance to one ahead";
}

TEST(WalkBehaviour, FootstepFeedbackIsOffForTheFirstStepsAndMovesTheLandingAfter) {
  WalkParameters p;
  p.error_bias_rate = 0.0;    // against the 3LP alone: a constant error is an error
  p.feedback_deadband = 0.0;  // every error is stepped on
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  WalkRun run;
  // the measured CoM 2 cm ahead of the command all the time
  const int n = static_cast<int>(4.0 / kDt);
  for (int k = 0; k < n; ++k) {
    WalkMeasurement m = f.m;
    m.com.x() += 0.02;
    const WalkOutput& o = w.update(k * kDt, m);
    run.out.push_back(o);
    f.follow(o);
  }
  bool before = false, after = false;
  for (const WalkOutput& o : run.out) {
    if (o.lifted_steps <= p.feedback_after_steps) {
      before = true;
      EXPECT_FALSE(o.feedback_on);
      EXPECT_EQ(o.landing_offset.norm(), 0.0);
    } else if (o.lifted_steps == p.feedback_after_steps + 1 && o.phase > 0.5) {  // the first step it moves
      after = true;
      EXPECT_TRUE(o.feedback_on);
      EXPECT_GT(o.landing_offset.x(), 0.02) << "a CoM ahead steps further ahead";
      EXPECT_LE(std::abs(o.footstep_adjustment.x()), p.max_footstep_adjustment + 1e-12);
    }
  }
  EXPECT_TRUE(before && after);
}

TEST(WalkBehaviour, ErrorsTheDeadbandCoversDoNotMoveTheLanding) {
  WalkParameters p;
  p.error_bias_rate = 0.0;
  p.feedback_deadband = 0.1;  // the 2 cm error's change of the landing (< 7 cm) is the ankle's
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  bool on = false;
  for (int k = 0; k < static_cast<int>(4.0 / kDt); ++k) {
    WalkMeasurement m = f.m;
    m.com.x() += 0.02;
    const WalkOutput& o = w.update(k * kDt, m);
    f.follow(o);
    on = on || o.feedback_on;
    EXPECT_EQ(o.landing_offset.norm(), 0.0);
  }
  EXPECT_TRUE(on);
}

TEST(WalkBehaviour, TheLearntBiasTakesARecurringErrorOffAndLeavesANewOne) {
  WalkParameters p;
  p.error_bias_rate = 0.2;
  p.footstep_feedback = false;  // the error the feedback would see, the follower's motion unchanged by it
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  double before = 0.0, raw_before = 0.0, after = 0.0;
  const int n = static_cast<int>(6.0 / kDt);
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    WalkMeasurement m = f.m;
    m.com.x() += 0.02;                     // recurring: always 2 cm ahead
    if (t > 5.0) m.com.y() += 0.02;        // new: 2 cm to the left from 5 s on
    const WalkOutput& o = w.update(t, m);
    f.follow(o);
    if (t > 4.0 && t < 5.0) {
      before = std::max(before, std::abs(o.error(1, 0)));
      raw_before = std::max(raw_before, std::abs(o.error(1, 0) + o.error_bias(1, 0)));
    }
    if (t > 5.05) after = std::max(after, std::abs(o.error(1, 1)));
  }
  EXPECT_NEAR(raw_before, 0.02, 1e-9) << "the raw error is the 2 cm";
  EXPECT_LT(before, 1e-3) << "the recurring 2 cm was learnt away";
  EXPECT_GT(after, 0.015) << "a new error is still seen";
}

TEST(WalkBehaviour, TheDamperWalksAlongAMeasuredVelocityErrorAndLetsItDecay) {
  WalkParameters p;
  p.footstep_feedback = false;  // the plan's velocity alone
  p.error_bias_rate = 0.0;      // a lasting error is an error
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.request(Eigen::Vector3d::Zero());
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  double vmax = 0.0, v_end = -1.0;  // the largest |vx| in the last second
  const int n = static_cast<int>(14.0 / kDt);
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    WalkMeasurement m = f.m;
    if (t > 2.0 && t < 4.0) m.com_velocity.x() += 0.2;  // pushed forward: 0.2 m/s more than planned for 2 s
    const WalkOutput& o = w.update(t, m);
    f.follow(o);
    vmax = std::max(vmax, o.velocity.x());
    if (t > 13.0) v_end = std::max(v_end, std::abs(o.velocity.x()));
  }
  EXPECT_GT(vmax, 0.1) << "the plan walked along the push";
  EXPECT_LE(vmax, p.speed_limits.x() + 1e-12);
  EXPECT_EQ(v_end, 0.0) << "and decayed back to the request (zero)";
  p.compliance = 0.0;  // off: the request alone
  WalkBehaviour off(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  off.request(Eigen::Vector3d::Zero());
  off.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower g;
  for (int k = 0; k < n; ++k) {
    WalkMeasurement m = g.m;
    if (k * kDt > 2.0 && k * kDt < 4.0) m.com_velocity.x() += 0.2;
    g.follow(off.update(k * kDt, m));
    EXPECT_EQ(off.output().velocity.x(), 0.0);
  }
}

TEST(WalkBehaviour, AFootLandingFurtherThanCommandedIsCorrected) {
  WalkParameters p;
  p.footstep_feedback = false;
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.request(Eigen::Vector3d(0.2, 0.0, 0.0));
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  // the robot's swing foot lands 1 cm further forward than commanded (relative to the stance foot)
  Eigen::Vector2d correction = Eigen::Vector2d::Zero();
  for (int k = 0; k < static_cast<int>(10.0 / kDt); ++k) {
    WalkMeasurement m = f.m;
    const WalkOutput& prev = w.output();
    if (prev.swing_lifted) m.sole[1 - prev.stance].x() += 0.01;
    const WalkOutput& o = w.update(k * kDt, m);
    f.follow(o);
    if (o.swing_lifted) correction = o.landing_correction;
  }
  EXPECT_NEAR(correction.x(), 0.01, 1e-3) << "learnt: the command lands 1 cm short so that the foot lands as planned";
  EXPECT_NEAR(correction.y(), 0.0, 1e-9);
}

TEST(WalkBehaviour, SidewaysTheTrailingFootClosesToTheStepWidth) {
  WalkBehaviour w(WalkParameters{}, ThreeLpParameters::paper_icub(), kDt, kWidth);
  const double v = 0.15, T = w.parameters().step_time;
  Eigen::Vector2d c, s, cv, sv;
  w.nominal(1.0, +1, Eigen::Vector2d(0.0, v), c, s, cv, sv);  // the left foot leads to the left
  EXPECT_NEAR(s.y(), kWidth + 2.0 * v * T, 1e-9);
  w.nominal(1.0, -1, Eigen::Vector2d(0.0, v), c, s, cv, sv);  // the right foot trails
  EXPECT_NEAR(s.y(), -kWidth, 1e-9);
  w.nominal(0.0, -1, Eigen::Vector2d(0.0, v), c, s, cv, sv);
  EXPECT_NEAR(s.y(), -kWidth - 2.0 * v * T, 1e-9) << "it lifts off where the last step left it";
}

TEST(WalkBehaviour, SidewaysTheFeetLiftAShareOfTheStepsSidewaysTravel) {
  WalkParameters p;
  p.velocity_rate = Eigen::Vector3d(1000.0, 1000.0, 1000.0);  // the request at once
  WalkBehaviour w(p, ThreeLpParameters::paper_icub(), kDt, kWidth);
  const double vy = 0.15;
  w.request(Eigen::Vector3d(0.0, vy, 0.0));
  w.start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  Follower f;
  WalkRun run;
  tick(w, f, 0.0, 4.0, run, [](double) {});
  double top = 0.0;
  for (const WalkOutput& o : run.out)
    if (o.state == WalkState::Walk && o.velocity.y() == vy) top = std::max(top, o.foot[o.stance == 0 ? 1 : 0].z());
  EXPECT_NEAR(top, p.sideways_lift * 2.0 * vy * p.step_time, 1e-4);
  EXPECT_GT(top, p.swing_height + 0.015) << "the default lifts a 0.15 m/s sideways step ~2 cm higher";
}

TEST(WalkBehaviour, TheComTargetLeadsThe3LpsByComLeadTimesTheForwardVelocity) {
  WalkParameters lead, none;
  for (WalkParameters* p : {&lead, &none}) {  // the plan alone: the request at once, nothing fed back
    p->velocity_rate = Eigen::Vector3d(1000.0, 1000.0, 1000.0);
    p->footstep_feedback = false;
    p->compliance = 0.0;
    p->landing_correction_rate = 0.0;
  }
  none.com_lead = 0.0;
  ASSERT_GT(lead.com_lead, 0.0);
  WalkBehaviour a(lead, ThreeLpParameters::paper_icub(), kDt, kWidth), b(none, ThreeLpParameters::paper_icub(), kDt, kWidth);
  const double vx = 0.2;
  Follower fa, fb;
  WalkRun ra, rb;
  for (WalkBehaviour* w : {&a, &b}) {
    w->request(Eigen::Vector3d(vx, 0.0, 0.0));
    w->start(0.0, standing_feet(), kFlat, 0.0, Eigen::Vector3d::Zero());
  }
  tick(a, fa, 0.0, 4.0, ra, [](double) {});
  tick(b, fb, 0.0, 4.0, rb, [](double) {});
  // the same steps; each step's CoM target ahead by the lead
  const WalkOutput &oa = ra.out.back(), &ob = rb.out.back();
  ASSERT_EQ(oa.steps, ob.steps);
  EXPECT_NEAR((oa.foot[oa.stance] - ob.foot[ob.stance]).norm(), 0.0, 1e-9);
  EXPECT_NEAR(oa.com.x() - ob.com.x(), lead.com_lead * vx, 1e-9);
  EXPECT_NEAR(oa.com.y() - ob.com.y(), 0.0, 1e-9) << "forward only";
}

TEST(WalkBehaviour, RequestsSaturateAndBadInputIsRefused) {
  WalkBehaviour w(WalkParameters{}, ThreeLpParameters::paper_icub(), kDt, kWidth);
  w.request(Eigen::Vector3d(2.0, -2.0, 5.0));
  EXPECT_TRUE(w.output().requested.isApprox(Eigen::Vector3d(0.3, -0.3, 1.0)));
  expect_error([&] { w.request(Eigen::Vector3d(NAN, 0, 0)); }, {"WalkBehaviour.request", "must be finite"});
  WalkParameters bad;
  bad.swing_height = -0.01;
  expect_error([&] { WalkBehaviour(bad, ThreeLpParameters::paper_icub(), kDt, kWidth); },
               {"WalkParameters.swing_height must be in [0, 0.2] [m], got -0.01"});
  bad = WalkParameters{};
  bad.trunk_tilt_gain = -1.0;
  expect_error([&] { WalkBehaviour(bad, ThreeLpParameters::paper_icub(), kDt, kWidth); },
               {"WalkParameters.trunk_tilt_gain must be in [0, 5], got -1"});
  bad = WalkParameters{};
  bad.sideways_lift = NAN;
  expect_error([&] { WalkBehaviour(bad, ThreeLpParameters::paper_icub(), kDt, kWidth); },
               {"WalkParameters.sideways_lift must be in [0, 1] [m/m], got nan"});
  bad = WalkParameters{};
  bad.compliance = 1.5;
  expect_error([&] { WalkBehaviour(bad, ThreeLpParameters::paper_icub(), kDt, kWidth); },
               {"WalkParameters.compliance must be in [0, 1], got 1.5"});
  bad = WalkParameters{};
  bad.landing_correction_rate = NAN;
  expect_error([&] { WalkBehaviour(bad, ThreeLpParameters::paper_icub(), kDt, kWidth); },
               {"WalkParameters.landing_correction_rate must be in [0, 1]"});
  GraspControllerSettings s;
  s.walk.step_time = 0.0;
  expect_error([&] { validate_grasp_settings(s); }, {"GraspControllerSettings.step_time must be in [0.05, 5] [s], got 0"});
  const GraspControllerSettings y = grasp_settings_from_yaml("swing_height: 0.03\nwalk_speed_limits: [0.2, 0.1, 0.5]\n"
                                                            "footstep_feedback: false\n");
  EXPECT_EQ(y.walk.swing_height, 0.03);
  EXPECT_EQ(y.walk.speed_limits, Eigen::Vector3d(0.2, 0.1, 0.5));
  EXPECT_FALSE(y.walk.footstep_feedback);
  EXPECT_EQ(grasp_settings_from_yaml(grasp_settings_to_yaml(y)).walk.speed_limits, y.walk.speed_limits);
}

// ---- in the controller

namespace {

Eigen::VectorXd standing(const RobotModel& model) { return dsh_test::icub_standing_on_floor(model); }
std::vector<FootPatch> feet() { return dsh_test::icub_feet(); }

// Sensors of a robot that is exactly at configuration q, its weight on the feet in `load` [N].
void sensors_at(const RobotModel& model, RobotData& d, const Eigen::VectorXd& q, double t, const std::array<double, 2>& load,
                RobotSensors& s) {
  s.time = t;
  s.q = q.tail(model.njoints);
  s.dq.setZero(model.njoints);
  s.imu_quat = q.segment<4>(3);
  s.base_pos = q.head<3>();
  s.base_quat = q.segment<4>(3);
  forward_kinematics(model, d, q);
  for (int f = 0; f < 2; ++f) {
    const Eigen::Matrix3d R = frame_placement(model, d, model.frame_id(f == 0 ? "l_foot" : "r_foot")).linear();
    s.foot_ft[f].force = R.transpose() * Eigen::Vector3d(0, 0, load[f]);
  }
  s.object_pos = Eigen::Vector3d(2.0, 0.0, 0.0);
}

}  // namespace

// A walk requested while the body sways (the ankles rocking, the CoM at ~0.2 m/s) waits until it has settled.
TEST(WalkInTheController, AWalkWaitsForTheSwayingBodyToSettle) {
  const RobotModel& model = dsh_test::icub_model();
  const Eigen::VectorXd q0 = standing(model);
  GraspControllerSettings s;
  s.auto_grasp = false;
  GraspController c(model, nullptr, feet(), q0, s);
  RobotData d = model.create_data();
  RobotSensors in;
  const int ankles[2] = {7 + model.joint_id("l_ankle_pitch"), 7 + model.joint_id("r_ankle_pitch")};
  double t = 0.0;
  auto tick = [&](double sway) {
    Eigen::VectorXd q = q0;
    for (int a : ankles) q[a] += sway * std::sin(2.0 * M_PI * 2.0 * t);   // 2 Hz
    sensors_at(model, d, q, t, {160.0, 160.0}, in);
    for (int a : ankles) in.dq[a - 7] = sway * 2.0 * M_PI * 2.0 * std::cos(2.0 * M_PI * 2.0 * t);
    c.step(in);
    t += s.dt;
  };
  for (int k = 0; k < 100; ++k) tick(0.0);
  c.request_walk(0.1, 0.0, 0.0);
  for (int k = 0; k < 100; ++k) tick(0.05);   // 0.5 s swaying
  EXPECT_EQ(c.locomotion(), Locomotion::Stand) << "no walk from a swaying stance";
  EXPECT_LT(c.data().settled_for, 0.3);
  int ticks = 0;
  while (c.locomotion() == Locomotion::Stand && ticks < 400) {
    tick(0.0);
    ++ticks;
  }
  EXPECT_EQ(c.locomotion(), Locomotion::Walk) << "still: it walks";
  EXPECT_GE(ticks * s.dt, 0.3 - 1e-9);
  EXPECT_LE(ticks * s.dt, 0.6) << "[s] once still, within the settle time and the estimate's lag";
}

TEST(WalkInTheController, StandWalkStandThroughTheLocomotionRegionWithoutAllocating) {
  const RobotModel& model = dsh_test::icub_model();
  const Eigen::VectorXd q0 = standing(model);
  GraspControllerSettings s;
  s.auto_grasp = false;
  GraspController c(model, nullptr, feet(), q0, s);
  RobotData d = model.create_data();
  RobotSensors in;
  Eigen::VectorXd q = q0;
  double t = 0.0;
  auto run = [&](int ticks) {
    for (int k = 0; k < ticks; ++k, t += s.dt) {
      const WalkOutput& w = c.data().walk;
      const bool walking = w.state != WalkState::Idle;
      std::array<double, 2> load{160.0, 160.0};
      if (walking && w.amplitude > 0.5) load = {w.stance == 0 ? 320.0 : 0.0, w.stance == 1 ? 320.0 : 0.0};
      sensors_at(model, d, q, t, load, in);
      c.step(in);
      q = c.command();  // a robot that tracks its command
    }
  };
  run(70);  // settled (a walk starts from a still CoM: its own test)
  EXPECT_EQ(c.locomotion(), Locomotion::Stand);
  c.request_walk(0.1, 0.0, 0.0);
  run(1);
  EXPECT_EQ(c.locomotion(), Locomotion::Walk);
  EXPECT_EQ(c.walk_state(), WalkState::Start);
  run(400);  // 2 s: walking
  EXPECT_EQ(c.walk_state(), WalkState::Walk);
  EXPECT_FALSE(c.data().ik_failed) << c.data().error;
  long allocations = 0;
  {
    dsh_test::AllocationWindow window;
    run(80);  // across contact switches
    allocations = window.total();
  }
  EXPECT_EQ(allocations, 0) << "allocations in 80 walking ticks";
  c.request_stop();
  run(2400);
  EXPECT_EQ(c.walk_state(), WalkState::Idle);
  EXPECT_EQ(c.locomotion(), Locomotion::Stand);
  // standing where it stopped: the feet side by side ahead of where they started, the CoM between them
  RobotData at = model.create_data();
  forward_kinematics(model, at, c.command());
  center_of_mass(model, at);
  const Eigen::Vector3d l = frame_placement(model, at, model.frame_id("l_sole")).translation();
  const Eigen::Vector3d r = frame_placement(model, at, model.frame_id("r_sole")).translation();
  EXPECT_GT(0.5 * (l.x() + r.x()), 0.05) << "2 s at the request's first-order approach of 0.1 m/s, then the stop";
  EXPECT_LT((l - c.data().walk.foot[0]).norm(), 2e-3) << "the command's feet are the walk's";
  EXPECT_LT((r - c.data().walk.foot[1]).norm(), 2e-3);
  EXPECT_NEAR(l.x(), r.x(), 2e-3) << "the last step lands beside the stance foot";
  EXPECT_NEAR(at.com.y(), 0.5 * (l.y() + r.y()), 5e-3);
  EXPECT_FALSE(c.data().ik_failed) << c.data().error;
}
