// Grasp-DS (eqs. 3, 6), virtual-object DS (eq. 13), walk-DS and their stability conditions.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ds/quaternion_ds.hpp"
#include "dshumanoid/ds/virtual_object_ds.hpp"
#include "dshumanoid/ds/walk_ds.hpp"
#include "dshumanoid/math/quaternion.hpp"

using namespace dshumanoid;

namespace {

Quat random_quat(std::mt19937& gen) {
  std::normal_distribution<double> n;
  return quat_normalize(Quat(n(gen), n(gen), n(gen), n(gen)));
}

double rotation_angle(const Quat& a, const Quat& b) {
  return 2.0 * quat_log(quat_multiply(a, quat_conjugate(nearest_sign(a, b)))).norm();
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SyncVariable, RisesFromRestAsTheClosedFormWithoutOvershoot) {
  SyncVariable s;
  const double w = 4.0, dt = 1e-3;
  double previous = 0.0;
  for (int i = 1; i <= 3000; ++i) {
    s.step(1.0, w, dt);
    EXPECT_GE(s.tau, previous);
    EXPECT_LE(s.tau, 1.0);
    previous = s.tau;
    const double t = i * dt;
    ASSERT_NEAR(s.tau, 1.0 - (1.0 + w * t) * std::exp(-w * t), 1e-12);
  }
}

TEST(SyncVariable, DerivativeIsContinuousUnderSwitching) {
  // tau_dot changes by at most |tau_ddot| dt per tick, |tau_ddot| <= w^2 + 2 w max|tau_dot|.
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SyncVariable s;
  const double w = 4.0, dt = 1e-3;
  double target = 1.0, max_rate = 0.0;
  for (int i = 0; i < 20000; ++i) {
    if (u(gen) < 0.002) target = 1.0 - target;
    const double before = s.tau_dot;
    s.step(target, w, dt);
    max_rate = std::max(max_rate, std::abs(s.tau_dot));
    ASSERT_GE(s.tau, 0.0);
    ASSERT_LE(s.tau, 1.0);
    ASSERT_LE(std::abs(s.tau_dot - before), (w * w + 2.0 * w * max_rate) * dt + 1e-12);
  }
}

TEST(GraspDs, PositionConvergesWithNonIncreasingLyapunov) {
  std::mt19937 gen(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d x_v(0.3, 0.1, 0.6), x_star(0.1, 0.15, 0.5);
  Eigen::Matrix3d A;
  A << -1.0, 0.2, 0.0, 0.2, -0.8, 0.1, 0.0, 0.1, -1.2;
  for (double tau : {0.0, 0.5, 1.0}) {
    const Eigen::Vector3d a = tau * x_v + (1 - tau) * x_star;
    for (int trial = 0; trial < 1000; ++trial) {
      Eigen::Vector3d x(u(gen), u(gen), u(gen));
      double V = 0.5 * (x - a).squaredNorm();
      for (int k = 0; k < 3000; ++k) {
        x += 0.01 * GraspDs::position_velocity(x, x_v, Eigen::Vector3d::Zero(), x_star, tau, 0.0, A);
        const double V_new = 0.5 * (x - a).squaredNorm();
        ASSERT_LE(V_new, V + 1e-15);
        V = V_new;
      }
      ASSERT_LT((x - a).norm(), 1e-6);
    }
  }
}

TEST(GraspDs, OrientationConvergesFromEverywhereIncludingTheAntipode) {
  std::mt19937 gen(2);
  std::normal_distribution<double> n(0.0, 1e-6);
  const Quat target = random_quat(gen);
  const Eigen::Matrix3d A = -3.0 * Eigen::Matrix3d::Identity();
  for (int trial = 0; trial < 1000; ++trial) {
    Quat q = random_quat(gen);
    if (trial < 20) q = quat_normalize(Quat(-target + Quat(n(gen), n(gen), n(gen), n(gen))));  // ~ -target
    if (trial >= 20 && trial < 40) q = quat_normalize(quat_multiply(Quat(0, 0, 1, 0), target));  // half turn
    if (trial >= 40 && trial < 60) q = -random_quat(gen);
    double V = orientation_lyapunov(q, target);
    for (int k = 0; k < 700; ++k) {
      const Eigen::Vector3d w = GraspDs::orientation_velocity(q, target, Eigen::Vector3d::Zero(), target, 1, A);
      q = quat_integrate(q, w, 0.02);
      const double V_new = orientation_lyapunov(q, target);
      ASSERT_LE(V_new, V + 1e-12) << "trial " << trial << " step " << k;
      V = V_new;
    }
    ASSERT_LT(rotation_angle(q, target), 1e-4) << "trial " << trial;
  }
}

TEST(GraspDs, StepTracksGraspPointsThenReturnsToStanding) {
  const GraspDs ds;
  GraspDsState state;
  GraspTargets targets;
  for (int h = 0; h < 2; ++h) {
    state.hand[h].x = Eigen::Vector3d(0.1, h == 0 ? 0.15 : -0.15, 0.5);
    targets.standing[h] = state.hand[h];
    targets.grasp[h].x = state.hand[h].x + Eigen::Vector3d(0.2, 0.0, 0.1);
    targets.grasp[h].q = from_eigen(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())));
  }
  targets.reachable = true;
  for (int k = 0; k < 2000; ++k) ds.step(state, targets, 0.01);
  EXPECT_EQ(state.tau_q, 1);
  for (int h = 0; h < 2; ++h) {
    EXPECT_LT((state.hand[h].x - targets.grasp[h].x).norm(), 1e-6);
    EXPECT_LT(rotation_angle(state.hand[h].q, targets.grasp[h].q), 1e-6);
  }
  targets.reachable = false;
  for (int k = 0; k < 2000; ++k) ds.step(state, targets, 0.01);
  EXPECT_EQ(state.tau_q, 0);
  for (int h = 0; h < 2; ++h) {
    EXPECT_LT((state.hand[h].x - targets.standing[h].x).norm(), 1e-6);
    EXPECT_LT(rotation_angle(state.hand[h].q, targets.standing[h].q), 1e-6);
  }
}

