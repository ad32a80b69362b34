// LPV-DS (eq. 19-20): posteriors against a direct evaluation, far-field behaviour, convergence and
// the Lyapunov function on random stable models, the lpvDS-lib and ds-opt file formats on files this
// test writes from models with known parameters (LpvFormats), the original example models' own values
// (LpvModels: read from the shared data folder, never copied into the repository; skipped without
// it, failed with CI=true), our YAML round trip, bad input, and no allocation on the single-point path.
//
// This binary links tests/cpp/support/allocation_counter.cpp, which replaces the global operator
// new and (on glibc) malloc/calloc/realloc to count allocations while a flag is on.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dshumanoid/ds/lpv_ds.hpp"
#include "dshumanoid/ds/lpv_ds_io.hpp"
#include "support/allocation_counter.hpp"
#include "support/expect_error.hpp"
#include "support/shared_data.hpp"

namespace {

namespace fs = std::filesystem;
using dshumanoid::LpvDS;
using dshumanoid::LpvDsParameters;
using dshumanoid::LpvDsWorkspace;
using dshumanoid::LpvPoints;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// ---------------------------------------------------------------- helpers

const char* const kModels[] = {"coManip-DS-0", "iCub-Narrow-Passage", "iCub-Object-Conveyor", "nav-target1-left",
                               "nav-target1-right"};

const char* const kModelsFolder = "icub-assistant-models";

// Only called by the LpvModels tests, whose fixture has checked that the folder exists.
fs::path models_dir() { return dsh_test::shared_data_path(kModelsFolder); }

std::string model_path(const std::string& name) { return (models_dir() / name).string(); }

MatrixXd randn(int r, int c, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  MatrixXd m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = n(rng);
  return m;
}

double uniform(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

// A random LPV-DS that is stable for its P by construction: with B_k = -(S_k S_k' + eps I) + W_k
// (W_k skew) and A_k = P^-1 B_k, A_k' P + P A_k = B_k' + B_k = -2 (S_k S_k' + eps I) < 0.
LpvDsParameters random_stable(int M, int K, bool general_P, std::mt19937_64& rng) {
  LpvDsParameters p;
  p.name = "random M=" + std::to_string(M) + " K=" + std::to_string(K) + (general_P ? " general P" : " P=I");
  p.attractor = randn(M, 1, rng);
  if (general_P) {
    const MatrixXd C = randn(M, M, rng);
    p.P = C * C.transpose() / M + 0.5 * MatrixXd::Identity(M, M);
  } else {
    p.P = MatrixXd::Identity(M, M);
  }
  p.priors.resize(K);
  p.mu.resize(M, K);
  for (int k = 0; k < K; ++k) {
    const MatrixXd S = 0.7 * randn(M, M, rng);
    const MatrixXd R0 = randn(M, M, rng);
    const MatrixXd W = 0.5 * (R0 - R0.transpose());  // (not W = W - W': Eigen transpose aliasing)
    const MatrixXd B = -(S * S.transpose() + 0.3 * MatrixXd::Identity(M, M)) + W;
    p.A.push_back(p.P.llt().solve(B));
    const MatrixXd R = randn(M, M, rng);
    p.sigma.push_back(0.3 * R * R.transpose() + 0.05 * MatrixXd::Identity(M, M));
    for (int i = 0; i < M; ++i) p.mu(i, k) = p.attractor[i] + uniform(rng, -2.0, 2.0);
    p.priors[k] = uniform(rng, 0.2, 1.0);
  }
  p.priors /= p.priors.sum();
  return p;
}

// Direct (non-log) posteriors: pi_k N(x; mu_k, Sigma_k) / sum_j pi_j N(x; mu_j, Sigma_j).
VectorXd direct_posteriors(const LpvDsParameters& p, const VectorXd& x) {
  const int M = static_cast<int>(x.size()), K = static_cast<int>(p.priors.size());
  VectorXd w(K);
  for (int k = 0; k < K; ++k) {
    const VectorXd d = x - p.mu.col(k);
    const double quad = d.dot(p.sigma[k].inverse() * d);
    w[k] = p.priors[k] * std::exp(-0.5 * quad) / std::sqrt(std::pow(2.0 * M_PI, M) * p.sigma[k].determinant());
  }
  return w / w.sum();
}

// Eq. 19 as written: sum_k gamma_k (A_k x + b_k), b_k = -A_k x*.
VectorXd direct_velocity(const LpvDsParameters& p, const VectorXd& x) {
  const VectorXd g = direct_posteriors(p, x);
  VectorXd f = VectorXd::Zero(x.size());
  for (int k = 0; k < g.size(); ++k) f += g[k] * (p.A[k] * x - p.A[k] * p.attractor);
  return f;
}

// A temporary directory for the generated model files, removed with its contents.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("dsh_lpv_test_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  ASSERT_TRUE(out) << "cannot write " << path;
  out << text;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void expect_same_parameters(const LpvDS& a, const LpvDS& b, double tol) {
  ASSERT_EQ(a.M(), b.M());
  ASSERT_EQ(a.K(), b.K());
  auto near = [&](const MatrixXd& x, const MatrixXd& y, const std::string& what) {
    ASSERT_EQ(x.rows(), y.rows()) << what;
    ASSERT_EQ(x.cols(), y.cols()) << what;
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      if (tol == 0.0) EXPECT_EQ(x.data()[i], y.data()[i]) << what << " entry " << i;
      else EXPECT_NEAR(x.data()[i], y.data()[i], tol) << what << " entry " << i;
    }
  };
  near(a.priors(), b.priors(), "priors");
  near(a.mu(), b.mu(), "mu");
  near(a.attractor(), b.attractor(), "attractor");
  near(a.P(), b.P(), "P");
  for (int k = 0; k < a.K(); ++k) {
    near(a.sigma()[k], b.sigma()[k], "sigma[" + std::to_string(k) + "]");
    near(a.A()[k], b.A()[k], "A[" + std::to_string(k) + "]");
  }
}

// Saved as our YAML and loaded back with `load`: every parameter and the metadata bit for bit.
void expect_yaml_round_trip(const LpvDS& ds, const std::string& path, LpvDS (*load)(const std::string&, bool)) {
  dshumanoid::save_lpv_ds_yaml(ds, path);
  const LpvDS back = load(path, false);
  expect_same_parameters(ds, back, 0.0);
  EXPECT_EQ(back.name(), ds.name());
  EXPECT_EQ(back.prior_scale(), ds.prior_scale());
  EXPECT_EQ(back.dt(), ds.dt());
  ASSERT_EQ(back.starts().rows(), ds.starts().rows());
  for (Eigen::Index n = 0; n < ds.starts().size(); ++n) EXPECT_EQ(back.starts().data()[n], ds.starts().data()[n]);
  for (int k = 0; k < ds.K(); ++k) EXPECT_EQ(back.stability_margins()[k], ds.stability_margins()[k]);
}

// ---------------------------------------------------------------- generated model files

double round6(double x) { return std::round(x * 1e6) / 1e6; }

// A model stable for P = I whose numbers lie on the 6-decimal grid of the text files (so a text
// folder holds them exactly), with unnormalised priors summing to prior_scale, demo starts and dt.
LpvDsParameters known_model(int M, int K, std::mt19937_64& rng, const std::string& name) {
  LpvDsParameters p = random_stable(M, K, false, rng);
  p.name = name;
  p.mu = p.mu.unaryExpr(&round6);
  p.attractor = p.attractor.unaryExpr(&round6);
  for (int k = 0; k < K; ++k) {
    p.A[k] = p.A[k].unaryExpr(&round6);
    p.sigma[k] = (0.5 * (p.sigma[k] + p.sigma[k].transpose())).unaryExpr(&round6);  // symmetric bit for bit
  }
  VectorXd raw(K);
  for (int k = 0; k < K; ++k) raw[k] = round6(0.37 * p.priors[k]);
  p.prior_scale = raw.sum();
  p.priors = raw / p.prior_scale;
  p.starts = LpvPoints(3, M);
  for (Eigen::Index n = 0; n < p.starts.size(); ++n) p.starts.data()[n] = uniform(rng, -3.0, 3.0);
  p.starts.rowwise() += p.attractor.transpose();
  p.dt = 1.0 / 96.0;
  return p;
}

// The lpvDS-lib text folder printed as the shared files are ("%.6f", one space between the numbers
// of a row): dimensions (K, M), Priors (times prior_scale), Mu (M rows of K), Sigma and A_k (K
// stacked M x M blocks, rows of the block = rows of the matrix), attractor.
void write_text_folder_6_decimals(const LpvDsParameters& p, const fs::path& dir) {
  fs::create_directories(dir);
  auto six = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6f", v);
    return std::string(buf);
  };
  auto write_rows = [&](const std::string& file, const MatrixXd& m) {
    std::string text;
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      for (Eigen::Index j = 0; j < m.cols(); ++j) text += (j ? " " : "") + six(m(i, j));
      text += "\n";
    }
    write_file(dir / file, text);
  };
  const int M = static_cast<int>(p.mu.rows()), K = static_cast<int>(p.mu.cols());
  write_rows("dimensions", (VectorXd(2) << K, M).finished());
  write_rows("Priors", (p.priors * p.prior_scale).transpose());
  write_rows("Mu", p.mu);
  MatrixXd sigma(K * M, M), A(K * M, M);
  for (int k = 0; k < K; ++k) {
    sigma.middleRows(k * M, M) = p.sigma[k];
    A.middleRows(k * M, M) = p.A[k];
  }
  write_rows("Sigma", sigma);
  write_rows("A_k", A);
  write_rows("attractor", p.attractor);
}

