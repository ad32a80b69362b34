// Unit tests of dshumanoid/math/quaternion.hpp (appendix A of the paper, eqs. 21-26).
// Quaternions are (w, x, y, z); angular velocities are in the world frame.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "dshumanoid/math/quaternion.hpp"

namespace {

using dshumanoid::Quat;
constexpr double kPi = 3.14159265358979323846;

// Fixed seed: reproducible, but the values are not tuned to anything.
std::mt19937_64& rng() {
  static std::mt19937_64 gen(20240611u);
  return gen;
}

double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng()); }

Eigen::Vector3d random_axis() {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d a;
  do {
    a = Eigen::Vector3d(n(rng()), n(rng()), n(rng()));
  } while (a.norm() < 1e-3);
  return a.normalized();
}

// q = (cos(theta/2), sin(theta/2) n) of eq. 21, for any theta (both hemispheres).
Quat axis_angle_quat(const Eigen::Vector3d& axis, double theta) {
  Quat q;
  q[0] = std::cos(0.5 * theta);
  q.tail<3>() = std::sin(0.5 * theta) * axis;
  return q;
}

// Uniformly distributed unit quaternion (normalised 4-D Gaussian), w of either sign.
Quat random_unit_quat() {
  std::normal_distribution<double> n(0.0, 1.0);
  Quat q;
  do {
    q = Quat(n(rng()), n(rng()), n(rng()), n(rng()));
  } while (q.norm() < 1e-3);
  return q / q.norm();
}

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

// Same rotation: q and -q.
double rotation_distance(const Quat& a, const Quat& b) {
  return std::min((a - b).norm(), (a + b).norm());
}

}  // namespace

// ---------------------------------------------------------------- group axioms of eq. 22

TEST(QuatMultiply, Associativity) {
  for (int k = 0; k < 1000; ++k) {
    const Quat a = random_unit_quat(), b = random_unit_quat(), c = random_unit_quat();
    const Quat left = dshumanoid::quat_multiply(dshumanoid::quat_multiply(a, b), c);
    const Quat right = dshumanoid::quat_multiply(a, dshumanoid::quat_multiply(b, c));
    ASSERT_LT(max_abs(left - right), 1e-14) << "a=" << a.transpose() << " b=" << b.transpose()
                                            << " c=" << c.transpose();
  }
}

TEST(QuatMultiply, IdentityIsNeutralOnBothSides) {
  const Quat e = dshumanoid::quat_identity();
  EXPECT_EQ(e, Quat(1.0, 0.0, 0.0, 0.0));
  for (int k = 0; k < 1000; ++k) {
    const Quat q = random_unit_quat();
    ASSERT_LT(max_abs(dshumanoid::quat_multiply(e, q) - q), 1e-15);
    ASSERT_LT(max_abs(dshumanoid::quat_multiply(q, e) - q), 1e-15);
  }
}

TEST(QuatMultiply, ConjugateIsInverse) {
  const Quat e = dshumanoid::quat_identity();
  for (int k = 0; k < 1000; ++k) {
    const Quat q = random_unit_quat();
    const Quat qc = dshumanoid::quat_conjugate(q);
    EXPECT_EQ(qc[0], q[0]);
    EXPECT_EQ(qc.tail<3>(), Eigen::Vector3d(-q.tail<3>()));
    ASSERT_LT(max_abs(dshumanoid::quat_multiply(q, qc) - e), 1e-15) << q.transpose();
    ASSERT_LT(max_abs(dshumanoid::quat_multiply(qc, q) - e), 1e-15) << q.transpose();
  }
}

TEST(QuatMultiply, PreservesNorm) {
  for (int k = 0; k < 1000; ++k) {
    const Quat a = random_unit_quat(), b = random_unit_quat();
    ASSERT_NEAR(dshumanoid::quat_multiply(a, b).norm(), 1.0, 1e-15);
    // |a b| = |a| |b| also for non-unit quaternions.
    const double sa = uniform(0.1, 3.0), sb = uniform(0.1, 3.0);
    ASSERT_NEAR(dshumanoid::quat_multiply(sa * a, sb * b).norm(), sa * sb, 1e-14 * sa * sb);
  }
}

