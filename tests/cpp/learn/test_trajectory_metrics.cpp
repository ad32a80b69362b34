// Trajectory metrics (learn/trajectory_metrics.hpp): the DTW distance against two independent
// references (every warping path enumerated on tiny cases, the full D matrix on larger ones),
// its identities (0 for identical or re-timed sequences, symmetry, the window), bad input, and the
// LPV-DS rollout evaluation on a linear DS whose Euler steps are known in closed form.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dshumanoid/ds/lpv_ds.hpp"
#include "dshumanoid/learn/trajectory_metrics.hpp"
#include "support/expect_error.hpp"

namespace {

using dshumanoid::dtw_distance;
using dshumanoid::kDtwNoWindow;
using dshumanoid::LpvDS;
using dshumanoid::LpvDsParameters;
using dshumanoid::LpvPoints;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kInf = std::numeric_limits<double>::infinity();


LpvPoints random_points(std::mt19937& gen, int n, int m) {
  std::normal_distribution<double> normal(0.0, 1.0);
  LpvPoints X(n, m);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) X(i, k) = normal(gen);
  return X;
}

// The effective band of the header: max(window, |n_s - n_t|), or none.
bool in_band(int i, int j, int ns, int nt, int window) {
  if (window == kDtwNoWindow) return true;
  return std::abs(i - j) <= std::max(window, std::abs(ns - nt));
}

// Reference 1: the minimum over every warping path from (0, 0) to (n_s - 1, n_t - 1) with steps
// (1, 0), (0, 1), (1, 1) that stays in the band, by exhaustive depth-first enumeration.
void enumerate_paths(const LpvPoints& s, const LpvPoints& t, int window, int i, int j, double cost, double& best) {
  const int ns = static_cast<int>(s.rows()), nt = static_cast<int>(t.rows());
  if (i >= ns || j >= nt || !in_band(i, j, ns, nt, window)) return;
  cost += (s.row(i) - t.row(j)).norm();
  if (i == ns - 1 && j == nt - 1) {
    best = std::min(best, cost);
    return;
  }
  enumerate_paths(s, t, window, i + 1, j, cost, best);
  enumerate_paths(s, t, window, i, j + 1, cost, best);
  enumerate_paths(s, t, window, i + 1, j + 1, cost, best);
}

double dtw_by_paths(const LpvPoints& s, const LpvPoints& t, int window) {
  double best = kInf;
  enumerate_paths(s, t, window, 0, 0, 0.0, best);
  return best;
}

// Reference 2: the textbook recursion on the full (n_s + 1) x (n_t + 1) matrix.
double dtw_full_matrix(const LpvPoints& s, const LpvPoints& t, int window) {
  const int ns = static_cast<int>(s.rows()), nt = static_cast<int>(t.rows());
  MatrixXd D = MatrixXd::Constant(ns + 1, nt + 1, kInf);
  D(0, 0) = 0.0;
  for (int i = 1; i <= ns; ++i)
    for (int j = 1; j <= nt; ++j)
      if (in_band(i - 1, j - 1, ns, nt, window))
        D(i, j) = (s.row(i - 1) - t.row(j - 1)).norm() + std::min({D(i - 1, j), D(i, j - 1), D(i - 1, j - 1)});
  return D(ns, nt);
}

LpvDS linear_ds(const VectorXd& attractor, double rate) {
  const int M = static_cast<int>(attractor.size());
  LpvDsParameters p;
  p.name = "linear";
  p.priors = VectorXd::Ones(1);
  p.mu = attractor;
  p.sigma = {MatrixXd::Identity(M, M)};
  p.A = {-rate * MatrixXd::Identity(M, M)};
  p.attractor = attractor;
  return LpvDS(p);
}

// ---------------------------------------------------------------- DTW against the references

