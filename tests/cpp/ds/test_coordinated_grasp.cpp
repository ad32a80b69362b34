// The coordinated grasp (ds/coordinated_grasp.hpp) as Sec. II-A states it: the virtual object
// starts at the hands' midpoint, eq. 13 with the object's angular velocity tracks a turning
// object without lag, tau_x falls the tick the object is unreachable; bad input changes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dshumanoid/ds/coordinated_grasp.hpp"
#include "dshumanoid/ds/quaternion_ds.hpp"
#include "dshumanoid/math/quaternion.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

constexpr double kDt = 0.005;
constexpr double kPi = 3.14159265358979323846;

double angle_deg(const Quat& a, const Quat& b) {
  return 2.0 * quat_log(quat_multiply(a, quat_conjugate(nearest_sign(a, b)))).norm() * 180.0 / kPi;
}

Quat about_z(double angle) { return Quat(std::cos(angle / 2), 0.0, 0.0, std::sin(angle / 2)); }

// Hands standing 40 cm apart, a 12 x 20 x 12 cm box 35 cm in front of them.
class CoordinatedGraspTest : public ::testing::Test {
 protected:
  CoordinatedGraspTest() : grasp(VirtualObjectParameters{}, GraspDsParameters{}, box()) {
    standing[kLeft].x = Eigen::Vector3d(0.15, 0.2, 0.7);
    standing[kRight].x = Eigen::Vector3d(0.15, -0.2, 0.7);
    in.object.x = Eigen::Vector3d(0.5, 0.0, 0.6);
    in.standing = standing;
    CoordinatedGrasp::reset(state, standing, in.object.q);
  }
  static BoxGraspParameters box() {
    BoxGraspParameters b;
    b.size = Eigen::Vector3d(0.12, 0.20, 0.12);
    return b;
  }
  Eigen::Vector3d midpoint() const { return 0.5 * (state.ds.hand[kLeft].x + state.ds.hand[kRight].x); }

  CoordinatedGrasp grasp;
  std::array<Pose, 2> standing;
  CoordinatedGraspInput in;
  CoordinatedGraspState state;
};

}  // namespace

TEST_F(CoordinatedGraspTest, TheVirtualObjectStartsAtTheHandsMidpoint) {
  EXPECT_LT((state.virtual_object.x - midpoint()).norm(), 1e-12) << "reset: at the hands' midpoint";
  EXPECT_LT(angle_deg(state.virtual_object.q, in.object.q), 1e-9) << "with the object's orientation";
  // unreachable: it stays put (tau_x 0, the hands at standing)
  for (int k = 0; k < 100; ++k) grasp.step(state, in, kDt);
  EXPECT_LT((state.virtual_object.x - midpoint()).norm(), 1e-12);
  EXPECT_EQ(state.ds.tau_x.tau, 0.0);
  // the first reachable tick: its grasp points are on the virtual object at the hands' midpoint
  in.reachable = true;
  const Eigen::Vector3d mid = midpoint();
  const CoordinatedGraspOutput first = grasp.step(state, in, kDt);
  EXPECT_LT((first.virtual_object.x - mid).norm(), 1e-12);
  EXPECT_GT((first.virtual_object.x - in.object.x).norm(), 0.3) << "not at the object";
  EXPECT_LT((0.5 * (first.points.pose[kLeft].x + first.points.pose[kRight].x) - mid).norm(), 1e-12);
  // then eq. 13 takes it to the object (A_x = -2.5 /s: e^-10 after 4 s) and the hands onto the grasp points
  for (int k = 0; k < 800; ++k) grasp.step(state, in, kDt);
  EXPECT_LT((state.virtual_object.x - in.object.x).norm(), 1e-3);
  EXPECT_GT(state.ds.tau_x.tau, 0.99);
  const CoordinatedGraspOutput o = grasp.step(state, in, kDt);
  for (int h = 0; h < 2; ++h) EXPECT_LT((state.ds.hand[h].x - o.points.pose[h].x).norm(), 5e-3) << h;
}