TEST(QuatMultiply, IsHamiltonProductLikeEigen) {
  // Composition of rotations: R(a (x) b) = R(a) R(b), and the same product as Eigen's.
  for (int k = 0; k < 1000; ++k) {
    const Quat a = random_unit_quat(), b = random_unit_quat();
    const Quat ab = dshumanoid::quat_multiply(a, b);
    const Quat eig = dshumanoid::from_eigen(dshumanoid::to_eigen(a) * dshumanoid::to_eigen(b));
    ASSERT_LT(max_abs(ab - eig), 1e-15);
    ASSERT_LT(max_abs(dshumanoid::quat_to_matrix(ab) -
                      dshumanoid::quat_to_matrix(a) * dshumanoid::quat_to_matrix(b)),
              1e-14);
  }
  // Unit imaginary units: i j = k, j i = -k, i i = -1.
  const Quat i(0, 1, 0, 0), j(0, 0, 1, 0), kq(0, 0, 0, 1);
  EXPECT_EQ(dshumanoid::quat_multiply(i, j), kq);
  EXPECT_EQ(dshumanoid::quat_multiply(j, i), Quat(-kq));
  EXPECT_EQ(dshumanoid::quat_multiply(i, i), Quat(-1, 0, 0, 0));
}

TEST(QuatConversions, EigenRoundTripKeepsScalarFirst) {
  const Quat q(0.5, 0.5, -0.5, 0.5);
  const Eigen::Quaterniond e = dshumanoid::to_eigen(q);
  EXPECT_EQ(e.w(), 0.5);
  EXPECT_EQ(e.x(), 0.5);
  EXPECT_EQ(e.y(), -0.5);
  EXPECT_EQ(e.z(), 0.5);
  EXPECT_EQ(dshumanoid::from_eigen(e), q);
}

// ---------------------------------------------------------------- exp / log (eqs. 24, 26)

TEST(QuatExpLog, RoundTripOnTenThousandRotationsIncludingSingularAngles) {
  // Angles: generic in [0, 2 pi), and within 1e-8 of 0, pi and 2 pi (q near (-1, 0, 0, 0)),
  // on both sides of each singular angle.
  int count = 0;
  double worst = 0.0;
  auto check = [&](const Quat& q, const char* what) {
    const Eigen::Vector3d r = dshumanoid::quat_log(q);
    EXPECT_LE(r.norm(), kPi + 1e-15) << what << " q=" << q.transpose();
    const Quat back = dshumanoid::quat_exp(r);
    const double err = max_abs(back - q);
    worst = std::max(worst, err);
    EXPECT_LT(err, 1e-12) << what << " q=" << q.transpose() << " exp(log q)=" << back.transpose();
    ++count;
  };
  const double singular[] = {0.0, kPi, 2.0 * kPi};
  for (int k = 0; k < 4000; ++k) check(axis_angle_quat(random_axis(), uniform(0.0, 2.0 * kPi)), "generic");
  for (int k = 0; k < 2000; ++k) check(random_unit_quat(), "uniform");
  for (int k = 0; k < 4000; ++k) {
    const double base = singular[k % 3];
    // |delta| from 1e-8 down to 1e-16 (log-uniform), random sign; plus a few exact singular.
    double delta = std::pow(10.0, uniform(-16.0, -8.0)) * (uniform(0.0, 1.0) < 0.5 ? -1.0 : 1.0);
    if (k % 200 == 0) delta = 0.0;
    if (k % 200 == 1) delta = 1e-8;
    if (k % 200 == 2) delta = -1e-8;
    const Quat q = axis_angle_quat(random_axis(), base + delta);
    check(q, base == 0.0 ? "near 0" : (base == kPi ? "near pi" : "near 2 pi"));
  }
  EXPECT_EQ(count, 10000);
  EXPECT_LT(worst, 1e-12);
}