// Java's Double.toString, which ds-opt's YAML export prints: the shortest digits that read back to
// the same double, plain for 1e-3 <= |x| < 1e7 with at least one decimal ("5.0"), else "d.dddE-5".
std::string java_double(double x) {
  if (x == 0.0) return std::signbit(x) ? "-0.0" : "0.0";
  char buf[64];
  const auto end = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::scientific).ptr;  // shortest
  std::string s(buf, end);
  const bool negative = s[0] == '-';
  if (negative) s.erase(0, 1);
  const size_t e = s.find('e');
  const int exponent = std::stoi(s.substr(e + 1));
  std::string digits = s.substr(0, e);
  if (digits.size() > 1) digits.erase(1, 1);  // the '.'
  std::string out;
  if (std::abs(x) >= 1e-3 && std::abs(x) < 1e7) {
    if (exponent < 0) {
      out = "0." + std::string(-exponent - 1, '0') + digits;
    } else {
      if (static_cast<int>(digits.size()) <= exponent + 1) digits += std::string(exponent + 2 - digits.size(), '0');
      out = digits.substr(0, exponent + 1) + "." + digits.substr(exponent + 1);
    }
  } else {
    out = digits.substr(0, 1) + "." + (digits.size() > 1 ? digits.substr(1) : "0") + "E" + std::to_string(exponent);
  }
  return (negative ? "-" : "") + out;
}

// ds-opt's YAML export as in the shared .yml files: name, K and M as floats, then flat flow lists
// Priors (times prior_scale), Mu (K means of M), Sigma and A (K blocks, each COLUMN-major), attractor,
// x0_all (the starts as [x1 y1 x2 y2 ...]) and dt; a list breaks after the comma that passes column 80.
void write_ds_opt_yaml(const LpvDsParameters& p, const fs::path& path) {
  const int M = static_cast<int>(p.mu.rows()), K = static_cast<int>(p.mu.cols());
  std::string text = "name: " + p.name + "\nK: " + java_double(K) + "\nM: " + java_double(M) + "\n";
  auto list = [&](const std::string& key, const std::vector<double>& v) {
    std::string line = key + ": [";
    size_t column = line.size();
    for (size_t i = 0; i < v.size(); ++i) {
      const std::string item = java_double(v[i]) + (i + 1 < v.size() ? "," : "]");
      line += item;
      column += item.size();
      if (i + 1 == v.size()) break;
      if (column > 80) {
        line += "\n  ";
        column = 2;
      } else {
        line += " ";
        column += 1;
      }
    }
    text += line + "\n";
  };
  std::vector<double> priors, mu, sigma, A, attractor, x0;
  for (int k = 0; k < K; ++k) {
    priors.push_back(p.priors[k] * p.prior_scale);
    for (int i = 0; i < M; ++i) mu.push_back(p.mu(i, k));
    for (int j = 0; j < M; ++j)
      for (int i = 0; i < M; ++i) {
        sigma.push_back(p.sigma[k](i, j));
        A.push_back(p.A[k](i, j));
      }
  }
  for (int i = 0; i < M; ++i) attractor.push_back(p.attractor[i]);
  for (Eigen::Index n = 0; n < p.starts.rows(); ++n)
    for (int i = 0; i < M; ++i) x0.push_back(p.starts(n, i));
  list("Priors", priors);
  list("Mu", mu);
  list("Sigma", sigma);
  list("A", A);
  list("attractor", attractor);
  if (!x0.empty()) list("x0_all", x0);
  if (p.dt > 0.0) text += "dt: " + java_double(p.dt) + "\n";
  write_file(path, text);
}

// The loaded model holds the known parameters: exactly, except the priors (normalised on load).
void expect_known_parameters(const LpvDsParameters& known, const LpvDS& ds, const std::string& what) {
  ASSERT_EQ(ds.M(), known.mu.rows()) << what;
  ASSERT_EQ(ds.K(), known.mu.cols()) << what;
  auto same = [&](const MatrixXd& loaded, const MatrixXd& expected, const std::string& field) {
    ASSERT_EQ(loaded.rows(), expected.rows()) << what << " " << field;
    ASSERT_EQ(loaded.cols(), expected.cols()) << what << " " << field;
    for (Eigen::Index i = 0; i < loaded.rows(); ++i)
      for (Eigen::Index j = 0; j < loaded.cols(); ++j)
        EXPECT_EQ(loaded(i, j), expected(i, j)) << what << " " << field << "(" << i << ", " << j << ")";
  };
  same(ds.mu(), known.mu, "mu");
  same(ds.attractor(), known.attractor, "attractor");
  for (int k = 0; k < ds.K(); ++k) {
    same(ds.sigma()[k], known.sigma[k], "sigma[" + std::to_string(k) + "]");
    same(ds.A()[k], known.A[k], "A[" + std::to_string(k) + "]");
  }
  EXPECT_NEAR(ds.prior_scale(), known.prior_scale, 1e-15) << what;
  EXPECT_NEAR(ds.priors().sum(), 1.0, 1e-15) << what;
  for (int k = 0; k < ds.K(); ++k) {
    EXPECT_NEAR(ds.priors()[k], known.priors[k], 1e-15) << what << " prior " << k;
    EXPECT_NEAR(ds.priors()[k] * ds.prior_scale(), known.priors[k] * known.prior_scale, 1e-15)
        << what << " prior " << k;
  }
  EXPECT_TRUE(ds.P().isIdentity(0.0)) << what;
}

// The original example models (their own values): skipped without the shared folder, failed with CI=true.
class LpvModels : public ::testing::Test {
 protected:
  void SetUp() override { DSH_REQUIRE_SHARED_DATA(kModelsFolder); }
};

// ---------------------------------------------------------------- posteriors

TEST(LpvPosteriors, MatchDirectEvaluationNearTheData) {
  std::mt19937_64 rng(1);
  for (int M : {1, 2, 3, 5}) {  // 1-3 use the fixed-size kernels, 5 the generic one
    const LpvDsParameters p = random_stable(M, 4, M == 3, rng);
    const LpvDS ds(p);
    LpvDsWorkspace ws = ds.create_workspace();
    VectorXd gamma(ds.K()), f(ds.M());
    for (int trial = 0; trial < 200; ++trial) {
      const int k = trial % ds.K();
      const VectorXd x = p.mu.col(k) + p.sigma[k].llt().matrixL() * randn(M, 1, rng);
      ds.posteriors(x, ws, gamma);
      const VectorXd ref = direct_posteriors(p, x);
      for (int j = 0; j < ds.K(); ++j) EXPECT_NEAR(gamma[j], ref[j], 1e-12) << "M=" << M << " component " << j;
      EXPECT_NEAR(gamma.sum(), 1.0, 1e-14);
      ds.velocity(x, ws, f);
      const VectorXd fref = direct_velocity(p, x);
      EXPECT_LE((f - fref).norm(), 1e-12 * std::max(1.0, fref.norm())) << "M=" << M;
    }
  }
}