TEST(DtwDistance, MatchesEveryWarpingPathOnTinyRandomCases) {
  std::mt19937 gen(7);
  std::uniform_int_distribution<int> len(1, 6), dim(1, 3), win(-1, 3);
  for (int trial = 0; trial < 300; ++trial) {
    const int m = dim(gen);
    const LpvPoints s = random_points(gen, len(gen), m), t = random_points(gen, len(gen), m);
    const int w = win(gen);
    const double expected = dtw_by_paths(s, t, w);
    ASSERT_TRUE(std::isfinite(expected));
    EXPECT_NEAR(dtw_distance(s, t, w), expected, 1e-12 * (1.0 + expected))
        << "trial " << trial << " n_s " << s.rows() << " n_t " << t.rows() << " M " << m << " window " << w;
  }
}

TEST(DtwDistance, MatchesTheFullMatrixOnLargerRandomCases) {
  std::mt19937 gen(11);
  std::uniform_int_distribution<int> len(1, 80), dim(1, 4), win(-1, 15);
  for (int trial = 0; trial < 200; ++trial) {
    const int m = dim(gen);
    const LpvPoints s = random_points(gen, len(gen), m), t = random_points(gen, len(gen), m);
    const int w = win(gen);
    const double expected = dtw_full_matrix(s, t, w);
    EXPECT_NEAR(dtw_distance(s, t, w), expected, 1e-12 * (1.0 + expected))
        << "trial " << trial << " n_s " << s.rows() << " n_t " << t.rows() << " M " << m << " window " << w;
  }
}

TEST(DtwDistance, HandComputedOneDimensionalCase) {
  // s = 0 1 2, t = 0 2: the best path (0,0) (1,0|1) (2,1) costs 0 + 1 + 0.
  LpvPoints s(3, 1), t(2, 1);
  s << 0.0, 1.0, 2.0;
  t << 0.0, 2.0;
  EXPECT_DOUBLE_EQ(dtw_distance(s, t), 1.0);
  // One point against many: every point of t is matched to it.
  LpvPoints one(1, 1);
  one << 1.0;
  EXPECT_DOUBLE_EQ(dtw_distance(one, s), 1.0 + 0.0 + 1.0);
}

// ---------------------------------------------------------------- identities

TEST(DtwDistance, IsZeroForIdenticalAndForReTimedSequences) {
  std::mt19937 gen(3);
  const LpvPoints s = random_points(gen, 50, 2);
  EXPECT_EQ(dtw_distance(s, s), 0.0);
  EXPECT_EQ(dtw_distance(s, s, 0), 0.0);
  // Each point repeated 1-3 times: a re-timing of s that DTW undoes (with a wide enough window).
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < s.rows(); ++i)
    for (Eigen::Index r = 0; r <= i % 3; ++r) rows.push_back(i);
  LpvPoints slow(static_cast<Eigen::Index>(rows.size()), 2);
  for (size_t k = 0; k < rows.size(); ++k) slow.row(static_cast<Eigen::Index>(k)) = s.row(rows[k]);
  EXPECT_EQ(dtw_distance(s, slow), 0.0);
  EXPECT_EQ(dtw_distance(slow, s, 20), 0.0);
  // A different sequence is at a positive distance.
  LpvPoints moved = s;
  moved(10, 0) += 0.5;
  EXPECT_GT(dtw_distance(s, moved), 0.0);
}

TEST(DtwDistance, IsSymmetric) {
  std::mt19937 gen(5);
  for (int trial = 0; trial < 50; ++trial) {
    const LpvPoints s = random_points(gen, 5 + trial, 3), t = random_points(gen, 40 - trial / 2, 3);
    for (int w : {kDtwNoWindow, 0, 3, 20}) EXPECT_DOUBLE_EQ(dtw_distance(s, t, w), dtw_distance(t, s, w));
  }
}

TEST(DtwDistance, WindowZeroIsThePointwiseSumAndWiderWindowsNeverCostMore) {
  std::mt19937 gen(9);
  const LpvPoints s = random_points(gen, 60, 2), t = random_points(gen, 60, 2);
  double pointwise = 0.0;
  for (Eigen::Index i = 0; i < s.rows(); ++i) pointwise += (s.row(i) - t.row(i)).norm();
  EXPECT_NEAR(dtw_distance(s, t, 0), pointwise, 1e-12 * pointwise);
  double previous = kInf;
  for (int w = 0; w <= 60; ++w) {
    const double d = dtw_distance(s, t, w);
    EXPECT_LE(d, previous + 1e-12) << "window " << w;
    previous = d;
  }
  EXPECT_LT(dtw_distance(s, t, 10), dtw_distance(s, t, 0));  // random points: warping helps
  EXPECT_DOUBLE_EQ(dtw_distance(s, t, 59), dtw_distance(s, t, kDtwNoWindow));
  EXPECT_DOUBLE_EQ(dtw_distance(s, t, 1000), dtw_distance(s, t, kDtwNoWindow));
}

