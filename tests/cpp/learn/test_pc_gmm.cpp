// PC-GMM clustering: the NIW marginal against the closed-form Student-t predictive, clusters that
// differ in position or in velocity direction, reproducibility with a seed, bad input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <random>

#include "dshumanoid/learn/pc_gmm.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

// log pdf of the multivariate Student-t (dof v, location m, scale matrix S) at x.
double log_student_t(const Eigen::VectorXd& x, double v, const Eigen::VectorXd& m, const Eigen::MatrixXd& S) {
  const int d = static_cast<int>(x.size());
  const Eigen::VectorXd e = x - m;
  const double q = e.dot(S.ldlt().solve(e));
  return std::lgamma(0.5 * (v + d)) - std::lgamma(0.5 * v) - 0.5 * d * std::log(v * M_PI) -
         0.5 * std::log(S.determinant()) - 0.5 * (v + d) * std::log1p(q / v);
}

// Straight segment from a to b, n points, velocity along it.
void segment(LpvPoints& X, LpvPoints& V, int row, int n, Eigen::Vector2d a, Eigen::Vector2d b, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1);
    X.row(row + i) = (a + s * (b - a)).transpose() + Eigen::RowVector2d(noise(rng), noise(rng));
    V.row(row + i) = (b - a).transpose();
  }
}

}  // namespace

TEST(NiwMarginal, OnePointIsTheStudentTPredictive) {
  // Murphy 2007 eq. 258: p(x) = t_{nu0 - M + 1}(x | mu0, Lambda0 (kappa0 + 1) / (kappa0 (nu0 - M + 1))).
  Eigen::Vector3d mu0(0.1, -0.2, 0.3), x(0.5, 0.1, -0.4);
  Eigen::Matrix3d L0;
  L0 << 2.0, 0.3, 0.1, 0.3, 1.5, -0.2, 0.1, -0.2, 1.0;
  const double kappa0 = 0.7, nu0 = 5.5;
  const double v = nu0 - 3 + 1;
  const double expected = log_student_t(x, v, mu0, L0 * (kappa0 + 1) / (kappa0 * v));
  EXPECT_NEAR(niw_log_marginal(1, x, x * x.transpose(), mu0, kappa0, nu0, L0), expected, 1e-10);
  EXPECT_DOUBLE_EQ(niw_log_marginal(0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(), mu0, kappa0, nu0, L0), 0.0);
}

TEST(NiwMarginal, ChainRuleOverTwoPoints) {
  // p(x1, x2) = p(x1) p(x2 | x1), the second factor the predictive under the posterior after x1.
  Eigen::Vector2d mu0(0.0, 0.0), x1(0.4, -0.3), x2(-0.2, 0.6);
  Eigen::Matrix2d L0 = Eigen::Matrix2d::Identity() * 0.8;
  const double k0 = 1.0, v0 = 4.0;
  const double k1 = k0 + 1, v1 = v0 + 1;
  const Eigen::Vector2d m1 = (k0 * mu0 + x1) / k1;
  const Eigen::Matrix2d L1 = L0 + (k0 / k1) * (x1 - mu0) * (x1 - mu0).transpose();
  const double dof = v1 - 2 + 1;
  const double pred = log_student_t(x2, dof, m1, L1 * (k1 + 1) / (k1 * dof));
  const double one = niw_log_marginal(1, x1, x1 * x1.transpose(), mu0, k0, v0, L0);
  const double two = niw_log_marginal(2, x1 + x2, x1 * x1.transpose() + x2 * x2.transpose(), mu0, k0, v0, L0);
  EXPECT_NEAR(two, one + pred, 1e-10);
}

TEST(PcGmm, SeparatesFarSegmentsAndOppositeDirections) {
  std::mt19937_64 rng(3);
  // Two far apart segments, then two overlapping segments moving in opposite directions.
  LpvPoints X(400, 2), V(400, 2);
  segment(X, V, 0, 100, {0, 0}, {1, 0}, rng);
  segment(X, V, 100, 100, {5, 5}, {6, 5}, rng);
  segment(X, V, 200, 100, {0, 3}, {1, 3}, rng);
  segment(X, V, 300, 100, {1, 3.02}, {0, 3.02}, rng);
  PcGmmSettings s;
  s.seed = 7;
  const PcGmmResult r = fit_pc_gmm(X, V, s);
  ASSERT_GE(r.K, 4);
  for (int seg = 0; seg < 4; ++seg)
    for (int other = seg + 1; other < 4; ++other)
      for (int i = 0; i < 100; i += 7)
        for (int j = 0; j < 100; j += 7)
          EXPECT_NE(r.labels(seg * 100 + i), r.labels(other * 100 + j)) << "segments " << seg << " and " << other;
  EXPECT_NEAR(r.priors.sum(), 1.0, 1e-12);
  ASSERT_EQ(static_cast<int>(r.sigma.size()), r.K);
  for (const auto& S : r.sigma) EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S).eigenvalues().minCoeff(), 0.0);
  EXPECT_EQ(r.labels(0), 0);  // numbered by first point
}

TEST(PcGmm, SameSeedSameLabelsAndSubsampledRowsAreLabelled) {
  std::mt19937_64 rng(5);
  LpvPoints X(3000, 2), V(3000, 2);
  segment(X, V, 0, 1500, {0, 0}, {3, 1}, rng);
  segment(X, V, 1500, 1500, {3, 1}, {3, 4}, rng);
  PcGmmSettings s;
  s.seed = 11;
  s.max_points = 500;  // the sampler sees every 6th row
  const PcGmmResult a = fit_pc_gmm(X, V, s), b = fit_pc_gmm(X, V, s);
  EXPECT_TRUE((a.labels.array() == b.labels.array()).all());
  EXPECT_EQ(a.K, b.K);
  EXPECT_EQ(a.labels.size(), 3000);
  EXPECT_GE(a.labels.minCoeff(), 0);
  EXPECT_LT(a.labels.maxCoeff(), a.K);
  // Rows the sampler skipped carry the label of the nearest sampled row (rows 0, 6, 12, ...).
  for (int i = 1; i < 3000; i += 7) {
    int nearest = 0;
    for (int j = 0; j < 3000; j += 6)
      if ((X.row(j) - X.row(i)).squaredNorm() < (X.row(nearest) - X.row(i)).squaredNorm()) nearest = j;
    EXPECT_EQ(a.labels(i), a.labels(nearest)) << "row " << i;
  }
}

TEST(PcGmm, BadInputIsNamed) {
  LpvPoints X = LpvPoints::Random(10, 2), V = LpvPoints::Random(10, 2), W = LpvPoints::Random(9, 2);
  EXPECT_THROW(fit_pc_gmm(X, W), std::invalid_argument);
  LpvPoints one = LpvPoints::Random(1, 2);
  EXPECT_THROW(fit_pc_gmm(one, one), std::invalid_argument);
  X(3, 1) = std::nan("");
  expect_error([&] { fit_pc_gmm(X, V); }, {"positions"});
  X(3, 1) = 0.0;
  PcGmmSettings s;
  s.alpha = -1;
  expect_error([&] { fit_pc_gmm(X, V, s); }, {"alpha"});
}