TEST(LpvPosteriors, FiniteAndNormalisedFarFromTheData) {
  std::mt19937_64 rng(2);
  for (int M : {1, 2, 3, 5}) {
    const LpvDsParameters p = random_stable(M, 6, false, rng);
    const LpvDS ds(p);
    for (double distance : {1e3, 1e5, 1e8}) {
      for (int trial = 0; trial < 50; ++trial) {
        VectorXd dir = randn(M, 1, rng);
        dir.normalize();
        // At least `distance` from every mean (the means lie within 3 of the attractor).
        const VectorXd x = p.attractor + (distance + 10.0) * dir;
        for (int k = 0; k < ds.K(); ++k) ASSERT_GE((x - p.mu.col(k)).norm(), distance);
        const VectorXd g = ds.posteriors(x);
        ASSERT_TRUE(g.allFinite()) << "M=" << M << " distance " << distance << ": " << g.transpose();
        EXPECT_NEAR(g.sum(), 1.0, 1e-14);
        EXPECT_GE(g.minCoeff(), 0.0);
        EXPECT_LE(g.maxCoeff(), 1.0);
        EXPECT_TRUE(ds.velocity(x).allFinite());
        if (distance >= 1e5) {
          // The direct evaluation underflows to 0 / 0 there: the log-sum-exp form is what keeps it finite.
          EXPECT_FALSE(direct_posteriors(p, x).allFinite());
        }
      }
    }
  }
}

TEST(LpvPosteriors, BatchEqualsSinglePointCalls) {
  std::mt19937_64 rng(3);
  for (int M : {1, 2, 3, 4}) {
    const LpvDS ds(random_stable(M, 5, true, rng));
    const LpvPoints X = 3.0 * randn(257, M, rng);
    const LpvPoints F = ds.velocity_batch(X), G = ds.posteriors_batch(X);
    ASSERT_EQ(F.rows(), 257);
    ASSERT_EQ(F.cols(), M);
    ASSERT_EQ(G.cols(), 5);
    LpvDsWorkspace ws = ds.create_workspace();
    VectorXd f(M), g(5);
    for (Eigen::Index n = 0; n < X.rows(); ++n) {
      ds.velocity(X.row(n).transpose(), ws, f);
      ds.posteriors(X.row(n).transpose(), ws, g);
      for (int i = 0; i < M; ++i) EXPECT_EQ(F(n, i), f[i]);
      for (int k = 0; k < 5; ++k) EXPECT_EQ(G(n, k), g[k]);
    }
  }
}

// ---------------------------------------------------------------- velocity, Lyapunov

TEST(LpvVelocity, ZeroAtTheAttractor) {
  std::mt19937_64 rng(4);
  for (int M : {1, 2, 3, 6}) {
    const LpvDS ds(random_stable(M, 3, true, rng));
    const VectorXd f = ds.velocity(ds.attractor());
    for (int i = 0; i < M; ++i) EXPECT_EQ(f[i], 0.0);
    EXPECT_EQ(ds.lyapunov(ds.attractor()), 0.0);
    EXPECT_EQ(ds.lyapunov_derivative(ds.attractor()), 0.0);
    EXPECT_EQ(ds.integrate(ds.attractor(), 0.01, 100, 1e-3).rows(), 1);
  }
}

TEST(LpvVelocity, OffsetsAreMinusAx) {
  std::mt19937_64 rng(5);
  const LpvDsParameters p = random_stable(3, 4, false, rng);
  const LpvDS ds(p);
  for (int k = 0; k < 4; ++k) EXPECT_LE((ds.b().col(k) + p.A[k] * p.attractor).norm(), 1e-15);
}

struct ConvergenceCase {
  int M;
  bool general_P;
};

class LpvConvergence : public ::testing::TestWithParam<ConvergenceCase> {};

// >= 1000 random initial states: every rollout reaches the tolerance and V = (x-x*)'P(x-x*) never
// increases along it; dV/dt = 2 (x-x*)' P f(x) < 0 at sampled points near and far.
TEST_P(LpvConvergence, RandomStableModelConvergesAndVDecreases) {
  const auto [M, general_P] = GetParam();
  std::mt19937_64 rng(100 + 10 * M + general_P);
  const int K = 4;
  const LpvDsParameters p = random_stable(M, K, general_P, rng);
  const LpvDS ds(p);
  ASSERT_TRUE(ds.stable());
  // Euler step small enough for V to decrease at every step (not only in continuous time):
  // V(x + dt f) - V(x) = 2 dt e'Pf + dt^2 f'Pf <= dt |e|^2 (-2 q_min + dt lmax(P) a_max^2) with
  // q_min = min_k lmin(-(A_k'P + P A_k)/2) and a_max = max_k |A_k|; dt = q_min / (lmax(P) a_max^2)
  // gives V_{n+1} <= V_n (1 - dt q_min / lmax(P)), which also bounds the number of steps.
  double q_min = std::numeric_limits<double>::infinity(), a_max = 0.0;
  for (int k = 0; k < K; ++k) {
    EXPECT_LT(ds.stability_margins()[k], 0.0);
    q_min = std::min(q_min, -0.5 * ds.stability_margins()[k]);
    a_max = std::max(a_max, Eigen::JacobiSVD<MatrixXd>(p.A[k]).singularValues()(0));
  }
  Eigen::SelfAdjointEigenSolver<MatrixXd> eigP(ds.P());
  const double p_min = eigP.eigenvalues()(0), p_max = eigP.eigenvalues()(M - 1);
  const double dt = std::min(0.05, q_min / (p_max * a_max * a_max));
  const double rate = dt * q_min / p_max;
  const double tolerance = 1e-3;
  const double box = 4.0;
  // Worst start: V0 <= p_max * M * box^2; done once V < p_min * tolerance^2.
  const int max_steps = static_cast<int>(std::log(p_max * M * box * box / (p_min * tolerance * tolerance)) / rate) + 2;

  const int n_starts = 1000;
  long total_steps = 0;
  for (int s = 0; s < n_starts; ++s) {
    VectorXd x0(M);
    for (int i = 0; i < M; ++i) x0[i] = p.attractor[i] + uniform(rng, -box, box);
    const LpvPoints path = ds.integrate(x0, dt, max_steps, tolerance);
    total_steps += path.rows() - 1;
    ASSERT_LT((path.row(path.rows() - 1).transpose() - ds.attractor()).norm(), tolerance)
        << "start " << s << " did not converge in " << max_steps << " steps (dt " << dt << ")";
    double v_prev = ds.lyapunov(path.row(0).transpose());
    for (Eigen::Index n = 1; n < path.rows(); ++n) {
      const double v = ds.lyapunov(path.row(n).transpose());
      ASSERT_LE(v, v_prev * (1.0 + 1e-12)) << "V increased at step " << n << " of start " << s;
      v_prev = v;
    }
  }
  RecordProperty("mean_steps", std::to_string(total_steps / n_starts));

  LpvDsWorkspace ws = ds.create_workspace();
  for (int s = 0; s < 2000; ++s) {
    VectorXd dir = randn(M, 1, rng);
    const double scale = std::pow(10.0, uniform(rng, -4.0, 3.0));  // 1e-4 .. 1e3 from the attractor
    const VectorXd x = ds.attractor() + scale * dir;
    const double dv = ds.lyapunov_derivative(x, ws);
    const VectorXd e = x - ds.attractor();
    EXPECT_NEAR(dv, 2.0 * e.dot(ds.P() * ds.velocity(x)), 1e-12 * std::max(1.0, std::abs(dv)));
    // Strictly negative: dV/dt <= -2 q_min |e|^2.
    EXPECT_LE(dv, -2.0 * q_min * e.squaredNorm() * (1.0 - 1e-9)) << "x = " << x.transpose();
  }
}

INSTANTIATE_TEST_SUITE_P(Dimensions, LpvConvergence,
                         ::testing::Values(ConvergenceCase{1, false}, ConvergenceCase{1, true},
                                           ConvergenceCase{2, false}, ConvergenceCase{2, true},
                                           ConvergenceCase{3, false}, ConvergenceCase{3, true}),
                         [](const auto& info) {
                           return "M" + std::to_string(info.param.M) + (info.param.general_P ? "_generalP" : "_identityP");
                         });

