// solve_qp checks its input and reports no number that is not a solution (issue 11): symmetry,
// bounds, finiteness, more equality rows than variables, convexity on the null space of A,
// overflow; the public checks allocate nothing (this binary counts allocations).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "dshumanoid/ik/qp_solver.hpp"
#include "support/allocation_counter.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Qp {
  Eigen::MatrixXd H, A;
  Eigen::VectorXd g, b, lower, upper;
  explicit Qp(int n, int m = 0)
      : H(Eigen::MatrixXd::Identity(n, n)), A(m, n), g(Eigen::VectorXd::Zero(n)), b(m),
        lower(Eigen::VectorXd::Constant(n, -kInf)), upper(Eigen::VectorXd::Constant(n, kInf)) {}
  QpStatus solve(QpWorkspace& w, Eigen::VectorXd& x) const { return solve_qp(H, g, A, b, lower, upper, w, x); }
};

void expect_no_solution(const QpWorkspace& w, const Eigen::VectorXd& x, double objective) {
  EXPECT_TRUE(x.array().isNaN().all()) << x.transpose();
  EXPECT_TRUE(w.active.empty());
  if (std::isnan(objective)) EXPECT_TRUE(std::isnan(w.objective)) << w.objective;
  else EXPECT_EQ(w.objective, objective);
}

}  // namespace

TEST(QpInput, NonSymmetricHessianIsRefusedNamingTheWorstEntry) {
  Qp qp(2);
  qp.H << 2.0, 1.0, 0.0, 2.0;
  qp.g << 1.0, -1.0;
  QpWorkspace w(2, 1);
  Eigen::VectorXd x(2);
  expect_error([&] { qp.solve(w, x); }, {"solve_qp: H must be symmetric, but H[0, 1] = 1 and H[1, 0] = 0",
                                         "(relative difference 0.5 > tolerance 1e-10)"});
  // its symmetric part is solved exactly: [-2/3, 2/3] (the old one-triangle answer was [-0.5, 0.5])
  qp.H << 2.0, 0.5, 0.5, 2.0;
  ASSERT_EQ(qp.solve(w, x), QpStatus::Optimal);
  EXPECT_NEAR(x[0], -2.0 / 3.0, 1e-15);
  EXPECT_NEAR(x[1], 2.0 / 3.0, 1e-15);
  // round-off asymmetry passes
  qp.H(1, 0) *= 1.0 + 1e-13;
  EXPECT_EQ(qp.solve(w, x), QpStatus::Optimal);
}

TEST(QpInput, BoundsNoPointMeetsAreRefusedNamingIndexAndValues) {
  QpWorkspace w(2, 1);
  Eigen::VectorXd x(2);
  const struct {
    double lower, upper;
    const char* shown;
  } cases[] = {{kInf, kInf, "lower = inf, upper = inf"},     {-kInf, -kInf, "lower = -inf, upper = -inf"},
               {kInf, 0.0, "lower = inf, upper = 0"},        {0.0, -kInf, "lower = 0, upper = -inf"},
               {kNaN, 1.0, "lower = nan, upper = 1"},        {2.5, 1.0, "lower = 2.5, upper = 1"}};
  for (const auto& c : cases) {
    Qp qp(2);
    qp.lower[1] = c.lower;
    qp.upper[1] = c.upper;
    expect_error([&] { qp.solve(w, x); }, {"solve_qp: bounds of variable 1 are invalid: ", c.shown,
                                           "(need lower <= upper, lower < +inf, upper > -inf)"});
  }
}

TEST(QpInput, NonFiniteInputIsRefusedNamingTheEntry) {
  QpWorkspace w(2, 1);
  Eigen::VectorXd x(2);
  Qp qp(2, 1);
  qp.A << 1.0, 0.0;
  qp.b << 0.0;
  qp.H(1, 1) = kInf;
  expect_error([&] { qp.solve(w, x); }, {"solve_qp: H must be finite, got H[1, 1] = inf"});
  qp.H(1, 1) = 1.0;
  qp.g[1] = kNaN;
  expect_error([&] { qp.solve(w, x); }, {"solve_qp: g must be finite, got g[1] = nan"});
  qp.g[1] = 0.0;
  qp.A(0, 1) = kNaN;
  expect_error([&] { qp.solve(w, x); }, {"solve_qp: A must be finite, got A[0, 1] = nan"});
  qp.A(0, 1) = 0.0;
  qp.b[0] = -kInf;
  expect_error([&] { qp.solve(w, x); }, {"solve_qp: b must be finite, got b[0] = -inf"});
  // the IK's entry skips only the symmetry check
  expect_error([&] { solve_qp_symmetric(qp.H, qp.g, qp.A, qp.b, qp.lower, qp.upper, w, x); },
               {"solve_qp: b must be finite, got b[0] = -inf"});
}

