#include "dshumanoid/ds/lpv_ds.hpp"
#include "dshumanoid/io/format.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace dshumanoid {
namespace {

constexpr double kExpUnderflow = -746.0;  // std::exp(t) == 0.0 for every t < -745.14
constexpr double kLog2Pi = 1.8378770664093454835606594728112;  // log(2 pi)

std::string shape(Eigen::Index r, Eigen::Index c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

std::string model_tag(const std::string& name) { return name.empty() ? "LpvDS" : "LpvDS '" + name + "'"; }

void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& a, const std::string& tag,
                    const std::string& field) {
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      if (!std::isfinite(a(i, j))) {
        std::ostringstream msg;
        msg << tag << ": " << field;
        if (a.cols() == 1) msg << "[" << i << "]";
        else msg << "(" << i << ", " << j << ")";
        msg << " is " << a(i, j) << " (every parameter must be finite)";
        throw std::invalid_argument(msg.str());
      }
}

// Symmetric within kSymmetryTolerance relative to the largest entry, and positive definite (the
// error names the smallest eigenvalue).
void require_spd(const Eigen::MatrixXd& S, const std::string& tag, const std::string& field) {
  const double scale = S.cwiseAbs().maxCoeff();
  const double asym = (S - S.transpose()).cwiseAbs().maxCoeff();
  if (asym > LpvDS::kSymmetryTolerance * scale) {
    throw std::invalid_argument(tag + ": " + field + " is not symmetric (max |S - S'| = " + format_number(asym) +
                                " > " + format_number(LpvDS::kSymmetryTolerance) + " * max |S| = " +
                                format_number(LpvDS::kSymmetryTolerance * scale) + ")");
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(S, Eigen::EigenvaluesOnly);
  const double smallest = eig.eigenvalues()(0);
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (!(smallest > 0.0) || llt.info() != Eigen::Success) {
    throw std::invalid_argument(tag + ": " + field + " is not symmetric positive definite (smallest eigenvalue " +
                                format_number(smallest) + ")");
  }
}

}  // namespace

void LpvDsWorkspace::resize(int M, int K) {
  e.resize(M);
  z.resize(M);
  xdot.resize(M);
  gamma.resize(K);
}

LpvDS::LpvDS(LpvDsParameters parameters, bool check_stability) : p_(std::move(parameters)) {
  const std::string tag = model_tag(p_.name);
  K_ = static_cast<int>(p_.priors.size());
  M_ = static_cast<int>(p_.attractor.size());
  if (K_ < 1) throw std::invalid_argument(tag + ": priors is empty (need K >= 1 components)");
  if (M_ < 1) throw std::invalid_argument(tag + ": attractor is empty (need a state dimension M >= 1)");
  const int M = M_, K = K_;
  if (p_.mu.rows() != M || p_.mu.cols() != K)
    throw std::invalid_argument(tag + ": mu is " + shape(p_.mu.rows(), p_.mu.cols()) + ", expected M x K = " +
                                shape(M, K) + " (one column per component)");
  if (static_cast<int>(p_.sigma.size()) != K)
    throw std::invalid_argument(tag + ": " + std::to_string(p_.sigma.size()) + " covariances sigma, expected K = " +
                                std::to_string(K));
  if (static_cast<int>(p_.A.size()) != K)
    throw std::invalid_argument(tag + ": " + std::to_string(p_.A.size()) + " system matrices A, expected K = " +
                                std::to_string(K));
  for (int k = 0; k < K; ++k) {
    if (p_.sigma[k].rows() != M || p_.sigma[k].cols() != M)
      throw std::invalid_argument(tag + ": sigma[" + std::to_string(k) + "] is " +
                                  shape(p_.sigma[k].rows(), p_.sigma[k].cols()) + ", expected M x M = " + shape(M, M));
    if (p_.A[k].rows() != M || p_.A[k].cols() != M)
      throw std::invalid_argument(tag + ": A[" + std::to_string(k) + "] is " + shape(p_.A[k].rows(), p_.A[k].cols()) +
                                  ", expected M x M = " + shape(M, M));
  }
  if (p_.P.size() == 0) p_.P = Eigen::MatrixXd::Identity(M, M);
  if (p_.P.rows() != M || p_.P.cols() != M)
    throw std::invalid_argument(tag + ": P is " + shape(p_.P.rows(), p_.P.cols()) + ", expected M x M = " + shape(M, M));
  if (p_.starts.size() == 0) p_.starts.resize(0, M);
  if (p_.starts.cols() != M)
    throw std::invalid_argument(tag + ": starts is " + shape(p_.starts.rows(), p_.starts.cols()) +
                                ", expected n x M with M = " + std::to_string(M) + " (one start point per row)");

  // ---- finiteness
  require_finite(p_.priors, tag, "priors");
  require_finite(p_.mu, tag, "mu");
  for (int k = 0; k < K; ++k) {
    require_finite(p_.sigma[k], tag, "sigma[" + std::to_string(k) + "]");
    require_finite(p_.A[k], tag, "A[" + std::to_string(k) + "]");
  }
  require_finite(p_.attractor, tag, "attractor");
  require_finite(p_.P, tag, "P");
  require_finite(p_.starts, tag, "starts");
  if (!std::isfinite(p_.prior_scale) || !(p_.prior_scale > 0.0))
    throw std::invalid_argument(tag + ": prior_scale is " + format_number(p_.prior_scale) + ", expected a finite value > 0");
  if (!std::isfinite(p_.dt) || p_.dt < 0.0)
    throw std::invalid_argument(tag + ": dt is " + format_number(p_.dt) + ", expected a finite value >= 0 (0 = unknown)");

  // ---- priors
  for (int k = 0; k < K; ++k)
    if (!(p_.priors[k] > 0.0))
      throw std::invalid_argument(tag + ": priors[" + std::to_string(k) + "] is " + format_number(p_.priors[k]) +
                                  ", expected > 0");
  const double prior_sum = p_.priors.sum();
  if (std::abs(prior_sum - 1.0) > kPriorSumTolerance) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", prior_sum);
    throw std::invalid_argument(tag + ": priors sum to " + buf + ", expected 1 within " + format_number(kPriorSumTolerance) +
                                " (the file loaders normalise them; here pass priors / priors.sum())");
  }