TEST(DtwDistance, WindowIsWidenedToTheLengthDifference) {
  std::mt19937 gen(13);
  const LpvPoints s = random_points(gen, 30, 2), t = random_points(gen, 45, 2);
  const double d15 = dtw_distance(s, t, 15);
  EXPECT_TRUE(std::isfinite(d15));
  EXPECT_DOUBLE_EQ(dtw_distance(s, t, 0), d15);
  EXPECT_DOUBLE_EQ(dtw_distance(s, t, 7), d15);
  EXPECT_LE(dtw_distance(s, t, 16), d15);
}

TEST(DtwDistance, AcceptsStridedViews) {
  std::mt19937 gen(17);
  const LpvPoints big = random_points(gen, 40, 4);
  const LpvPoints s = big.leftCols(2), t = big.rightCols(2);
  EXPECT_DOUBLE_EQ(dtw_distance(big.leftCols(2), big.rightCols(2), 5), dtw_distance(s, t, 5));
}

// ---------------------------------------------------------------- bad input

TEST(DtwDistance, RejectsBadInputWithClearMessages) {
  std::mt19937 gen(19);
  const LpvPoints s = random_points(gen, 10, 2), t3 = random_points(gen, 10, 3), empty(0, 2);
  expect_error([&] { dtw_distance(empty, s); }, {"dtw_distance", "empty", "s has 0"});
  expect_error([&] { dtw_distance(s, empty); }, {"empty", "t has 0"});
  expect_error([&] { dtw_distance(s, t3); }, {"s has 2 coordinates", "t has 3"});
  expect_error([&] { dtw_distance(LpvPoints(3, 0), LpvPoints(3, 0)); }, {"0 coordinates"});
  expect_error([&] { dtw_distance(s, s, -2); }, {"window is -2"});
  LpvPoints bad = s;
  bad(4, 1) = std::nan("");
  expect_error([&] { dtw_distance(s, bad); }, {"t row 4", "not finite"});
  bad(4, 1) = kInf;
  expect_error([&] { dtw_distance(bad, s); }, {"s row 4", "not finite"});
}

// ---------------------------------------------------------------- rollouts

