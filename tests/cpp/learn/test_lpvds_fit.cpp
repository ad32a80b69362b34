// Stability-constrained A-step: the constraint holds to float64 rounding for any P, the optimum
// is between the least-squares bound and the start, exact data are recovered, symmetric
// components are symmetric; the Lyapunov estimate removes violations a known P removes.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "dshumanoid/learn/lpvds_fit.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

struct Problem {
  LpvPoints X, V, G;
  Eigen::VectorXd attractor;
};

Problem random_problem(int N, int M, int K, unsigned seed, const std::vector<Eigen::MatrixXd>* A_true = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.05, 1.0);
  Problem p;
  p.X.resize(N, M);
  p.V.resize(N, M);
  p.G.resize(N, K);
  p.attractor = Eigen::VectorXd::Constant(M, 0.3);
  for (int i = 0; i < N; ++i) {
    for (int d = 0; d < M; ++d) p.X(i, d) = 2.0 * n(rng);
    for (int k = 0; k < K; ++k) p.G(i, k) = u(rng);
    p.G.row(i) /= p.G.row(i).sum();
    Eigen::VectorXd v = Eigen::VectorXd::Zero(M);
    const Eigen::VectorXd e = p.X.row(i).transpose() - p.attractor;
    if (A_true) {
      for (int k = 0; k < K; ++k) v += p.G(i, k) * ((*A_true)[k] * e);
    } else {
      Eigen::MatrixXd R(M, M);  // an unstable-looking field: rotation plus expansion plus noise
      R.setZero();
      R(0, 1) = 2.0;
      R(1, 0) = -2.0;
      R.diagonal().array() = 0.5;
      v = R * e;
      for (int d = 0; d < M; ++d) v(d) += 0.3 * n(rng);
    }
    p.V.row(i) = v.transpose();
  }
  return p;
}

Eigen::MatrixXd ill_conditioned_P(int M) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(M, M);
  P(0, 0) = 1.0;
  P(M - 1, M - 1) = 0.012;
  P(0, M - 1) = P(M - 1, 0) = -0.05;
  return P;
}

}  // namespace

TEST(LpvFit, ConstraintHoldsExactlyForIdentityAndIllConditionedP) {
  for (int M : {2, 3}) {
    const Problem p = random_problem(400, M, 4, 10 + M);
    for (const Eigen::MatrixXd& P : {Eigen::MatrixXd(), ill_conditioned_P(M)}) {
      const LpvFitResult r = fit_lpv_dynamics(p.X, p.V, p.G, p.attractor, P);
      const Eigen::MatrixXd PP = P.size() ? P : Eigen::MatrixXd::Identity(M, M);
      ASSERT_EQ(static_cast<int>(r.A.size()), 4);
      for (int k = 0; k < 4; ++k) {
        const Eigen::MatrixXd Q = r.A[k].transpose() * PP + PP * r.A[k];
        const double top = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (Q + Q.transpose())).eigenvalues().maxCoeff();
        EXPECT_LE(top, -1e-3 * (1 - 1e-9)) << "M " << M << " component " << k;
        EXPECT_NEAR(r.margins(k), top, 1e-12);
      }
      // This field expands, so the constraint is active: J sits between the bounds.
      EXPECT_GT(r.objective, r.least_squares_objective);
      EXPECT_LE(r.objective, r.initial_objective);
      EXPECT_NEAR(lpv_velocity_objective(p.X, p.V, p.G, p.attractor, r.A), r.objective, 1e-9 * r.objective);
    }
  }
}

TEST(LpvFit, RecoversStableDynamicsFromExactData) {
  std::vector<Eigen::MatrixXd> A_true(3, Eigen::MatrixXd(2, 2));
  A_true[0] << -1.0, 2.0, -2.0, -1.0;
  A_true[1] << -0.5, 0.0, 0.0, -3.0;
  A_true[2] << -2.0, -1.0, 1.5, -0.7;
  const Problem p = random_problem(300, 2, 3, 4, &A_true);
  LpvFitSettings s;
  s.relative_tolerance = 1e-14;
  const LpvFitResult r = fit_lpv_dynamics(p.X, p.V, p.G, p.attractor, Eigen::MatrixXd(), s);
  for (int k = 0; k < 3; ++k) EXPECT_LT((r.A[k] - A_true[k]).cwiseAbs().maxCoeff(), 1e-4) << "component " << k;
  EXPECT_LT(r.objective, 1e-8);
}

TEST(LpvFit, SymmetricComponentIsSymmetric) {
  const Problem p = random_problem(300, 2, 3, 9);
  LpvFitSettings s;
  s.symmetric_components = {1};
  const LpvFitResult r = fit_lpv_dynamics(p.X, p.V, p.G, p.attractor, Eigen::MatrixXd(), s);
  EXPECT_LT((r.A[1] - r.A[1].transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT((r.A[0] - r.A[0].transpose()).cwiseAbs().maxCoeff(), 1e-3);
  s.symmetric_components = {3};
  EXPECT_THROW(fit_lpv_dynamics(p.X, p.V, p.G, p.attractor, Eigen::MatrixXd(), s), std::invalid_argument);
}

TEST(LpvFit, BadInputIsNamed) {
  const Problem p = random_problem(50, 2, 2, 1);
  Eigen::MatrixXd notspd = Eigen::MatrixXd::Identity(2, 2);
  notspd(1, 1) = -1;
  EXPECT_THROW(fit_lpv_dynamics(p.X, p.V, p.G, p.attractor, notspd), std::invalid_argument);
  EXPECT_THROW(fit_lpv_dynamics(p.X, p.V, p.G, Eigen::VectorXd::Zero(3), Eigen::MatrixXd()), std::invalid_argument);
  LpvPoints G = p.G;
  G(4, 1) = std::nan("");
  expect_error([&] { fit_lpv_dynamics(p.X, p.V, G, p.attractor, Eigen::MatrixXd()); }, {"gamma"});
  LpvFitSettings s;
  s.eps = 0;
  EXPECT_THROW(fit_lpv_dynamics(p.X, p.V, p.G, p.attractor, Eigen::MatrixXd(), s), std::invalid_argument);
}

TEST(LyapunovEstimate, FindsAPForAFlowThatIdentityDoesNotCertify) {
  // xdot = A x with A stable but A + A' indefinite: V = |x|^2 grows along part of the flow, while
  // P solving A'P + PA = -I certifies it.
  Eigen::Matrix2d A;
  A << -1.0, 3.0, 0.0, -1.0;
  LpvPoints X(400, 2), V(400, 2);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 400; ++i) {
    X.row(i) = Eigen::RowVector2d(n(rng), n(rng));
    V.row(i) = (A * X.row(i).transpose()).transpose();
  }
  const LyapunovFitResult r = estimate_lyapunov_matrix(X, V, Eigen::Vector2d::Zero());
  int identity_violations = 0;  // points where |x|^2 grows along the flow
  for (int i = 0; i < 400; ++i) identity_violations += X.row(i).dot(V.row(i)) > 0;
  ASSERT_GT(identity_violations, 40);
  // The objective is quadratic in psi, so points right at psi = 0+ may remain: a few, not 10 %.
  EXPECT_LT(r.violating_fraction, 0.1 * identity_violations / 400.0);
  EXPECT_LT(r.objective, 0.01 * r.objective_identity);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(r.P);
  EXPECT_NEAR(es.eigenvalues().maxCoeff(), 1.0, 1e-12);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}