TEST(GraspDs, RefusesGainsViolatingConditions5And8) {
  GraspDsParameters p;
  p.A_x[1] = Eigen::Vector3d(-1.0, -1.0, 0.25).asDiagonal();
  const std::string msg = error_of([&] { GraspDs ds(p); });
  EXPECT_NE(msg.find("right hand"), std::string::npos) << msg;
  EXPECT_NE(msg.find("0.25"), std::string::npos) << msg;
  GraspDsParameters q;
  q.A_q[0](0, 1) = 0.3;
  EXPECT_NE(error_of([&] { GraspDs ds(q); }).find("symmetric"), std::string::npos);
}

TEST(VirtualObjectDs, ConvergesToAnObjectMovingAtConstantTwist) {
  std::mt19937 gen(4);
  const VirtualObjectDs ds;
  Pose v, o;
  v.x = Eigen::Vector3d(0.5, -0.2, 0.1);
  v.q = random_quat(gen);
  o.q = random_quat(gen);
  Twist t;
  t.v = Eigen::Vector3d(0.1, 0.0, -0.05);
  t.w = Eigen::Vector3d(0.0, 0.3, 0.2);
  const double dt = 0.002;
  for (int k = 0; k < 3000; ++k) {
    ds.step(v, o, t, dt);
    o.x += t.v * dt;
    o.q = quat_integrate(o.q, t.w, dt);
  }
  EXPECT_LT((v.x - o.x).norm(), 1e-5);
  EXPECT_LT(rotation_angle(v.q, o.q), 1e-5);
  const Twist tv = ds.velocity(v, o, t);
  EXPECT_LT((tv.v - t.v).norm(), 1e-4);
  EXPECT_LT((tv.w - t.w).norm(), 1e-4);
}