// ---------------------------------------------------------------- stability check

TEST(LpvStability, UnstableComponentIsRefusedWithIndexAndEigenvalue) {
  std::mt19937_64 rng(6);
  LpvDsParameters p = random_stable(2, 3, false, rng);
  p.A[1] << 0.25, 0.0, 0.0, -1.0;  // A' + A = diag(0.5, -2): largest eigenvalue 0.5
  expect_error([&] { LpvDS ds(p); }, {"component 1", "largest eigenvalue 0.5", "check_stability = false"});
  const LpvDS unchecked(p, false);
  EXPECT_FALSE(unchecked.stable());
  EXPECT_NEAR(unchecked.stability_margins()[1], 0.5, 1e-14);
  EXPECT_LT(unchecked.stability_margins()[0], 0.0);
  EXPECT_LT(unchecked.stability_margins()[2], 0.0);
}

TEST(LpvStability, CheckUsesP) {
  // Stable for P = I (A + A' = -2 I) but not for P = diag(1, 100).
  LpvDsParameters p;
  p.priors = VectorXd::Ones(1);
  p.mu = MatrixXd::Zero(2, 1);
  p.sigma = {MatrixXd::Identity(2, 2)};
  p.A = {(MatrixXd(2, 2) << -1.0, 5.0, -5.0, -1.0).finished()};
  p.attractor = VectorXd::Zero(2);
  EXPECT_TRUE(LpvDS(p).stable());
  p.P = (MatrixXd(2, 2) << 1.0, 0.0, 0.0, 100.0).finished();
  expect_error([&] { LpvDS ds(p); }, {"component 0", "largest eigenvalue"});
  const LpvDS unchecked(p, false);
  const MatrixXd Q = p.A[0].transpose() * p.P + p.P * p.A[0];
  EXPECT_NEAR(unchecked.stability_margins()[0], Eigen::SelfAdjointEigenSolver<MatrixXd>(Q).eigenvalues()(1), 1e-10);
}

// ---------------------------------------------------------------- file formats (files written here)

// (M, K) pairs with M != K, so a transposed Mu or swapped dimensions cannot load as the known model.
const std::pair<int, int> kShapes[] = {{1, 3}, {2, 3}, {2, 6}, {3, 4}, {3, 2}};

std::string shape_name(const char* prefix, int M, int K) {
  return std::string(prefix) + "-M" + std::to_string(M) + "-K" + std::to_string(K);
}

TEST(LpvFormats, TextFolderPrintedLikeTheOriginalsLoads) {
  TempDir tmp;
  std::mt19937_64 rng(20);
  for (const auto& [M, K] : kShapes) {
    const std::string name = shape_name("text", M, K);
    const LpvDsParameters known = known_model(M, K, rng, name);
    const fs::path dir = tmp.path() / name;
    write_text_folder_6_decimals(known, dir);
    const LpvDS ds = dshumanoid::load_lpv_ds_text_folder(dir.string());
    EXPECT_EQ(ds.name(), name);
    EXPECT_NE(ds.prior_scale(), 1.0);  // the file's priors sum to 0.37, not 1
    expect_known_parameters(known, ds, name);
    EXPECT_EQ(ds.starts().rows(), 0);  // the text format has no starts nor dt
    EXPECT_EQ(ds.dt(), 0.0);
    EXPECT_EQ(ds.velocity(ds.attractor()).norm(), 0.0) << name;
    // Dispatch on a folder, with and without the trailing separator.
    expect_same_parameters(dshumanoid::load_lpv_ds(dir.string()), ds, 0.0);
    expect_same_parameters(dshumanoid::load_lpv_ds(dir.string() + "/"), ds, 0.0);
  }
}

TEST(LpvFormats, DsOptYamlLoadsColumnMajorBlocksStartsAndDt) {
  TempDir tmp;
  std::mt19937_64 rng(21);
  for (const auto& [M, K] : kShapes) {
    const std::string name = shape_name("yaml", M, K);
    const LpvDsParameters known = known_model(M, K, rng, name);
    const fs::path path = tmp.path() / (name + ".yml");
    write_ds_opt_yaml(known, path);
    const LpvDS ds = dshumanoid::load_lpv_ds_ds_opt_yaml(path.string());
    EXPECT_EQ(ds.name(), name);
    expect_known_parameters(known, ds, name);  // A_k not symmetric: a row-major reading would differ
    ASSERT_EQ(ds.starts().rows(), known.starts.rows()) << name;
    ASSERT_EQ(ds.starts().cols(), M) << name;
    for (Eigen::Index n = 0; n < known.starts.rows(); ++n)
      for (int i = 0; i < M; ++i) EXPECT_EQ(ds.starts()(n, i), known.starts(n, i)) << name << " start " << n;
    EXPECT_EQ(ds.dt(), known.dt);
    // Dispatch on a .yml without the `format` tag: ds-opt's reader.
    const LpvDS via_load = dshumanoid::load_lpv_ds(path.string());
    expect_same_parameters(via_load, ds, 0.0);
    EXPECT_EQ(via_load.dt(), ds.dt());
    EXPECT_EQ(via_load.starts().rows(), ds.starts().rows());
  }
}

TEST(LpvFormats, DsOptYamlAgreesWithTextFolder) {
  TempDir tmp;
  std::mt19937_64 rng(22);
  for (const auto& [M, K] : {std::pair{2, 5}, std::pair{3, 3}}) {
    // Off the 6-decimal grid, as a learned model is: the text folder rounds, the YAML does not.
    LpvDsParameters known = random_stable(M, K, false, rng);
    known.name = shape_name("both", M, K);
    known.prior_scale = 0.333827;
    known.starts = 2.0 * randn(3, M, rng);
    known.dt = 0.010438519507774493;
    write_text_folder_6_decimals(known, tmp.path() / known.name);
    write_ds_opt_yaml(known, tmp.path() / (known.name + ".yml"));
    const LpvDS text = dshumanoid::load_lpv_ds_text_folder((tmp.path() / known.name).string());
    const LpvDS yaml = dshumanoid::load_lpv_ds_ds_opt_yaml((tmp.path() / (known.name + ".yml")).string());
    expect_known_parameters(known, yaml, known.name + ".yml");  // shortest round-trip digits: exact
    // 6 decimals: each text number within 5e-7 of the known one, so of the YAML's (which equals it);
    // the priors as stored (priors * prior_scale).
    const double tol = 5.1e-7;
    auto close = [&](const MatrixXd& a, const MatrixXd& b, const std::string& field) {
      EXPECT_LE((a - b).cwiseAbs().maxCoeff(), tol) << known.name << " " << field;
    };
    close(text.priors() * text.prior_scale(), known.priors * known.prior_scale, "priors");
    close(text.priors() * text.prior_scale(), yaml.priors() * yaml.prior_scale(), "priors");
    EXPECT_NEAR(text.prior_scale(), known.prior_scale, K * tol);
    close(text.mu(), known.mu, "mu");
    close(text.mu(), yaml.mu(), "mu");
    close(text.attractor(), known.attractor, "attractor");
    for (int k = 0; k < K; ++k) {
      close(text.sigma()[k], known.sigma[k], "sigma " + std::to_string(k));
      close(text.A()[k], known.A[k], "A " + std::to_string(k));
      close(text.A()[k], yaml.A()[k], "A " + std::to_string(k));
    }
  }
}