TEST(EvaluateRollouts, LinearDsFollowsTheClosedFormEulerSteps) {
  const VectorXd att = (VectorXd(2) << 1.0, -2.0).finished();
  const double rate = 2.0;
  const LpvDS ds = linear_ds(att, rate);
  dshumanoid::RolloutSettings settings;  // dt 0.01, 3000 steps, tolerance 1e-3, start row 19
  settings.compare_from_start = true;
  // A demo that the DS reproduces exactly from its row 19 on: its own Euler trajectory.
  const VectorXd x0 = (VectorXd(2) << 5.0, 3.0).finished();
  const LpvPoints demo = ds.integrate(x0, settings.dt, settings.max_steps, settings.tolerance);
  // Closed form: e_n = (1 - rate dt)^n e_0, stopping at the first n with |e_n| < tolerance.
  const double e0 = (x0 - att).norm(), q = 1.0 - rate * settings.dt;
  const int n_stop = static_cast<int>(std::ceil(std::log(settings.tolerance / e0) / std::log(q)));
  ASSERT_EQ(demo.rows(), n_stop + 1);
  for (int n : {0, 19, 100, n_stop})
    EXPECT_NEAR((demo.row(n).transpose() - att).norm(), std::pow(q, n) * e0, 1e-12 * e0) << "step " << n;

  LpvPoints shifted = demo;
  shifted.col(0).array() += 0.25;  // the same motion 0.25 to the side, rolled out from its row 19
  const auto r = dshumanoid::evaluate_rollouts(ds, {demo, shifted}, settings);
  ASSERT_EQ(r.rollouts.size(), 2u);
  EXPECT_EQ(r.rollouts[0].rows(), demo.rows() - 19);
  EXPECT_TRUE(r.rollouts[0] == LpvPoints(demo.bottomRows(demo.rows() - 19)));
  EXPECT_EQ(r.dtw(0), 0.0);  // the same arithmetic: the rollout is the demo from row 19 on
  EXPECT_GT(r.dtw(1), 0.0);
  EXPECT_EQ(r.steps(0), n_stop - 19);
  for (int d = 0; d < 2; ++d) {
    EXPECT_EQ(r.converged(d), 1);
    EXPECT_LT(r.final_distance(d), settings.tolerance);
    EXPECT_NEAR(r.final_distance(d), (r.rollouts[d].bottomRows(1).transpose() - att).norm(), 1e-15);
  }
  // Against the whole demo (the default) the first 19 points add cost.
  settings.compare_from_start = dshumanoid::RolloutSettings().compare_from_start;
  ASSERT_FALSE(settings.compare_from_start);
  EXPECT_GT(dshumanoid::evaluate_rollouts(ds, {demo}, settings).dtw(0), 0.0);
  // Too few steps: not converged, final distance = the closed form after max_steps steps.
  settings.max_steps = 50;
  const auto short_run = dshumanoid::evaluate_rollouts(ds, {demo}, settings);
  EXPECT_EQ(short_run.converged(0), 0);
  EXPECT_EQ(short_run.steps(0), 50);
  EXPECT_NEAR(short_run.final_distance(0), std::pow(q, 19 + 50) * e0, 1e-12 * e0);
}

TEST(EvaluateRollouts, LpvRolloutsMatchIntegratePerStart) {
  const VectorXd att = VectorXd::Zero(3);
  const LpvDS ds = linear_ds(att, 1.0);
  LpvPoints starts(2, 3);
  starts << 1.0, 2.0, 3.0, -1.0, 0.5, 0.0;
  const auto paths = dshumanoid::lpv_rollouts(ds, starts, 0.01, 3000, 1e-3);
  ASSERT_EQ(paths.size(), 2u);
  for (int r = 0; r < 2; ++r) EXPECT_TRUE(paths[r] == ds.integrate(starts.row(r).transpose(), 0.01, 3000, 1e-3));
  expect_error([&] { dshumanoid::lpv_rollouts(ds, LpvPoints(2, 2), 0.01, 10, 1e-3); }, {"M = 3", "got 2"});
  expect_error([&] { dshumanoid::lpv_rollouts(ds, starts, -0.01, 10, 1e-3); }, {"start 0", "dt"});
}

TEST(EvaluateRollouts, RejectsBadDemosNamingTheDemo) {
  const LpvDS ds = linear_ds(VectorXd::Zero(2), 1.0);
  std::mt19937 gen(23);
  const LpvPoints good = random_points(gen, 30, 2);
  expect_error([&] { dshumanoid::evaluate_rollouts(ds, {}); }, {"no demonstrations"});
  expect_error([&] { dshumanoid::evaluate_rollouts(ds, {good, random_points(gen, 30, 3)}); },
               {"demo 1", "3 columns", "M = 2"});
  expect_error([&] { dshumanoid::evaluate_rollouts(ds, {good, good, random_points(gen, 19, 2)}); },
               {"demo 2", "19 points", "start_index = 19"});
  LpvPoints bad = good;
  bad(7, 0) = std::nan("");
  expect_error([&] { dshumanoid::evaluate_rollouts(ds, {bad}); }, {"demo 0 row 7", "not finite"});
  dshumanoid::RolloutSettings settings;
  settings.start_index = -1;
  expect_error([&] { dshumanoid::evaluate_rollouts(ds, {good}, settings); }, {"start_index is -1"});
  settings.start_index = 0;
  settings.dt = 0.0;
  expect_error([&] { dshumanoid::evaluate_rollouts(ds, {good}, settings); }, {"demo 0", "dt"});
}

}  // namespace