TEST(VirtualObjectDs, ConvergesFrom1000RandomStatesWithNonIncreasingLyapunov) {
  // Theorem 2: V_x = |x_v - x_o|^2 / 2 and V_q = eq. 27's (s_o - s_v)^2 + |u_o - u_v|^2 decrease.
  std::mt19937 gen(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const VirtualObjectDs ds;
  Pose o;
  o.x = Eigen::Vector3d(0.3, 0.0, 0.6);
  o.q = random_quat(gen);
  const Twist still;
  for (int trial = 0; trial < 1000; ++trial) {
    Pose v;
    v.x = Eigen::Vector3d(u(gen), u(gen), u(gen));
    v.q = trial < 20 ? quat_normalize(Quat(-o.q + 1e-6 * Quat(u(gen), u(gen), u(gen), u(gen)))) : random_quat(gen);
    double Vx = 0.5 * (v.x - o.x).squaredNorm(), Vq = orientation_lyapunov(v.q, o.q);
    for (int k = 0; k < 1500; ++k) {
      ds.step(v, o, still, 0.005);
      const double Vx_new = 0.5 * (v.x - o.x).squaredNorm(), Vq_new = orientation_lyapunov(v.q, o.q);
      ASSERT_LE(Vx_new, Vx + 1e-15);
      ASSERT_LE(Vq_new, Vq + 1e-12) << "trial " << trial << " step " << k;
      Vx = Vx_new;
      Vq = Vq_new;
    }
    ASSERT_LT((v.x - o.x).norm(), 1e-6);
    ASSERT_LT(rotation_angle(v.q, o.q), 1e-6);
  }
}

TEST(BoxGrasp, FacesAlignedWithTheHandsAndPalmsInward) {
  std::mt19937 gen(5);
  BoxGraspParameters p;
  p.size = Eigen::Vector3d(0.3, 0.1, 0.2);
  p.approach_offset = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    BoxGraspState s;
    Pose object;
    object.q = random_quat(gen);
    const Eigen::Matrix3d R = quat_to_matrix(object.q);
    const GraspPoints g = box_grasp_points(p, s, object, Twist{}, Eigen::Vector3d(0, 0.2, 0), Eigen::Vector3d(0, -0.2, 0),
                                           Eigen::Vector3d::UnitX(), false, 0.01);
    int best;
    R.row(1).cwiseAbs().maxCoeff(&best);
    ASSERT_EQ(g.axis, best);
    const Eigen::Vector3d across = g.pose[0].x - g.pose[1].x;
    ASSERT_NEAR(across.norm(), p.size[best], 1e-12);
    ASSERT_GT(across.y(), 0.0);
    ASSERT_LT((quat_to_matrix(g.pose[0].q).col(2) + across.normalized()).norm(), 1e-12);
    ASSERT_LT((quat_to_matrix(g.pose[1].q).col(2) - across.normalized()).norm(), 1e-12);
  }
}

// hand_drop lowers both hand frames along the faces, across the forward axis (world -z for an upright
// box, any yaw), without changing the squeeze axis or the palms' orientation; the twists follow.
TEST(BoxGrasp, HandDropLowersBothHandsAlongTheFaces) {
  BoxGraspParameters p;
  p.size = Eigen::Vector3d(0.12, 0.2, 0.12);
  p.approach_offset = 0.0;
  BoxGraspParameters dropped = p;
  dropped.hand_drop = 0.04;
  for (double yaw : {0.0, 0.3, -0.35}) {
    Pose object;
    object.x = Eigen::Vector3d(0.3, 0.05, 0.56);
    object.q = quat_from_matrix(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix());
    Twist turning;
    turning.w = Eigen::Vector3d(0, 0, 0.5);
    BoxGraspState s0, s1;
    const GraspPoints a = box_grasp_points(p, s0, object, turning, Eigen::Vector3d(0.3, 0.2, 0.6),
                                           Eigen::Vector3d(0.3, -0.2, 0.6), Eigen::Vector3d::UnitX(), false, 0.01);
    const GraspPoints b = box_grasp_points(dropped, s1, object, turning, Eigen::Vector3d(0.3, 0.2, 0.6),
                                           Eigen::Vector3d(0.3, -0.2, 0.6), Eigen::Vector3d::UnitX(), false, 0.01);
    for (int h = 0; h < 2; ++h) {
      EXPECT_LT((b.pose[h].x - a.pose[h].x - Eigen::Vector3d(0, 0, -0.04)).norm(), 1e-12) << "yaw " << yaw << " hand " << h;
      EXPECT_LT(rotation_angle(a.pose[h].q, b.pose[h].q), 1e-12);
      // a vertical offset turning about z moves as the object turns: no added velocity
      EXPECT_LT((b.twist[h].v - a.twist[h].v).norm(), 1e-12);
    }
  }
  BoxGraspState s;
  dropped.hand_drop = std::nan("");
  EXPECT_THROW(box_grasp_points(dropped, s, Pose{}, Twist{}, Eigen::Vector3d(0, 0.2, 0), Eigen::Vector3d(0, -0.2, 0),
                                Eigen::Vector3d::UnitX(), false, 0.01),
               std::invalid_argument);
}