TEST(LpvFormats, IdentityConditionRefusalNamesComponentAndEigenvalue) {
  TempDir tmp;
  std::mt19937_64 rng(23);
  LpvDsParameters known = known_model(2, 4, rng, "unstable-for-identity");
  // A_1' + A_1 = diag(0.25, -2) and A_3' + A_3 = diag(-2, 0.075), entries exact in 6 decimals.
  known.A[1] << 0.125, 0.5, -0.5, -1.0;
  known.A[3] << -1.0, 0.25, -0.25, 0.0375;
  const fs::path folder = tmp.path() / known.name, yml = tmp.path() / (known.name + ".yml");
  write_text_folder_6_decimals(known, folder);
  write_ds_opt_yaml(known, yml);
  const std::vector<std::string> pieces = {"component 1 (0-based, of K = 4): largest eigenvalue 0.25",
                                           "also violated by component 3 (0.075)", "with P = I",
                                           "check_stability = false"};
  auto expect_refused = [&](const std::function<void()>& load, const std::string& source) {
    expect_error(load, {source, pieces[0], pieces[1], pieces[2], pieces[3]});
  };
  expect_refused([&] { dshumanoid::load_lpv_ds_text_folder(folder.string()); }, folder.string());
  expect_refused([&] { dshumanoid::load_lpv_ds(folder.string()); }, folder.string());
  expect_refused([&] { dshumanoid::load_lpv_ds_ds_opt_yaml(yml.string()); }, "unstable-for-identity.yml");
  expect_refused([&] { dshumanoid::load_lpv_ds(yml.string()); }, "unstable-for-identity.yml");
  for (const LpvDS& ds : {dshumanoid::load_lpv_ds_text_folder(folder.string(), false),
                          dshumanoid::load_lpv_ds(yml.string(), false)}) {
    expect_known_parameters(known, ds, "unchecked");
    EXPECT_FALSE(ds.stable());
    EXPECT_NEAR(ds.stability_margins()[1], 0.25, 1e-15);
    EXPECT_NEAR(ds.stability_margins()[3], 0.075, 1e-15);
    EXPECT_LT(ds.stability_margins()[0], 0.0);
    EXPECT_LT(ds.stability_margins()[2], 0.0);
  }
}

TEST(LpvFormats, DemoStartRolloutsConverge) {
  TempDir tmp;
  std::mt19937_64 rng(24);
  for (const auto& [M, K] : {std::pair{2, 5}, std::pair{3, 3}}) {
    const LpvDsParameters known = known_model(M, K, rng, shape_name("demo", M, K));
    const fs::path path = tmp.path() / (known.name + ".yml");
    write_ds_opt_yaml(known, path);
    const LpvDS ds = dshumanoid::load_lpv_ds(path.string());
    ASSERT_EQ(ds.starts().rows(), 3) << known.name;
    ASSERT_EQ(ds.dt(), known.dt);
    for (Eigen::Index s = 0; s < ds.starts().rows(); ++s) {
      const LpvPoints path_s = ds.integrate(ds.starts().row(s).transpose(), ds.dt(), 200000, 1e-3);
      EXPECT_GT(path_s.rows(), 1) << known.name << " start " << s;  // the starts lie away from the attractor
      const double err = (path_s.row(path_s.rows() - 1).transpose() - ds.attractor()).norm();
      EXPECT_LT(err, 1e-3) << known.name << " start " << s << " after " << path_s.rows() - 1 << " steps";
    }
  }
}

TEST(LpvFormats, OurYamlRoundTripsExactly) {
  TempDir tmp;
  std::mt19937_64 rng(7);
  std::vector<LpvDS> models;
  {
    // Models as read from the two original formats (normalised priors, prior_scale, starts, dt).
    const LpvDsParameters text = known_model(2, 4, rng, "text-model"), yaml = known_model(3, 2, rng, "yaml-model");
    write_text_folder_6_decimals(text, tmp.path() / text.name);
    write_ds_opt_yaml(yaml, tmp.path() / "yaml-model.yml");
    models.push_back(dshumanoid::load_lpv_ds_text_folder((tmp.path() / text.name).string()));
    models.push_back(dshumanoid::load_lpv_ds_ds_opt_yaml((tmp.path() / "yaml-model.yml").string()));
  }
  for (int M : {1, 3, 4}) {
    LpvDsParameters p = random_stable(M, 3, true, rng);
    p.starts = randn(5, M, rng);
    p.dt = 0.002;
    p.name = "quote \" backslash \\ newline \n tab \t, colon: # hash";
    models.emplace_back(p);
  }
  int i = 0;
  for (const LpvDS& ds : models) {
    const std::string path = (tmp.path() / ("model" + std::to_string(i++) + ".yml")).string();
    expect_yaml_round_trip(ds, path, dshumanoid::load_lpv_ds_yaml);
    expect_same_parameters(dshumanoid::load_lpv_ds(path, false), ds, 0.0);
  }
  EXPECT_NE(models[0].prior_scale(), 1.0);
  EXPECT_EQ(models[1].starts().rows(), 3);
}

// Export, load back: exact except the priors (multiplied by prior_scale on export, normalised on load).
void expect_export_round_trip(const LpvDS& ds, const fs::path& out, const std::string& what) {
  dshumanoid::export_lpv_ds_text_folder(ds, out.string());
  EXPECT_FALSE(fs::exists(out / "P")) << what;
  const LpvDS back = dshumanoid::load_lpv_ds_text_folder(out.string(), false);
  LpvDsParameters a = ds.parameters(), b = back.parameters();
  for (int k = 0; k < ds.K(); ++k) {
    EXPECT_NEAR(b.priors[k], a.priors[k], 4e-16) << what;
    EXPECT_NEAR(b.priors[k] * b.prior_scale, a.priors[k] * a.prior_scale, 4e-16) << what;
  }
  b.priors = a.priors;
  expect_same_parameters(ds, LpvDS(b, false), 0.0);
}

TEST(LpvFormats, TextFolderExportRoundTrips) {
  TempDir tmp;
  std::mt19937_64 rng(8);
  for (const auto& [M, K] : kShapes) {
    const LpvDsParameters known = known_model(M, K, rng, shape_name("export", M, K));
    write_text_folder_6_decimals(known, tmp.path() / "six");
    const LpvDS ds = dshumanoid::load_lpv_ds_text_folder((tmp.path() / "six").string());
    const fs::path out = tmp.path() / known.name;
    expect_export_round_trip(ds, out, known.name);
    // The file holds the 6-decimal numbers again (they survive 17-digit printing).
    std::istringstream priors(read_file(out / "Priors"));
    double x = 0;
    for (int k = 0; k < K; ++k) {
      ASSERT_TRUE(bool(priors >> x)) << known.name;
      EXPECT_NEAR(x, known.priors[k] * known.prior_scale, 1e-16) << known.name;
    }
    EXPECT_FALSE(bool(priors >> x)) << known.name;
  }
  // Off the 6-decimal grid, with prior_scale != 1: 17 digits keep every number.
  LpvDsParameters p = random_stable(2, 3, false, rng);
  p.prior_scale = 0.37;
  expect_export_round_trip(LpvDS(p), tmp.path() / "random", "random");
  // A general P is written to an extra file P and read back.
  const LpvDS ds(random_stable(3, 2, true, rng));
  dshumanoid::export_lpv_ds_text_folder(ds, (tmp.path() / "withP").string());
  ASSERT_TRUE(fs::exists(tmp.path() / "withP" / "P"));
  expect_same_parameters(dshumanoid::load_lpv_ds(tmp.path().string() + "/withP/"), ds, 1e-15);
}

// ---------------------------------------------------------------- example models (the shared originals' own values)

TEST_F(LpvModels, FiveTextFoldersLoad) {
  struct Expected {
    const char* name;
    int K, M;
    double prior_sum;  // sum of the numbers in the file Priors
    bool stable_for_identity;
  };
  const Expected expected[] = {{"coManip-DS-0", 6, 2, 0.500001, false},
                               {"iCub-Narrow-Passage", 6, 2, 0.5, true},
                               {"iCub-Object-Conveyor", 5, 2, 0.50028, true},
                               {"nav-target1-left", 5, 2, 0.333827, false},
                               {"nav-target1-right", 3, 2, 0.200366, true}};
  for (const auto& e : expected) {
    const LpvDS ds = dshumanoid::load_lpv_ds_text_folder(model_path(e.name), false);
    EXPECT_EQ(ds.name(), e.name);
    EXPECT_EQ(ds.K(), e.K) << e.name;
    EXPECT_EQ(ds.M(), e.M) << e.name;
    EXPECT_NEAR(ds.prior_scale(), e.prior_sum, 1e-12) << e.name;
    EXPECT_NEAR(ds.priors().sum(), 1.0, 1e-15) << e.name;
    EXPECT_EQ(ds.stable(), e.stable_for_identity) << e.name;
    EXPECT_TRUE(ds.P().isIdentity(0.0));
    EXPECT_EQ(ds.starts().rows(), 0);
    EXPECT_EQ(ds.velocity(ds.attractor()).norm(), 0.0) << e.name;
    if (e.stable_for_identity) {
      EXPECT_NO_THROW(dshumanoid::load_lpv_ds_text_folder(model_path(e.name)));
      EXPECT_NO_THROW(dshumanoid::load_lpv_ds(model_path(e.name)));
    }
  }
  // Known first entries, checking the layouts (Mu: M rows of K; Sigma/A_k: stacked M x M blocks).
  const LpvDS c = dshumanoid::load_lpv_ds_text_folder(model_path("coManip-DS-0"), false);
  EXPECT_EQ(c.mu()(0, 1), 6.451949);
  EXPECT_EQ(c.mu()(1, 1), 0.900146);
  EXPECT_EQ(c.A()[1](0, 0), -4.919243);
  EXPECT_EQ(c.A()[1](0, 1), -2.028069);
  EXPECT_EQ(c.A()[1](1, 0), 0.110306);
  EXPECT_EQ(c.sigma()[5](1, 1), 0.077982);
  EXPECT_EQ(c.attractor()[1], 1.236140);
}