TEST(QpResult, MoreEqualityRowsThanVariables) {
  Qp qp(2, 3);
  qp.A << 1.0, 0.0, 0.0, 1.0, 1.0, 1.0;
  qp.b << 1.0, 2.0, 3.0;  // consistent: the third row is the sum of the others
  QpWorkspace w(2, 3);
  Eigen::VectorXd x(2);
  ASSERT_EQ(qp.solve(w, x), QpStatus::Optimal);
  EXPECT_NEAR(x[0], 1.0, 1e-12);
  EXPECT_NEAR(x[1], 2.0, 1e-12);
  EXPECT_NEAR(w.objective, 2.5, 1e-12);
  qp.b[2] = 4.0;  // inconsistent
  EXPECT_EQ(qp.solve(w, x), QpStatus::Infeasible);
  expect_no_solution(w, x, kInf);
}

TEST(QpResult, DependentEqualityRowsAtAnyScale) {
  // The same consistent, dependent system with H scaled by 1e-12 .. 1e12: the dependence test is
  // relative, so the third row is always skipped and the answer is the same.
  for (double scale : {1e-12, 1.0, 1e12}) {
    Qp qp(3, 3);
    qp.H *= scale;
    qp.A << 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0;
    qp.b << 1.0, 1.0, 2.0;
    QpWorkspace w(3, 3);
    Eigen::VectorXd x(3);
    ASSERT_EQ(qp.solve(w, x), QpStatus::Optimal) << "scale " << scale;
    // min |x|^2 on x0 + x1 = 1, x1 + x2 = 1: x = (1/3, 2/3, 1/3)
    EXPECT_NEAR(x[0], 1.0 / 3.0, 1e-9) << "scale " << scale;
    EXPECT_NEAR(x[1], 2.0 / 3.0, 1e-9) << "scale " << scale;
    EXPECT_NEAR(x[2], 1.0 / 3.0, 1e-9) << "scale " << scale;
  }
}

TEST(QpResult, NotConvexLeavesNoSolution) {
  QpWorkspace w(3, 1);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3);
  Qp qp(3);
  qp.H = -Eigen::MatrixXd::Identity(3, 3);
  qp.g.setOnes();
  EXPECT_EQ(qp.solve(w, x), QpStatus::NotConvex);
  expect_no_solution(w, x, kNaN);
  const Eigen::Vector3d v(1.0, 2.0, 3.0);
  qp.H = v * v.transpose();  // singular: rank 1
  EXPECT_EQ(qp.solve(w, x), QpStatus::NotConvex);
  expect_no_solution(w, x, kNaN);
}

TEST(QpResult, PositiveDefiniteOnTheNullSpaceOfAIsEnough) {
  // H = diag(1, h) with x1 = 2 fixed by A: the minimiser is (-g0, 2) for h = -1 and h = 0.
  for (double h : {-1.0, 0.0}) {
    Qp qp(2, 1);
    qp.H(1, 1) = h;
    qp.g << 1.0, 0.0;
    qp.A << 0.0, 1.0;
    qp.b << 2.0;
    QpWorkspace w(2, 1);
    Eigen::VectorXd x(2);
    ASSERT_EQ(qp.solve(w, x), QpStatus::Optimal) << "h = " << h;
    EXPECT_NEAR(x[0], -1.0, 1e-9);
    EXPECT_NEAR(x[1], 2.0, 1e-9);
    EXPECT_NEAR(w.objective, 0.5 * (1.0 + 4.0 * h) - 1.0, 1e-9);
    ASSERT_EQ(w.active.size(), 1u);
    EXPECT_NEAR(w.multipliers[0], 2.0 * h, 1e-9);  // H x + g = u a: (0, 2h) = u (0, 1)
  }
  // indefinite on that null space: no solution
  Qp qp(2, 1);
  qp.H(0, 0) = -1.0;
  qp.A << 0.0, 1.0;
  qp.b << 2.0;
  QpWorkspace w(2, 1);
  Eigen::VectorXd x(2);
  EXPECT_EQ(qp.solve(w, x), QpStatus::NotConvex);
  expect_no_solution(w, x, kNaN);
}