TEST(QuatExpLog, LogOfIdentityAndAntipodeIsZero) {
  // Eq. 24: log q = 0 when vec(q) = 0, which includes (-1, 0, 0, 0).
  EXPECT_EQ(dshumanoid::quat_log(Quat(1, 0, 0, 0)), Eigen::Vector3d::Zero());
  EXPECT_EQ(dshumanoid::quat_log(Quat(-1, 0, 0, 0)), Eigen::Vector3d::Zero());
  EXPECT_EQ(dshumanoid::quat_exp(Eigen::Vector3d::Zero()), Quat(1, 0, 0, 0));
  // exp(log(-1,0,0,0)) is (1,0,0,0), the same (identity) rotation.
  const Quat back = dshumanoid::quat_exp(dshumanoid::quat_log(Quat(-1, 0, 0, 0)));
  EXPECT_EQ(back, Quat(1, 0, 0, 0));
  EXPECT_LT(max_abs(dshumanoid::quat_to_matrix(back) - Eigen::Matrix3d::Identity()), 1e-15);
  EXPECT_LT(max_abs(dshumanoid::quat_to_matrix(Quat(-1, 0, 0, 0)) - Eigen::Matrix3d::Identity()),
            1e-15);
}

TEST(QuatExpLog, LogIsHalfTheRotationVectorOfEigenAngleAxis) {
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d axis = random_axis();
    const double angle = uniform(1e-6, 2.0 * kPi - 1e-6);  // both hemispheres of the cover
    const Quat q = dshumanoid::from_eigen(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)));
    const Eigen::Vector3d r = dshumanoid::quat_log(q);
    ASSERT_LT(max_abs(r - 0.5 * angle * axis), 1e-12) << "angle=" << angle;
  }
  // A few exact values.
  const Quat qz = dshumanoid::from_eigen(
      Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())));
  EXPECT_LT(max_abs(dshumanoid::quat_log(qz) - Eigen::Vector3d(0, 0, kPi / 4)), 1e-15);
  EXPECT_LT(max_abs(dshumanoid::quat_log(Quat(0, 1, 0, 0)) - Eigen::Vector3d(kPi / 2, 0, 0)), 1e-15);
}

TEST(QuatExpLog, ExpOfHalfRotationVectorMatchesEigen) {
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d axis = random_axis();
    const double angle = uniform(0.0, 2.0 * kPi);
    const Quat q = dshumanoid::quat_exp(0.5 * angle * axis);
    const Quat expected =
        dshumanoid::from_eigen(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)));
    ASSERT_LT(max_abs(q - expected), 1e-14) << "angle=" << angle;
    ASSERT_NEAR(q.norm(), 1.0, 1e-15);
  }
  // Tiny rotation vectors keep full relative precision (sin(n)/n series).
  const Eigen::Vector3d tiny(3e-9, -4e-9, 1.2e-8);
  const Quat qt = dshumanoid::quat_exp(tiny);
  EXPECT_LT(max_abs(qt.tail<3>() - tiny), 1e-24);
  EXPECT_EQ(qt[0], std::cos(tiny.norm()));
}

TEST(RotationLog, IsTheRotationVectorOfAngleAxis) {
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d axis = random_axis();
    const double angle = uniform(0.0, kPi - 1e-6);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    ASSERT_LT(max_abs(dshumanoid::rotation_log(R) - angle * axis), 1e-12) << "angle=" << angle;
  }
  EXPECT_EQ(dshumanoid::rotation_log(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero());
}

// ---------------------------------------------------------------- rotation matrices