TEST_F(LpvModels, OriginalModelsViolatingTheIdentityConditionAreRefused) {
  // coManip-DS-0: component 3 (0-based), A_3' + A_3 has eigenvalue 0.0749221 > 0.
  expect_error([] { dshumanoid::load_lpv_ds_text_folder(model_path("coManip-DS-0")); },
               {"coManip-DS-0", "component 3", "largest eigenvalue 0.0749221", "check_stability = false"});
  // nav-target1-left: components 0, 3 and 4 (learned with a P != I that the files do not store).
  expect_error([] { dshumanoid::load_lpv_ds_text_folder(model_path("nav-target1-left")); },
               {"nav-target1-left", "component 0", "0.0024305", "component 3 (0.0396462), 4 (0.427285)"});
  expect_error([] { dshumanoid::load_lpv_ds_ds_opt_yaml(model_path("nav-target1-left.yml")); },
               {"nav-target1-left.yml", "component 0"});
  EXPECT_NO_THROW(dshumanoid::load_lpv_ds(model_path("nav-target1-left.yml"), false));
}

TEST_F(LpvModels, TheLeftModelLoadsCertifiedWithTheLyapunovMatrixItWasLearnedWith) {
  // a P under which every A_k' P + P A_k < 0 (found by a search over 2 x 2 SPD matrices)
  Eigen::MatrixXd P(2, 2);
  P << 1.0, -0.21, -0.21, 0.157;
  for (const char* name : {"nav-target1-left", "nav-target1-left.yml"}) {
    const LpvDS ds = dshumanoid::load_lpv_ds(model_path(name), true, &P);
    EXPECT_TRUE(ds.parameters().P.isApprox(P, 0.0)) << name;
  }
  const Eigen::MatrixXd wrong = Eigen::MatrixXd::Identity(3, 3);
  expect_error([&] { dshumanoid::load_lpv_ds(model_path("nav-target1-left"), true, &wrong); },
               {"nav-target1-left", "P must be M x M = 2 x 2, got 3 x 3"});
  // a ds-opt export that stores its P (M*M numbers column-major, as its A), and one with a short P
  TempDir tmp;
  const std::string text = read_file(model_path("nav-target1-left.yml"));
  write_file(tmp.path() / "with-P.yml", text + "P: [1.0, -0.21, -0.21, 0.157]\n");
  EXPECT_TRUE(dshumanoid::load_lpv_ds((tmp.path() / "with-P.yml").string()).parameters().P.isApprox(P, 0.0));
  write_file(tmp.path() / "bad-P.yml", text + "P: [1.0, 0.0, 1.0]\n");
  expect_error([&] { dshumanoid::load_lpv_ds((tmp.path() / "bad-P.yml").string()); },
               {"bad-P.yml", "'P'", "holds 3 numbers, expected M*M = 4 (column-major)"});
}

TEST_F(LpvModels, DsOptYamlAgreesWithTextFolder) {
  for (const char* name : {"nav-target1-left", "nav-target1-right"}) {
    const LpvDS text = dshumanoid::load_lpv_ds_text_folder(model_path(name), false);
    const LpvDS yaml = dshumanoid::load_lpv_ds_ds_opt_yaml(model_path(std::string(name) + ".yml"), false);
    EXPECT_EQ(yaml.name(), name);
    // The text files print 6 decimals (rounding error <= 5e-7), the YAML 17 digits: 1e-12 agreement
    // is impossible, so every parameter is compared to 5.1e-7 absolute. The priors are compared as
    // stored in the files, i.e. with the normalisation undone (priors * prior_scale).
    const double tol = 5.1e-7;
    const VectorXd raw_text = text.priors() * text.prior_scale(), raw_yaml = yaml.priors() * yaml.prior_scale();
    for (int k = 0; k < text.K(); ++k) EXPECT_NEAR(raw_text[k], raw_yaml[k], tol) << name << " prior " << k;
    EXPECT_NEAR(text.prior_scale(), yaml.prior_scale(), text.K() * tol);
    // A (column-major in the YAML) against A_k (rows in the text): would differ by ~0.1 if transposed.
    LpvDsParameters a = text.parameters(), b = yaml.parameters();
    a.priors = raw_text;
    b.priors = raw_yaml;
    for (int k = 0; k < text.K(); ++k) {
      EXPECT_LE((a.sigma[k] - b.sigma[k]).cwiseAbs().maxCoeff(), tol) << name << " sigma " << k;
      EXPECT_LE((a.A[k] - b.A[k]).cwiseAbs().maxCoeff(), tol) << name << " A " << k;
    }
    EXPECT_LE((a.mu - b.mu).cwiseAbs().maxCoeff(), tol) << name;
    EXPECT_LE((a.attractor - b.attractor).cwiseAbs().maxCoeff(), tol) << name;
    // Metadata only in the YAML export.
    EXPECT_EQ(yaml.starts().rows(), 3);
    EXPECT_EQ(yaml.starts().cols(), 2);
    EXPECT_DOUBLE_EQ(yaml.dt(), 0.010438519507774493);
    // Dispatch on the file.
    expect_same_parameters(dshumanoid::load_lpv_ds(model_path(std::string(name) + ".yml"), false), yaml, 0.0);
  }
  const LpvDS left = dshumanoid::load_lpv_ds_ds_opt_yaml(model_path("nav-target1-left.yml"), false);
  EXPECT_EQ(left.starts()(1, 0), 4.101046852716756);  // x0_all = [x1 y1 x2 y2 ...]
  EXPECT_EQ(left.starts()(1, 1), 3.5964894077385483);
  EXPECT_EQ(left.A()[0](0, 1), -4.302693834820923E-5);
}

TEST_F(LpvModels, DemoStartRolloutsConverge) {
  for (const char* name : {"nav-target1-left", "nav-target1-right"}) {
    const LpvDS ds = dshumanoid::load_lpv_ds_ds_opt_yaml(model_path(std::string(name) + ".yml"), false);
    const double dt = ds.dt() > 0.0 ? ds.dt() : 0.01;
    ASSERT_GT(ds.starts().rows(), 0) << name;
    for (Eigen::Index s = 0; s < ds.starts().rows(); ++s) {
      const LpvPoints path = ds.integrate(ds.starts().row(s).transpose(), dt, 200000, 1e-3);
      const double err = (path.row(path.rows() - 1).transpose() - ds.attractor()).norm();
      EXPECT_LT(err, 1e-3) << name << " start " << s << " after " << path.rows() - 1 << " steps";
      RecordProperty(std::string(name) + "_start" + std::to_string(s) + "_steps", std::to_string(path.rows() - 1));
    }
  }
}

TEST_F(LpvModels, OriginalModelsRoundTripThroughOurYaml) {
  TempDir tmp;
  std::vector<LpvDS> models;
  for (const char* name : kModels) models.push_back(dshumanoid::load_lpv_ds_text_folder(model_path(name), false));
  models.push_back(dshumanoid::load_lpv_ds_ds_opt_yaml(model_path("nav-target1-left.yml"), false));
  int i = 0;
  for (const LpvDS& ds : models) {
    expect_yaml_round_trip(ds, (tmp.path() / ("model" + std::to_string(i++) + ".yml")).string(),
                           [](const std::string& path, bool check) { return dshumanoid::load_lpv_ds(path, check); });
  }
}