  // ---- covariances, P
  for (int k = 0; k < K; ++k) require_spd(p_.sigma[k], tag, "sigma[" + std::to_string(k) + "] (component " +
                                                               std::to_string(k) + ")");
  require_spd(p_.P, tag, "P (Lyapunov matrix)");

  // ---- stability margins, eq. 20
  margins_.resize(K);
  for (int k = 0; k < K; ++k) {
    const Eigen::MatrixXd Q = p_.A[k].transpose() * p_.P + p_.P * p_.A[k];
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (Q + Q.transpose()), Eigen::EigenvaluesOnly);
    margins_[k] = eig.eigenvalues()(M - 1);
  }
  if (check_stability && !(margins_.maxCoeff() < 0.0)) {
    std::ostringstream msg;
    int first = -1;
    for (int k = 0; k < K && first < 0; ++k)
      if (!(margins_[k] < 0.0)) first = k;
    msg << tag << ": A_k' P + P A_k is not negative definite for component " << first << " (0-based, of K = " << K
        << "): largest eigenvalue " << format_number(margins_[first]);
    bool more = false;
    for (int k = first + 1; k < K; ++k)
      if (!(margins_[k] < 0.0)) {
        msg << (more ? ", " : "; also violated by component ") << k << " (" << format_number(margins_[k]) << ")";
        more = true;
      }
    msg << ". V(x) = (x - x*)' P (x - x*) does not certify convergence (eq. 20)"
        << (p_.P.isIdentity(0.0) ? " with P = I" : "")
        << "; pass check_stability = false to accept the DS unchecked";
    throw std::invalid_argument(msg.str());
  }

  // ---- precomputed, packed
  b_.resize(M, K);
  chol_.assign(static_cast<size_t>(K) * M * M, 0.0);
  chol_inv_diag_.resize(static_cast<size_t>(K) * M);
  A_rows_.resize(static_cast<size_t>(K) * M * M);
  mu_.resize(static_cast<size_t>(K) * M);
  log_weight_.resize(K);
  for (int k = 0; k < K; ++k) {
    b_.col(k) = -p_.A[k] * p_.attractor;
    Eigen::LLT<Eigen::MatrixXd> llt(p_.sigma[k]);
    const Eigen::MatrixXd L = llt.matrixL();
    double log_det = 0.0;
    for (int i = 0; i < M; ++i) {
      for (int j = 0; j <= i; ++j) chol_[(static_cast<size_t>(k) * M + i) * M + j] = L(i, j);
      chol_inv_diag_[static_cast<size_t>(k) * M + i] = 1.0 / L(i, i);
      log_det += 2.0 * std::log(L(i, i));
      for (int j = 0; j < M; ++j) A_rows_[(static_cast<size_t>(k) * M + i) * M + j] = p_.A[k](i, j);
      mu_[static_cast<size_t>(k) * M + i] = p_.mu(i, k);
    }
    log_weight_[k] = std::log(p_.priors[k]) - 0.5 * log_det - 0.5 * M * kLog2Pi;
  }
}