// The object turns at 0.5 rad/s: with omega_o in eq. 13 the virtual object keeps up (<= 1 deg);
// without it (the controller before the sensors carried it) it lags by ~7.6 deg.
TEST_F(CoordinatedGraspTest, TracksAnObjectTurningAtHalfARadianPerSecondWithin1Degree) {
  in.reachable = true;
  constexpr double rate = 0.5;  // [rad/s]
  auto worst_lag = [&](bool with_angular_velocity) {
    CoordinatedGrasp::reset(state, standing, in.object.q);
    double worst = 0.0;
    for (int k = 0; k < 1200; ++k) {
      const double t = k * kDt;
      in.object.q = about_z(rate * t);
      in.object_twist.w = with_angular_velocity ? Eigen::Vector3d(0, 0, rate) : Eigen::Vector3d::Zero();
      const CoordinatedGraspOutput o = grasp.step(state, in, kDt);
      if (t > 2.0) worst = std::max(worst, angle_deg(o.virtual_object.q, in.object.q));  // after 15 time constants
    }
    return worst;
  };
  const double lag = worst_lag(true);
  const double lag_without = worst_lag(false);
  EXPECT_LE(lag, 1.0) << "[deg]";
  EXPECT_GT(lag_without, 5.0) << "[deg] omega_o = 0 lags (the test can tell)";
  std::printf("orientation lag at 0.5 rad/s: %.4f deg with omega_o, %.2f deg without\n", lag, lag_without);
}

TEST_F(CoordinatedGraspTest, TauXFallsTheTickTheObjectIsUnreachable) {
  in.reachable = true;
  for (int k = 0; k < 600; ++k) grasp.step(state, in, kDt);
  ASSERT_GT(state.ds.tau_x.tau, 0.99);
  const double before = state.ds.tau_x.tau;
  in.reachable = false;
  in.object.x.x() += 0.5;  // taken away
  const Eigen::Vector3d where = state.virtual_object.x;
  const CoordinatedGraspOutput o = grasp.step(state, in, kDt);
  EXPECT_LT(state.ds.tau_x.tau, before) << "tau_x falls in the first unreachable tick";
  EXPECT_LT(state.ds.tau_x.tau_dot, 0.0);
  EXPECT_EQ(state.ds.tau_q, 0) << "tau_q switches at once (eq. 6)";
  EXPECT_FALSE(state.tracking);
  EXPECT_EQ(o.virtual_object.x, where) << "the virtual object does not chase it";
  EXPECT_EQ(o.virtual_twist.v.norm(), 0.0);
  // the hands go home as fast as tau_x falls (4 /s: below 1e-2 after 1.66 s), not held back
  for (int k = 0; k < 400; ++k) grasp.step(state, in, kDt);
  EXPECT_LT(state.ds.tau_x.tau, 1e-2);
  for (int h = 0; h < 2; ++h) EXPECT_LT((state.ds.hand[h].x - standing[h].x).norm(), 0.01) << "back at standing";
  EXPECT_EQ(state.virtual_object.x, where);
  // reachable again: the next grasp starts at the hands' midpoint
  in.reachable = true;
  const Eigen::Vector3d mid = midpoint();
  EXPECT_LT((grasp.step(state, in, kDt).virtual_object.x - mid).norm(), 1e-12);
}

TEST_F(CoordinatedGraspTest, BadInputIsNamedAndChangesNothing) {
  in.reachable = true;
  for (int k = 0; k < 10; ++k) grasp.step(state, in, kDt);
  const CoordinatedGraspState before = state;
  auto unchanged = [&] {
    EXPECT_EQ(state.virtual_object.x, before.virtual_object.x);
    EXPECT_EQ(state.ds.tau_x.tau, before.ds.tau_x.tau);
    EXPECT_EQ(state.ds.hand[kLeft].x, before.ds.hand[kLeft].x);
    EXPECT_EQ(state.box.expansion, before.box.expansion);
  };
  CoordinatedGraspInput bad = in;
  bad.object_twist.w.x() = std::numeric_limits<double>::quiet_NaN();
  expect_error([&] { grasp.step(state, bad, kDt); }, {"object angular velocity"});
  unchanged();
  bad = in;
  bad.object.q = Quat(1.0, 1.0, 0.0, 0.0);
  expect_error([&] { grasp.step(state, bad, kDt); }, {"quaternion", "unit"});
  unchanged();
  bad = in;
  bad.standing[kRight].x.y() = std::numeric_limits<double>::infinity();
  expect_error([&] { grasp.step(state, bad, kDt); }, {"right hand", "standing"});
  unchanged();
  expect_error([&] { grasp.step(state, in, 0.0); }, {"dt"});
  unchanged();
  std::array<Pose, 2> hands = standing;
  hands[kLeft].q = Quat(0.0, 0.0, 0.0, 0.0);
  expect_error([&] { CoordinatedGrasp::reset(state, hands, in.object.q); }, {"left hand quaternion", "unit"});
  BoxGraspParameters flat = box();
  flat.size.z() = 0.0;
  expect_error([&] { CoordinatedGrasp g(VirtualObjectParameters{}, GraspDsParameters{}, flat); }, {"box size"});
}