TEST_F(LpvModels, TextFolderExportRoundTrips) {
  TempDir tmp;
  for (const char* name : kModels) {
    const LpvDS ds = dshumanoid::load_lpv_ds_text_folder(model_path(name), false);
    const fs::path out = tmp.path() / name;
    expect_export_round_trip(ds, out, name);
    // The original numbers come back in the file (6-decimal values survive 17-digit printing).
    std::istringstream priors(read_file(out / "Priors"));
    std::istringstream original(read_file(models_dir() / name / "Priors"));
    double x = 0, y = 0;
    while (original >> y) {
      ASSERT_TRUE(bool(priors >> x));
      EXPECT_NEAR(x, y, 1e-16) << name;
    }
  }
}

// The test-side writers of the LpvFormats tests reproduce the original files byte for byte from
// the parameters read from them: the generated files are in the original formats.
TEST_F(LpvModels, TestWritersPrintLikeTheOriginals) {
  TempDir tmp;
  for (const char* name : kModels) {
    const LpvDS ds = dshumanoid::load_lpv_ds_text_folder(model_path(name), false);
    write_text_folder_6_decimals(ds.parameters(), tmp.path() / name);
    int files = 0;
    for (const auto& entry : fs::directory_iterator(models_dir() / name)) {
      EXPECT_EQ(read_file(tmp.path() / name / entry.path().filename()), read_file(entry.path()))
          << name << "/" << entry.path().filename().string();
      ++files;
    }
    EXPECT_EQ(files, 6) << name;
  }
  for (const char* name : {"nav-target1-left.yml", "nav-target1-right.yml"}) {
    const std::string original = read_file(models_dir() / name);
    const LpvDS ds = dshumanoid::load_lpv_ds_ds_opt_yaml(model_path(name), false);
    // The file's priors as written: normalised then scaled back they can differ in the last digit.
    const size_t from = original.find("Priors: [") + 9, to = original.find(']', from);
    std::string list = original.substr(from, to - from);
    std::replace(list.begin(), list.end(), ',', ' ');
    std::istringstream numbers(list);
    LpvDsParameters p = ds.parameters();
    for (int k = 0; k < ds.K(); ++k) {
      ASSERT_TRUE(bool(numbers >> p.priors[k])) << name;
      EXPECT_NEAR(ds.priors()[k] * ds.prior_scale(), p.priors[k], 1e-16) << name;
    }
    p.prior_scale = 1.0;
    write_ds_opt_yaml(p, tmp.path() / name);
    EXPECT_EQ(read_file(tmp.path() / name), original) << name;
  }
}

// ---------------------------------------------------------------- bad input