LpvDsWorkspace LpvDS::create_workspace() const {
  LpvDsWorkspace ws;
  ws.resize(M_, K_);
  return ws;
}

// kM > 0: dimension known at compile time (loops unrolled); kM == 0: M_ at run time.
template <int kM>
void LpvDS::evaluate(const double* x, double* gamma, double* xdot, double* e, double* z) const {
  const int M = kM > 0 ? kM : M_;
  const int K = K_;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double max_log = -kInf;
  for (int k = 0; k < K; ++k) {
    // z = L_k^-1 (x - mu_k) by forward substitution; q = |z|^2 (squared Mahalanobis distance).
    const double* L = chol_.data() + static_cast<size_t>(k) * M * M;
    const double* inv_diag = chol_inv_diag_.data() + static_cast<size_t>(k) * M;
    const double* mu = mu_.data() + static_cast<size_t>(k) * M;
    double q = 0.0;
    for (int i = 0; i < M; ++i) {
      double s = x[i] - mu[i];
      for (int j = 0; j < i; ++j) s -= L[i * M + j] * z[j];
      z[i] = s * inv_diag[i];
      q += z[i] * z[i];
    }
    // q = +inf or NaN only for |x| near the double range: that component then has weight 0.
    const double log_w = q < kInf ? log_weight_[k] - 0.5 * q : -kInf;
    gamma[k] = log_w;
    if (log_w > max_log) max_log = log_w;
  }
  if (max_log == -kInf) {
    // Every density overflowed (|x| ~ 1e154 or more): no information left but the priors.
    for (int k = 0; k < K; ++k) gamma[k] = p_.priors[k];
  } else {
    double sum = 0.0;
    for (int k = 0; k < K; ++k) {
      // The largest term is exp(0) = 1, so sum >= 1. exp underflows to exactly 0 below -745.13:
      // skipping the call there (components far from x, common in a batch) changes no result.
      const double t = gamma[k] - max_log;
      gamma[k] = t < kExpUnderflow ? 0.0 : std::exp(t);
      sum += gamma[k];
    }
    const double inv = 1.0 / sum;
    for (int k = 0; k < K; ++k) gamma[k] *= inv;
  }
  if (xdot == nullptr) return;
  const double* xs = p_.attractor.data();
  for (int i = 0; i < M; ++i) e[i] = x[i] - xs[i];
  // Written only now, after the last read of x: xdot may alias x.
  for (int i = 0; i < M; ++i) xdot[i] = 0.0;
  for (int k = 0; k < K; ++k) {
    const double g = gamma[k];
    const double* A = A_rows_.data() + static_cast<size_t>(k) * M * M;
    for (int i = 0; i < M; ++i) {
      double s = 0.0;
      for (int j = 0; j < M; ++j) s += A[i * M + j] * e[j];
      xdot[i] += g * s;
    }
  }
}

void LpvDS::evaluate_dispatch(const double* x, double* gamma, double* xdot, double* e, double* z) const {
  switch (M_) {
    case 1: evaluate<1>(x, gamma, xdot, e, z); break;
    case 2: evaluate<2>(x, gamma, xdot, e, z); break;
    case 3: evaluate<3>(x, gamma, xdot, e, z); break;
    default: evaluate<0>(x, gamma, xdot, e, z); break;
  }
}

void LpvDS::ensure_workspace(LpvDsWorkspace& ws) const {
  if (ws.e.size() != M_ || ws.z.size() != M_ || ws.xdot.size() != M_ || ws.gamma.size() != K_) ws.resize(M_, K_);
}

void LpvDS::check_point(const Eigen::Ref<const Eigen::VectorXd>& x, const char* what) const {
  if (x.size() != M_) {
    std::ostringstream msg;
    msg << model_tag(p_.name) << " " << what << ": x has " << x.size() << " entries, expected M = " << M_;
    throw std::invalid_argument(msg.str());
  }
  for (int i = 0; i < M_; ++i)
    if (!std::isfinite(x[i])) {
      std::ostringstream msg;
      msg << model_tag(p_.name) << " " << what << ": x[" << i << "] is " << x[i] << " (the state must be finite)";
      throw std::invalid_argument(msg.str());
    }
}