TEST(QuatToMatrix, AgreesWithEigenAngleAxis) {
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d axis = random_axis();
    const double angle = uniform(-2.0 * kPi, 2.0 * kPi);
    const Eigen::Matrix3d R = dshumanoid::quat_to_matrix(axis_angle_quat(axis, angle));
    ASSERT_LT(max_abs(R - Eigen::AngleAxisd(angle, axis).toRotationMatrix()), 1e-14);
    // q and -q give the same matrix.
    ASSERT_LT(max_abs(dshumanoid::quat_to_matrix(-axis_angle_quat(axis, angle)) - R), 1e-14);
  }
  // Exact: 90 degrees about z maps x to y.
  const Eigen::Matrix3d Rz = dshumanoid::quat_to_matrix(axis_angle_quat(Eigen::Vector3d::UnitZ(), kPi / 2));
  EXPECT_LT((Rz * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(QuatFromMatrix, InvertsQuatToMatrixWithNonNegativeScalar) {
  for (int k = 0; k < 2000; ++k) {
    const Quat q = random_unit_quat();
    const Quat back = dshumanoid::quat_from_matrix(dshumanoid::quat_to_matrix(q));
    ASSERT_GE(back[0], 0.0);
    ASSERT_LT(rotation_distance(back, q), 1e-13) << q.transpose();
  }
}

// ---------------------------------------------------------------- integration, angular velocity

TEST(QuatIntegrate, ConstantOmegaIsWorldFrameRotationOnTheLeft) {
  for (int trial = 0; trial < 50; ++trial) {
    const Quat q0 = random_unit_quat();
    const Eigen::Vector3d w = random_axis() * uniform(0.1, 6.0);  // [rad/s]
    const double dt = uniform(1e-3, 2e-2);
    const int steps = 200 + trial;
    Quat q = q0;
    for (int s = 0; s < steps; ++s) q = dshumanoid::quat_integrate(q, w, dt);
    const double t = steps * dt;
    const Eigen::Matrix3d expected =
        Eigen::AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix() *
        dshumanoid::quat_to_matrix(q0);
    ASSERT_LT(max_abs(dshumanoid::quat_to_matrix(q) - expected), 1e-11)
        << "w=" << w.transpose() << " t=" << t;
    ASSERT_NEAR(q.norm(), 1.0, 1e-12);
    // It must not be the body-frame (right) update, which differs for generic q0 and w.
    const Eigen::Matrix3d body_frame = dshumanoid::quat_to_matrix(q0) *
                                       Eigen::AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix();
    if (max_abs(body_frame - expected) > 1e-6) {
      EXPECT_GT(max_abs(dshumanoid::quat_to_matrix(q) - body_frame), 1e-7);
    }
  }
  // Zero angular velocity leaves q unchanged; zero dt too.
  const Quat q = random_unit_quat();
  EXPECT_EQ(dshumanoid::quat_integrate(q, Eigen::Vector3d::Zero(), 0.1), q);
  EXPECT_EQ(dshumanoid::quat_integrate(q, Eigen::Vector3d(1, 2, 3), 0.0), q);
}

TEST(QuatAngularVelocity, InvertsIntegrateDefaultAndShortestPath) {
  int default_longer_than_pi = 0;
  for (int k = 0; k < 2000; ++k) {
    const Quat q1 = random_unit_quat(), q2 = random_unit_quat();
    const double dt = uniform(1e-3, 1.0);
    // Default (paper): exactly q1, even when that means rotating by more than pi.
    const Eigen::Vector3d w = dshumanoid::quat_angular_velocity(q1, q2, dt);
    const Quat q1_default = dshumanoid::quat_integrate(q2, w, dt);
    ASSERT_LT(max_abs(q1_default - q1), 1e-12) << "q1=" << q1.transpose() << " q2=" << q2.transpose();
    EXPECT_LE((w * dt).norm(), 2.0 * kPi + 1e-12);
    if ((w * dt).norm() > kPi) ++default_longer_than_pi;
    // Shortest path: same rotation (q1 or -q1), |w dt| <= pi.
    const Eigen::Vector3d ws = dshumanoid::quat_angular_velocity(q1, q2, dt, true);
    const Quat q1_short = dshumanoid::quat_integrate(q2, ws, dt);
    ASSERT_LT(rotation_distance(q1_short, q1), 1e-12) << "q1=" << q1.transpose() << " q2=" << q2.transpose();
    ASSERT_LT(max_abs(dshumanoid::quat_to_matrix(q1_short) - dshumanoid::quat_to_matrix(q1)), 1e-12);
    EXPECT_LE((ws * dt).norm(), kPi + 1e-12);
    EXPECT_LE(ws.norm(), w.norm() + 1e-9);
  }
  // For random pairs about half of the relative quaternions have a negative scalar part, where
  // the default rotates the long way round (by more than pi).
  EXPECT_GT(default_longer_than_pi, 500);
  EXPECT_LT(default_longer_than_pi, 1500);

  // Known value: q2 = identity, q1 = 90 degrees about x in 0.5 s -> w = (pi, 0, 0).
  const Quat q1 = axis_angle_quat(Eigen::Vector3d::UnitX(), kPi / 2);
  const Eigen::Vector3d w = dshumanoid::quat_angular_velocity(q1, dshumanoid::quat_identity(), 0.5);
  EXPECT_LT((w - Eigen::Vector3d(kPi, 0, 0)).norm(), 1e-14);
  // Same rotation given as -q1: the default goes the long way (3/2 pi the other way round).
  const Eigen::Vector3d w_long = dshumanoid::quat_angular_velocity(-q1, dshumanoid::quat_identity(), 0.5);
  EXPECT_LT((w_long - Eigen::Vector3d(-3.0 * kPi, 0, 0)).norm(), 1e-13);
  const Eigen::Vector3d w_short =
      dshumanoid::quat_angular_velocity(-q1, dshumanoid::quat_identity(), 0.5, true);
  EXPECT_LT((w_short - Eigen::Vector3d(kPi, 0, 0)).norm(), 1e-14);
  // Identical orientations: zero velocity.
  const Quat q = random_unit_quat();
  EXPECT_LT(dshumanoid::quat_angular_velocity(q, q, 0.01).norm(), 1e-12);
}

// ---------------------------------------------------------------- bad input

TEST(QuatNormalize, NormalisesAndRejectsZeroAndNonFinite) {
  const Quat q(1.0, 2.0, -2.0, 4.0);
  const Quat n = dshumanoid::quat_normalize(q);
  EXPECT_NEAR(n.norm(), 1.0, 1e-15);
  EXPECT_LT(max_abs(n - q / 5.0), 1e-16);

  EXPECT_THROW(dshumanoid::quat_normalize(Quat::Zero()), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    Quat bad(1.0, 0.0, 0.0, 0.0);
    bad[i] = nan;
    EXPECT_THROW(dshumanoid::quat_normalize(bad), std::invalid_argument) << "NaN at " << i;
    bad[i] = inf;
    EXPECT_THROW(dshumanoid::quat_normalize(bad), std::invalid_argument) << "Inf at " << i;
  }
  try {
    dshumanoid::quat_normalize(Quat::Zero());
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("quat_normalize"), std::string::npos) << e.what();
  }
}

TEST(QuatAngularVelocity, RejectsNonPositiveOrNonFiniteDt) {
  const Quat q1 = random_unit_quat(), q2 = random_unit_quat();
  for (double dt : {0.0, -0.0, -1e-3, -1.0, std::numeric_limits<double>::quiet_NaN(),
                    std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(dshumanoid::quat_angular_velocity(q1, q2, dt), std::invalid_argument) << dt;
    EXPECT_THROW(dshumanoid::quat_angular_velocity(q1, q2, dt, true), std::invalid_argument) << dt;
  }
  EXPECT_NO_THROW(dshumanoid::quat_angular_velocity(q1, q2, 1e-9));
}