// support_clearance caps hand_drop so the hand frames stay that far above the box's lowest point
// (the iCub's hand reaches ~3.5 cm below its frame: dropped 4 cm on a short box it lands on the table)
TEST(BoxGrasp, SupportClearanceKeepsTheHandsAboveTheSupport) {
  BoxGraspParameters p;
  p.approach_offset = 0.0;
  p.hand_drop = 0.04;
  p.support_clearance = 0.04;
  Pose object;
  object.x = Eigen::Vector3d(0.3, 0.0, 0.5);
  auto hand_z = [&](double height, double pitch) {
    p.size = Eigen::Vector3d(0.12, 0.16, height);
    object.q = quat_from_matrix(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix());
    BoxGraspState st;
    const GraspPoints g = box_grasp_points(p, st, object, Twist{}, Eigen::Vector3d(0.3, 0.2, 0.5),
                                           Eigen::Vector3d(0.3, -0.2, 0.5), Eigen::Vector3d::UnitX(), false, 0.01);
    EXPECT_NEAR(g.pose[0].x.z(), g.pose[1].x.z(), 1e-12);
    return g.pose[0].x.z() - object.x.z();
  };
  EXPECT_NEAR(hand_z(0.20, 0.0), -0.04, 1e-12) << "a tall box: the full drop";
  EXPECT_NEAR(hand_z(0.12, 0.0), -0.02, 1e-12) << "12 cm: 4 cm above its bottom";
  EXPECT_NEAR(hand_z(0.08, 0.0), 0.0, 1e-12) << "8 cm: no drop (never raised)";
  // pitched 0.2 rad about the squeeze axis, its lowest edge is lower: 0.5 (0.12 sin + 0.12 cos) below the centre
  const double low = 0.5 * (0.12 * std::sin(0.2) + 0.12 * std::cos(0.2));
  EXPECT_NEAR(hand_z(0.12, 0.2), -(low - 0.04), 1e-9) << "4 cm above the lowest edge";
  p.support_clearance = 0.0;
  EXPECT_NEAR(hand_z(0.12, 0.0), -0.04, 1e-12) << "no clearance set: hand_drop as given";
  BoxGraspState s;
  p.support_clearance = std::nan("");
  EXPECT_THROW(box_grasp_points(p, s, object, Twist{}, Eigen::Vector3d(0, 0.2, 0), Eigen::Vector3d(0, -0.2, 0),
                                Eigen::Vector3d::UnitX(), false, 0.01),
               std::invalid_argument);
}

TEST(WalkDs, ConvergesAndSaturates) {
  WalkDsParameters p;
  p.A << -1.0, 0.3, 0.3, -0.5;
  p.target = Eigen::Vector2d(2.0, -1.0);
  const WalkDs ds(p);
  std::mt19937 gen(6);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  for (int trial = 0; trial < 1000; ++trial) {
    Eigen::Vector2d x(u(gen), u(gen));
    double V = (x - p.target).squaredNorm();
    for (int k = 0; k < 6000; ++k) {
      const Eigen::Vector2d v = ds.velocity(x);
      ASSERT_LE(v.norm(), p.max_speed + 1e-12);
      x += 0.01 * v;
      const double V_new = (x - p.target).squaredNorm();
      ASSERT_LE(V_new, V + 1e-15);
      V = V_new;
    }
    ASSERT_LT((x - p.target).norm(), 1e-3);
  }
  EXPECT_NEAR(wrap_angle(3.0 * M_PI), -M_PI, 1e-12);
  EXPECT_NEAR(ds.heading_rate(0.0, Eigen::Vector2d(0.0, 1.0)), p.max_turn_rate, 1e-12);
}