TEST(LpvBadInput, StateNaNAndWrongDimension) {
  std::mt19937_64 rng(9);
  const LpvDS ds(random_stable(2, 3, false, rng));
  LpvDsWorkspace ws = ds.create_workspace();
  VectorXd f(2), g(3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const VectorXd bad = (VectorXd(2) << 0.5, nan).finished();
  expect_error([&] { ds.velocity(bad, ws, f); }, {"velocity", "x[1] is nan"});
  expect_error([&] { ds.posteriors(bad, ws, g); }, {"posteriors", "x[1]"});
  expect_error([&] { ds.lyapunov(bad); }, {"x[1]"});
  expect_error([&] { ds.integrate(bad, 0.01, 10, 1e-3); }, {"integrate", "x[1]"});
  expect_error([&] { ds.velocity(VectorXd::Constant(2, std::numeric_limits<double>::infinity())); }, {"x[0] is inf"});
  expect_error([&] { ds.velocity(VectorXd::Zero(3), ws, f); }, {"x has 3 entries, expected M = 2"});
  expect_error([&] { ds.velocity(VectorXd::Zero(2), ws, g); }, {"xdot has 3 entries, expected M = 2"});
  expect_error([&] { ds.posteriors(VectorXd::Zero(1)); }, {"x has 1 entries, expected M = 2"});
  LpvPoints X = LpvPoints::Zero(4, 2);
  X(2, 0) = nan;
  expect_error([&] { ds.velocity_batch(X); }, {"X(2, 0) (row 2) is nan"});
  expect_error([&] { ds.velocity_batch(LpvPoints::Zero(4, 3)); }, {"X has 3 columns, expected M = 2"});
  LpvPoints wrong(3, 2);
  expect_error([&] { ds.velocity_batch(LpvPoints::Zero(4, 2), wrong); }, {"output is 3 x 2, expected 4 x 2"});
  expect_error([&] { ds.integrate(VectorXd::Ones(2), 0.0, 10, 1e-3); }, {"dt is 0"});
  expect_error([&] { ds.integrate(VectorXd::Ones(2), 0.01, -1, 1e-3); }, {"max_steps is -1"});
  expect_error([&] { ds.integrate(VectorXd::Ones(2), 0.01, 10, 0.0); }, {"tolerance is 0"});
  EXPECT_EQ(ds.integrate(VectorXd::Ones(2) * 100.0, 0.01, 7, 1e-3).rows(), 8);  // max_steps reached
}

TEST(LpvBadInput, Parameters) {
  std::mt19937_64 rng(10);
  const LpvDsParameters good = random_stable(2, 3, false, rng);
  {
    LpvDsParameters p = good;
    p.sigma[2] << 1.0, 2.0, 2.0, 1.0;  // eigenvalues -1, 3
    expect_error([&] { LpvDS ds(p); }, {"sigma[2]", "component 2", "not symmetric positive definite",
                                        "smallest eigenvalue -1"});
  }
  {
    LpvDsParameters p = good;
    p.sigma[0](0, 1) += 1e-3;
    expect_error([&] { LpvDS ds(p); }, {"sigma[0]", "not symmetric"});
  }
  {
    LpvDsParameters p = good;
    p.priors *= 0.33;
    std::ostringstream sum;
    sum.precision(9);
    sum << p.priors.sum();
    expect_error([&] { LpvDS ds(p); }, {"priors sum to " + sum.str(), "expected 1"});
    p.priors = good.priors;
    p.priors[0] += 1e-7;  // within 1e-6: accepted
    EXPECT_NO_THROW(LpvDS ds(p));
  }
  {
    LpvDsParameters p = good;
    p.priors << -0.2, 0.6, 0.6;
    expect_error([&] { LpvDS ds(p); }, {"priors[0] is -0.2", "expected > 0"});
  }
  {
    LpvDsParameters p = good;
    p.mu(1, 2) = std::numeric_limits<double>::quiet_NaN();
    expect_error([&] { LpvDS ds(p); }, {"mu(1, 2) is nan"});
    p = good;
    p.A[1](0, 0) = std::numeric_limits<double>::infinity();
    expect_error([&] { LpvDS ds(p); }, {"A[1](0, 0) is inf"});
  }
  {
    LpvDsParameters p = good;
    p.mu.resize(3, 2);
    p.mu.setZero();
    expect_error([&] { LpvDS ds(p); }, {"mu is 3 x 2, expected M x K = 2 x 3"});
    p = good;
    p.A.pop_back();
    expect_error([&] { LpvDS ds(p); }, {"2 system matrices A, expected K = 3"});
    p = good;
    p.sigma[1] = MatrixXd::Identity(3, 3);
    expect_error([&] { LpvDS ds(p); }, {"sigma[1] is 3 x 3, expected M x M = 2 x 2"});
    p = good;
    p.P = -MatrixXd::Identity(2, 2);
    expect_error([&] { LpvDS ds(p); }, {"P (Lyapunov matrix)", "smallest eigenvalue -1"});
    p = good;
    p.starts = LpvPoints::Zero(2, 3);
    expect_error([&] { LpvDS ds(p); }, {"starts is 2 x 3"});
    p = good;
    p.priors.resize(0);
    expect_error([&] { LpvDS ds(p); }, {"priors is empty"});
  }
}

TEST(LpvBadInput, BrokenTextFolders) {
  TempDir tmp;
  std::mt19937_64 rng(12);
  const LpvDsParameters known = known_model(2, 3, rng, "generated");  // K = 3, M = 2
  auto write_model = [&](const std::string& as) {
    write_text_folder_6_decimals(known, tmp.path() / as);
    return tmp.path() / as;
  };
  EXPECT_NO_THROW(dshumanoid::load_lpv_ds_text_folder(write_model("intact").string()));
  {
    const fs::path d = write_model("generated");
    fs::remove(d / "Mu");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {d.string(), "missing file 'Mu'", "expected M = 2 rows of K = 3 numbers"});
  }
  {
    const fs::path d = write_model("malformed");
    write_file(d / "Sigma", "0.9 0.16\n0.16 0.22\n0.16 -0.02\n-0.02 0.4x7\n0.08 0.0004\n0.0004 0.003\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {"malformed", "file 'Sigma' line 4, entry 2", "malformed number '0.4x7'"});
  }
  {
    const fs::path d = write_model("count");
    write_file(d / "Priors", "0.07 0.03\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {"file 'Priors' holds 2 numbers, expected K = 3 numbers"});
    write_file(d / "Priors", "0.07 0.03 0.08\n");
    write_file(d / "A_k", "-0.1 0\n0 -0.1\n-0.1 0\n0 -0.1\n-0.1 0\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {"file 'A_k' has 5 rows, expected K*M = 6 rows of M = 2 numbers"});
    write_file(d / "A_k", "-0.1 0\n0 -0.1\n-0.1 0 7\n0 -0.1\n-0.1 0\n0 -0.1\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {"file 'A_k' line 3 has 3 numbers, expected 2"});
    write_file(d / "A_k", "-0.1 0\n0 -0.1\n-0.1 0\n0 -0.1\n-0.1 0\n0 -0.1\n");
    EXPECT_NO_THROW(dshumanoid::load_lpv_ds_text_folder(d.string()));
    write_file(d / "dimensions", "3.5\n2\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {"file 'dimensions' K (first number) is 3.5, expected a positive integer"});
    write_file(d / "dimensions", "3\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); },
                 {"file 'dimensions' holds 1 numbers, expected 2 (K then M)"});
  }
  {
    const fs::path d = write_model("not_spd");
    write_file(d / "Sigma", "0.9 0.16\n0.16 0.22\n0.16 -0.02\n-0.02 0.47\n1 2\n2 1\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string(), false); },
                 {"not_spd", "sigma[2]", "not symmetric positive definite", "smallest eigenvalue -1"});
    write_file(d / "Priors", "0.07 0 0.08\n");
    expect_error([&] { dshumanoid::load_lpv_ds_text_folder(d.string()); }, {"file 'Priors'", "priors[1] is 0"});
  }
  expect_error([&] { dshumanoid::load_lpv_ds_text_folder((tmp.path() / "absent").string()); }, {"no such folder"});
  expect_error([&] { dshumanoid::load_lpv_ds((tmp.path() / "absent.yml").string()); }, {"no such file or folder"});
}

TEST(LpvBadInput, BrokenYamlFiles) {
  TempDir tmp;
  std::mt19937_64 rng(13);
  const LpvDsParameters known = known_model(2, 3, rng, "generated");  // K = 3, M = 2
  const fs::path generated = tmp.path() / "generated.yml";
  write_ds_opt_yaml(known, generated);
  const std::string original = read_file(generated);
  auto variant = [&](const std::string& file, const std::string& from, const std::string& to) {
    std::string text = original;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const fs::path path = tmp.path() / file;
    write_file(path, text);
    return path.string();
  };
  const std::string short_mu = variant("short_mu.yml", "Mu: [" + java_double(known.mu(0, 0)) + ", ", "Mu: [");
  expect_error([&] { dshumanoid::load_lpv_ds_ds_opt_yaml(short_mu); },
               {"short_mu.yml", "field 'Mu'", "holds 5 numbers, expected K*M = 6 numbers"});
  const std::string prior2 = java_double(known.priors[2] * known.prior_scale), broken = prior2.substr(0, 7) + "x";
  const std::string bad_number = variant("bad_number.yml", prior2, broken);
  expect_error([&] { dshumanoid::load_lpv_ds(bad_number); },
               {"field 'Priors'", "entry 2", "malformed number '" + broken + "'"});
  const std::string no_a = variant("no_a.yml", "\nA: [", "\nB: [");
  expect_error([&] { dshumanoid::load_lpv_ds_ds_opt_yaml(no_a); }, {"missing field 'A'"});
  const std::string bad_k = variant("bad_k.yml", "K: 3.0", "K: 2.5");
  expect_error([&] { dshumanoid::load_lpv_ds_ds_opt_yaml(bad_k); }, {"field 'K'", "is 2.5, expected a positive integer"});
  const std::string bad_x0 =
      variant("bad_x0.yml", "x0_all: [" + java_double(known.starts(0, 0)) + ", ", "x0_all: [");
  expect_error([&] { dshumanoid::load_lpv_ds_ds_opt_yaml(bad_x0); }, {"field 'x0_all'", "expected a multiple of M = 2"});
  const fs::path syntax = tmp.path() / "syntax.yml";
  write_file(syntax, "name: [unclosed\nK: 3\n");
  expect_error([&] { dshumanoid::load_lpv_ds(syntax.string()); }, {"syntax.yml", "not valid YAML", "line"});
  const fs::path other = tmp.path() / "other.yaml";
  write_file(other, "hello: 1\n");
  expect_error([&] { dshumanoid::load_lpv_ds(other.string()); }, {"neither our format", "'Priors'"});

  // Our format: tag, version, counts.
  const LpvDS ds = dshumanoid::load_lpv_ds_ds_opt_yaml(generated.string());
  const fs::path ours = tmp.path() / "ours.yml";
  dshumanoid::save_lpv_ds_yaml(ds, ours.string());
  const std::string text = read_file(ours);
  auto ours_variant = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    write_file(ours, t);
    return ours.string();
  };
  expect_error([&] { dshumanoid::load_lpv_ds(ours_variant("version: 1", "version: 2")); },
               {"field 'version'", "knows versions 1..1"});
  expect_error([&] { dshumanoid::load_lpv_ds(ours_variant("format: dshumanoid-lpv-ds", "format: other")); },
               {"field 'format'", "'other', expected 'dshumanoid-lpv-ds'"});
  expect_error([&] { dshumanoid::load_lpv_ds(ours_variant("K: 3", "K: 4")); },
               {"field 'priors'", "holds 3 numbers, expected K = 4 numbers"});
  expect_error([&] { dshumanoid::load_lpv_ds(ours_variant("priors:", "prior:")); }, {"unknown field 'prior'"});
  expect_error([&] { dshumanoid::load_lpv_ds(ours_variant("    sigma: [[", "    sigma: [[-")); },
               {"ours.yml", "sigma[0]", "not symmetric positive definite"});
  expect_error([&] { dshumanoid::load_lpv_ds(ours_variant("P: [[1, 0], [0, 1]]", "P: [[1, 0]]")); },
               {"field 'P'", "has 1 rows, expected 2 rows of 2 numbers"});
}

// ---------------------------------------------------------------- no allocation

TEST(LpvNoAllocation, SinglePointCallsWithAWorkspace) {
  if (!dsh_test::malloc_counting_supported())
    GTEST_FAIL() << "malloc counting needs glibc; Eigen allocates with malloc, so the test would prove nothing";
  std::mt19937_64 rng(11);
  {
    // The counter sees Eigen's heap allocations.
    dsh_test::AllocationWindow window;
    VectorXd v = VectorXd::Ones(64);
    window.stop();
    EXPECT_GE(window.total(), 1);
    EXPECT_EQ(v.sum(), 64.0);
  }
  for (int M : {1, 2, 3, 7}) {
    const LpvDS ds(random_stable(M, 6, true, rng));
    LpvDsWorkspace ws = ds.create_workspace();
    VectorXd x = VectorXd::Random(M), f(M), g(6);
    double acc = 0.0;
    dsh_test::AllocationWindow window;
    for (int i = 0; i < 100; ++i) {
      x[0] += 0.01;
      ds.velocity(x, ws, f);
      ds.posteriors(x, ws, g);
      acc += ds.lyapunov(x) + ds.lyapunov_derivative(x, ws) + f[0] + g[0];
    }
    window.stop();
    EXPECT_EQ(window.total(), 0) << "M = " << M;
    EXPECT_TRUE(std::isfinite(acc));
  }
}

}  // namespace