void LpvDS::check_batch(const Eigen::Ref<const LpvPoints>& X, Eigen::Index out_rows, Eigen::Index out_cols,
                        Eigen::Index expected_cols, const char* what) const {
  if (X.cols() != M_) {
    std::ostringstream msg;
    msg << model_tag(p_.name) << " " << what << ": X has " << X.cols() << " columns, expected M = " << M_
        << " (one point per row)";
    throw std::invalid_argument(msg.str());
  }
  if (out_rows != X.rows() || out_cols != expected_cols) {
    std::ostringstream msg;
    msg << model_tag(p_.name) << " " << what << ": output is " << shape(out_rows, out_cols) << ", expected "
        << shape(X.rows(), expected_cols);
    throw std::invalid_argument(msg.str());
  }
  for (Eigen::Index n = 0; n < X.rows(); ++n)
    for (int i = 0; i < M_; ++i)
      if (!std::isfinite(X(n, i))) {
        std::ostringstream msg;
        msg << model_tag(p_.name) << " " << what << ": X(" << n << ", " << i << ") (row " << n << ") is " << X(n, i)
            << " (the state must be finite)";
        throw std::invalid_argument(msg.str());
      }
}

void LpvDS::posteriors(const Eigen::Ref<const Eigen::VectorXd>& x, LpvDsWorkspace& ws,
                       Eigen::Ref<Eigen::VectorXd> gamma) const {
  check_point(x, "posteriors");
  ensure_workspace(ws);
  if (gamma.size() != K_)
    throw std::invalid_argument(model_tag(p_.name) + " posteriors: gamma has " + std::to_string(gamma.size()) +
                                " entries, expected K = " + std::to_string(K_));
  evaluate_dispatch(x.data(), gamma.data(), nullptr, ws.e.data(), ws.z.data());
}

void LpvDS::velocity(const Eigen::Ref<const Eigen::VectorXd>& x, LpvDsWorkspace& ws,
                     Eigen::Ref<Eigen::VectorXd> xdot) const {
  check_point(x, "velocity");
  ensure_workspace(ws);
  if (xdot.size() != M_)
    throw std::invalid_argument(model_tag(p_.name) + " velocity: xdot has " + std::to_string(xdot.size()) +
                                " entries, expected M = " + std::to_string(M_));
  evaluate_dispatch(x.data(), ws.gamma.data(), xdot.data(), ws.e.data(), ws.z.data());
}

double LpvDS::lyapunov_derivative(const Eigen::Ref<const Eigen::VectorXd>& x, LpvDsWorkspace& ws) const {
  ensure_workspace(ws);
  velocity(x, ws, ws.xdot);
  // ws.e = x - x* from the evaluation; 2 e' P f without a temporary.
  double v = 0.0;
  for (int i = 0; i < M_; ++i) {
    double s = 0.0;
    for (int j = 0; j < M_; ++j) s += p_.P(i, j) * ws.xdot[j];
    v += ws.e[i] * s;
  }
  return 2.0 * v;
}

double LpvDS::lyapunov(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  check_point(x, "lyapunov");
  double v = 0.0;
  for (int i = 0; i < M_; ++i) {
    const double ei = x[i] - p_.attractor[i];
    double s = 0.0;
    for (int j = 0; j < M_; ++j) s += p_.P(i, j) * (x[j] - p_.attractor[j]);
    v += ei * s;
  }
  return v;
}

Eigen::VectorXd LpvDS::posteriors(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  LpvDsWorkspace ws = create_workspace();
  Eigen::VectorXd gamma(K_);
  posteriors(x, ws, gamma);
  return gamma;
}

Eigen::VectorXd LpvDS::velocity(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  LpvDsWorkspace ws = create_workspace();
  Eigen::VectorXd xdot(M_);
  velocity(x, ws, xdot);
  return xdot;
}

double LpvDS::lyapunov_derivative(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  LpvDsWorkspace ws = create_workspace();
  return lyapunov_derivative(x, ws);
}