TEST(QpResult, InfeasibleReportsAnInfiniteObjective) {
  Qp qp(2, 1);
  qp.A << 1.0, 1.0;
  qp.b << 5.0;
  qp.lower.setConstant(-1.0);
  qp.upper.setConstant(1.0);
  QpWorkspace w(2, 1);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  EXPECT_EQ(qp.solve(w, x), QpStatus::Infeasible);
  expect_no_solution(w, x, kInf);
}

TEST(QpResult, OverflowIsANumericalErrorNotOptimal) {
  Qp qp(1);
  qp.H(0, 0) = 1e-300;
  qp.g[0] = 1e300;  // minimiser -1e600
  QpWorkspace w(1, 1);
  Eigen::VectorXd x(1);
  EXPECT_EQ(qp.solve(w, x), QpStatus::NumericalError);
  expect_no_solution(w, x, kNaN);
  EXPECT_STREQ(to_string(QpStatus::NumericalError), "numerical_error");
  qp.lower[0] = -5.0;  // a bound keeps it finite
  ASSERT_EQ(qp.solve(w, x), QpStatus::Optimal);
  EXPECT_EQ(x[0], -5.0);
}

TEST(QpNoAllocation, CheckedSolvesAllocateNothing) {
  std::mt19937 gen(4);
  std::normal_distribution<double> n;
  const int nv = 30, m = 6;
  const Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(nv, nv, [&] { return n(gen); });
  const Eigen::MatrixXd H = M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(nv, nv);
  const Eigen::VectorXd g = Eigen::VectorXd::NullaryExpr(nv, [&] { return n(gen); });
  const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(m, nv, [&] { return n(gen); });
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(m, [&] { return 0.3 * n(gen); });
  const Eigen::VectorXd lower = Eigen::VectorXd::Constant(nv, -0.3), upper = Eigen::VectorXd::Constant(nv, 0.3);
  // positive definite only on the null space of A: H - c a a' for the first row a, with the same
  // minimiser as H on A x = b ((a'x)^2 = b_0^2 there), solved as H_flat + rho A'A
  const double c = 5.0 * H.diagonal().maxCoeff() / A.row(0).squaredNorm();
  const Eigen::MatrixXd H_flat = H - c * A.row(0).transpose() * A.row(0);
  const Eigen::VectorXd tiny_lower = 1e-9 * lower, tiny_upper = 1e-9 * upper;  // no x meets A x = b
  QpWorkspace w(nv, m);
  Eigen::VectorXd x(nv), x_flat(nv), x_tiny(nv);
  ASSERT_EQ(solve_qp(H, g, A, b, lower, upper, w, x), QpStatus::Optimal);
  const std::vector<int> warm = w.active;
  const Eigen::VectorXd x_ref = x;
  ASSERT_EQ(solve_qp(H_flat, g, A, b, lower, upper, w, x_flat), QpStatus::Optimal);
  long allocations = 0;
  QpStatus cold, warm_status, infeasible, flat;
  {
    dsh_test::AllocationWindow window;
    cold = solve_qp(H, g, A, b, lower, upper, w, x);
    warm_status = solve_qp(H, g, A, b, lower, upper, w, x, &warm);
    infeasible = solve_qp(H, g, A, b, tiny_lower, tiny_upper, w, x_tiny);
    flat = solve_qp(H_flat, g, A, b, lower, upper, w, x_flat);
    window.stop();
    allocations = window.total();
  }
  EXPECT_EQ(cold, QpStatus::Optimal);
  EXPECT_EQ(warm_status, QpStatus::Optimal);
  EXPECT_EQ(infeasible, QpStatus::Infeasible);
  ASSERT_EQ(flat, QpStatus::Optimal);
  EXPECT_LT((x_flat - x_ref).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(allocations, 0) << "allocations in checked solve_qp calls";
}