void LpvDS::posteriors_batch(const Eigen::Ref<const LpvPoints>& X, Eigen::Ref<LpvPoints> gamma) const {
  check_batch(X, gamma.rows(), gamma.cols(), K_, "posteriors_batch");
  LpvDsWorkspace ws = create_workspace();
  for (Eigen::Index n = 0; n < X.rows(); ++n) {
    // Rows of a row-major Ref are contiguous; consecutive rows are outerStride() apart.
    const double* x = X.data() + n * X.outerStride();
    double* g = gamma.data() + n * gamma.outerStride();
    evaluate_dispatch(x, g, nullptr, ws.e.data(), ws.z.data());
  }
}

void LpvDS::velocity_batch(const Eigen::Ref<const LpvPoints>& X, Eigen::Ref<LpvPoints> Xdot) const {
  check_batch(X, Xdot.rows(), Xdot.cols(), M_, "velocity_batch");
  LpvDsWorkspace ws = create_workspace();
  for (Eigen::Index n = 0; n < X.rows(); ++n) {
    const double* x = X.data() + n * X.outerStride();
    double* f = Xdot.data() + n * Xdot.outerStride();
    evaluate_dispatch(x, ws.gamma.data(), f, ws.e.data(), ws.z.data());
  }
}

LpvPoints LpvDS::posteriors_batch(const Eigen::Ref<const LpvPoints>& X) const {
  LpvPoints gamma(X.rows(), K_);
  posteriors_batch(X, gamma);
  return gamma;
}

LpvPoints LpvDS::velocity_batch(const Eigen::Ref<const LpvPoints>& X) const {
  LpvPoints Xdot(X.rows(), M_);
  velocity_batch(X, Xdot);
  return Xdot;
}

LpvPoints LpvDS::integrate(const Eigen::Ref<const Eigen::VectorXd>& x0, double dt, int max_steps, double tolerance,
                           const std::function<void()>& poll) const {
  const std::string tag = model_tag(p_.name) + " integrate";
  check_point(x0, "integrate");
  if (!std::isfinite(dt) || !(dt > 0.0)) throw std::invalid_argument(tag + ": dt is " + format_number(dt) + ", expected > 0");
  if (max_steps < 0)
    throw std::invalid_argument(tag + ": max_steps is " + std::to_string(max_steps) + ", expected >= 0");
  if (!std::isfinite(tolerance) || !(tolerance > 0.0))
    throw std::invalid_argument(tag + ": tolerance is " + format_number(tolerance) + ", expected > 0");
  const std::size_t row_bytes = sizeof(double) * static_cast<std::size_t>(M_);
  const std::size_t max_rows = kMaxRolloutBytes / row_bytes;
  if (static_cast<std::size_t>(max_steps) + 1 > max_rows)
    throw std::invalid_argument(tag + ": max_steps is " + std::to_string(max_steps) + ": its trajectory of up to " +
                                std::to_string(static_cast<std::size_t>(max_steps) + 1) + " x " + std::to_string(M_) +
                                " doubles would exceed the limit of " + std::to_string(kMaxRolloutBytes >> 20) +
                                " MiB (max_steps <= " + std::to_string(max_rows - 1) + " for M = " + std::to_string(M_) +
                                ")");
  LpvDsWorkspace ws = create_workspace();
  std::vector<double> path(x0.data(), x0.data() + M_);
  Eigen::VectorXd x = x0, f(M_);
  const double tol2 = tolerance * tolerance;
  auto next_poll = std::chrono::steady_clock::now() + std::chrono::milliseconds(kRolloutPollMilliseconds);
  for (int step = 0;; ++step) {
    if ((x - p_.attractor).squaredNorm() < tol2 || step == max_steps) break;
    if (poll && step % 64 == 63 && std::chrono::steady_clock::now() >= next_poll) {
      poll();
      next_poll = std::chrono::steady_clock::now() + std::chrono::milliseconds(kRolloutPollMilliseconds);
    }
    evaluate_dispatch(x.data(), ws.gamma.data(), f.data(), ws.e.data(), ws.z.data());
    x += dt * f;
    if (!x.allFinite()) {
      throw std::runtime_error(tag + ": the state is no longer finite after " + std::to_string(step + 1) +
                               " steps (dt = " + format_number(dt) + "); the DS diverges" +
                               (stable() ? "" : " (it is not certified stable: see stability_margins)"));
    }
    path.insert(path.end(), x.data(), x.data() + M_);
  }
  return Eigen::Map<const LpvPoints>(path.data(), static_cast<Eigen::Index>(path.size() / M_), M_);
}

}  // namespace dshumanoid
