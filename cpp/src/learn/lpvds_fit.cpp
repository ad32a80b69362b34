#include "dshumanoid/learn/lpvds_fit.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <sstream>
#include <stdexcept>

#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {

namespace {

constexpr int kAdmmIterations = 3000;   // ADMM start of the A-step: at most this many iterations,
constexpr double kAdmmTolerance = 1e-9;  // until primal and dual residuals are this small (relative)

[[noreturn]] void bad(const char* fn, const std::string& message) {
  throw std::invalid_argument(std::string(fn) + ": " + message);
}

void check_inputs(const char* fn, const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                  const Eigen::Ref<const Eigen::VectorXd>& attractor) {
  if (X.cols() < 1) bad(fn, "positions must have at least one column");
  if (Xdot.rows() != X.rows() || Xdot.cols() != X.cols()) {
    std::ostringstream os;
    os << "positions are " << X.rows() << " x " << X.cols() << " but velocities are " << Xdot.rows() << " x "
       << Xdot.cols();
    bad(fn, os.str());
  }
  if (X.rows() < 1) bad(fn, "need at least one point");
  if (attractor.size() != X.cols())
    bad(fn, "attractor has " + std::to_string(attractor.size()) + " entries, positions have M = " +
                std::to_string(X.cols()));
  const std::string prefix = std::string(fn) + ": ";
  require_finite(X, (prefix + "positions").c_str());
  require_finite(Xdot, (prefix + "velocities").c_str());
  require_finite(attractor, (prefix + "attractor").c_str());
}

const char* nlopt_status(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "SUCCESS";
    case nlopt::STOPVAL_REACHED: return "STOPVAL_REACHED";
    case nlopt::FTOL_REACHED: return "FTOL_REACHED";
    case nlopt::XTOL_REACHED: return "XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED: return "MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED: return "MAXTIME_REACHED";
    default: return "FAILURE";
  }
}

// Runs L-BFGS on f from x, keeping the best point seen. NLopt's L-BFGS can stop with a failed line
// search far from the optimum when started from a poor point; a restart from the best point (a
// fresh Hessian approximation) then continues, up to kRestarts times while it still improves.
template <typename F>
void minimise(F& f, std::vector<double>& x, int max_evaluations, double ftol_rel, int& evaluations,
              std::string& status) {
  constexpr int kRestarts = 5;
  constexpr unsigned kLbfgsMemory = 40;  // NLopt's default (10) needed ~3x the evaluations on LASA fits
  struct Context {
    F* f;
    int count = 0;
    double best = std::numeric_limits<double>::infinity();
    std::vector<double> best_x;
  } ctx{&f, 0, std::numeric_limits<double>::infinity(), x};
  auto trampoline = [](const std::vector<double>& v, std::vector<double>& g, void* data) -> double {
    auto* c = static_cast<Context*>(data);
    ++c->count;
    const double value = (*c->f)(v, g);
    if (value < c->best) {
      c->best = value;
      c->best_x = v;
    }
    return value;
  };
  for (int attempt = 0; attempt <= kRestarts && ctx.count < max_evaluations; ++attempt) {
    const double before = ctx.best;
    nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(x.size()));
    opt.set_min_objective(trampoline, &ctx);
    opt.set_ftol_rel(ftol_rel);
    opt.set_maxeval(max_evaluations - ctx.count);
    opt.set_vector_storage(kLbfgsMemory);
    double value = 0.0;
    bool stalled = false;
    try {
      status = nlopt_status(opt.optimize(x, value));
    } catch (const nlopt::roundoff_limited&) {
      status = "ROUNDOFF_LIMITED";  // the objective is flat to float64 where it stopped
      stalled = true;
    } catch (const std::runtime_error& e) {
      status = std::string("FAILURE: ") + e.what();
      stalled = true;
    }
    if (!ctx.best_x.empty()) x = ctx.best_x;
    if (!stalled || !(ctx.best < before - 1e-12 * std::abs(before))) break;
  }
  evaluations = ctx.count;
}

// Gram-reduced objective J = (tr(A S A') - 2 tr(A R') + c) / N over A = [A_0 .. A_K-1] (M x KM).
struct Gram {
  Eigen::MatrixXd S;  // (KM x KM) blocks S_kl = sum_i gamma_ik gamma_il x~_i x~_i'
  Eigen::MatrixXd R;  // (M x KM) blocks R_k = sum_i gamma_ik xdot_i x~_i'
  double c = 0.0;     // sum_i |xdot_i|^2
  double N = 1.0;
  double value(const Eigen::MatrixXd& A) const {
    return ((A * S).cwiseProduct(A).sum() - 2.0 * A.cwiseProduct(R).sum() + c) / N;
  }
  Eigen::MatrixXd gradient(const Eigen::MatrixXd& A) const { return 2.0 * (A * S - R) / N; }
};

Gram build_gram(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                const Eigen::Ref<const LpvPoints>& gamma, const Eigen::Ref<const Eigen::VectorXd>& attractor) {
  const Eigen::Index N = X.rows(), M = X.cols(), K = gamma.cols();
  Gram g;
  g.S = Eigen::MatrixXd::Zero(K * M, K * M);
  g.R = Eigen::MatrixXd::Zero(M, K * M);
  g.N = static_cast<double>(N);
  Eigen::VectorXd e(M), w(K * M);
  for (Eigen::Index i = 0; i < N; ++i) {
    e = X.row(i).transpose() - attractor;
    for (Eigen::Index k = 0; k < K; ++k) w.segment(k * M, M) = gamma(i, k) * e;  // gamma_ik x~_i
    g.S.selfadjointView<Eigen::Lower>().rankUpdate(w);
    g.R.noalias() += Xdot.row(i).transpose() * w.transpose();
    g.c += Xdot.row(i).squaredNorm();
  }
  const Eigen::MatrixXd full = g.S.selfadjointView<Eigen::Lower>();
  g.S = full;
  return g;
}

// Symmetric square root and inverse square root of an SPD matrix.
void sqrt_and_inverse(const Eigen::MatrixXd& P, Eigen::MatrixXd& T, Eigen::MatrixXd& Ti) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P);
  T = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  Ti = es.eigenvectors() * es.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
}

// (S_k skew, L_k lower) <-> parameter vector; symmetric components have no S_k entries.
struct Parametrisation {
  int M = 0, K = 0;
  std::vector<bool> symmetric;
  std::vector<int> offset;  // first parameter of component k
  int size = 0;
  Eigen::MatrixXd T, Ti, Pinv;
  double eps = 0.0;

  int skew_count(int k) const { return symmetric[k] ? 0 : M * (M - 1) / 2; }

  void decode(const double* x, int k, Eigen::MatrixXd& S, Eigen::MatrixXd& L) const {
    S.setZero(M, M);
    L.setZero(M, M);
    const double* p = x + offset[k];
    if (!symmetric[k])
      for (int a = 0; a < M; ++a)
        for (int b = 0; b < a; ++b) {
          S(a, b) = *p;
          S(b, a) = -*p;
          ++p;
        }
    for (int a = 0; a < M; ++a)
      for (int b = 0; b <= a; ++b) L(a, b) = *p++;
  }
};

// Projection onto the feasible set in B coordinates (Frobenius): the skew part stays (0 for a
// symmetric component), the symmetric part Y is clipped so that Y + shift <= 0 (eigenvalues).
void project_feasible(const Eigen::MatrixXd& X, const Eigen::MatrixXd& shift, bool symmetric, Eigen::MatrixXd& out) {
  const Eigen::MatrixXd Y = 0.5 * (X + X.transpose()) + shift;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Y);
  out = es.eigenvectors() * es.eigenvalues().cwiseMin(0.0).asDiagonal() * es.eigenvectors().transpose() - shift;
  out = 0.5 * (out + out.transpose()).eval();
  if (!symmetric) out += 0.5 * (X - X.transpose());
}

// ADMM (Boyd et al. 2011, "Distributed optimization and statistical learning via the alternating
// direction method of multipliers", sec. 5) on min J(B) s.t. B_k feasible, in B coordinates where
// the Hessian is the Kronecker product (T S T) (x) P^-1: the B-update is a diagonal solve in the
// eigenbases of both factors (any rho, no refactorisation), the Z-update the projection above.
// Returns the feasible Z = [B_0 .. B_K-1] (M x KM): the start of the L-BFGS polish.
Eigen::MatrixXd admm_feasible_start(const Gram& gram, const Parametrisation& par, const Eigen::MatrixXd& shift,
                                    int max_iterations, double tolerance) {
  const int M = par.M, K = par.K, n = K * M;
  Eigen::MatrixXd Tbig = Eigen::MatrixXd::Zero(n, n);
  for (int k = 0; k < K; ++k) Tbig.block(k * M, k * M, M, M) = par.T;
  const Eigen::MatrixXd St = Tbig * gram.S * Tbig;
  Eigen::MatrixXd RB(M, n);  // blocks T^-1 R_k T
  for (int k = 0; k < K; ++k) RB.middleCols(k * M, M) = par.Ti * gram.R.middleCols(k * M, M) * par.T;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eS(0.5 * (St + St.transpose())), eP(par.Pinv);
  const Eigen::MatrixXd& Q = eS.eigenvectors();
  const Eigen::MatrixXd& W = eP.eigenvectors();
  const Eigen::VectorXd lambda = eS.eigenvalues().cwiseMax(0.0), omega = eP.eigenvalues();
  const double h = 2.0 / gram.N;
  Eigen::MatrixXd curvature = h * omega * lambda.transpose();  // (M x n) Hessian eigenvalues
  double rho = std::max(curvature.mean(), 1e-300);
  Eigen::MatrixXd B(M, n), Z = Eigen::MatrixXd::Zero(M, n), U = Eigen::MatrixXd::Zero(M, n), Zold(M, n), blk(M, M);
  const double scale = std::max(RB.norm() * h, 1e-300);
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::MatrixXd rhs = h * RB + rho * (Z - U);
    Eigen::MatrixXd Y = W.transpose() * rhs * Q;
    Y.array() /= (curvature.array() + rho);
    B.noalias() = W * Y * Q.transpose();
    Zold = Z;
    for (int k = 0; k < K; ++k) {
      project_feasible(B.middleCols(k * M, M) + U.middleCols(k * M, M), shift, par.symmetric[k], blk);
      Z.middleCols(k * M, M) = blk;
    }
    U += B - Z;
    // Relative residuals; rho rebalanced when one is 10x the other (Boyd et al. sec. 3.4.1).
    const double primal = (B - Z).norm() / std::max(1.0, Z.norm()), dual = rho * (Z - Zold).norm() / scale;
    if (primal <= tolerance && dual <= tolerance) break;
    if (primal > 10 * dual) {
      rho *= 2;
      U /= 2;
    } else if (dual > 10 * primal) {
      rho /= 2;
      U *= 2;
    }
  }
  return Z;
}

}  // namespace

double lpv_velocity_objective(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                              const Eigen::Ref<const LpvPoints>& gamma,
                              const Eigen::Ref<const Eigen::VectorXd>& attractor, const std::vector<Eigen::MatrixXd>& A) {
  check_inputs("lpv_velocity_objective", X, Xdot, attractor);
  const Eigen::Index N = X.rows(), M = X.cols(), K = gamma.cols();
  if (gamma.rows() != N || static_cast<Eigen::Index>(A.size()) != K)
    bad("lpv_velocity_objective", "gamma must be N x K and A hold K matrices");
  double J = 0.0;
  for (Eigen::Index i = 0; i < N; ++i) {
    const Eigen::VectorXd e = X.row(i).transpose() - attractor;
    Eigen::VectorXd f = Eigen::VectorXd::Zero(M);
    for (Eigen::Index k = 0; k < K; ++k) f += gamma(i, k) * (A[k] * e);
    J += (Xdot.row(i).transpose() - f).squaredNorm();
  }
  return J / static_cast<double>(N);
}

LpvFitResult fit_lpv_dynamics(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                              const Eigen::Ref<const LpvPoints>& gamma,
                              const Eigen::Ref<const Eigen::VectorXd>& attractor, const Eigen::MatrixXd& P_in,
                              const LpvFitSettings& settings) {
  const char* fn = "fit_lpv_dynamics";
  check_inputs(fn, X, Xdot, attractor);
  const int M = static_cast<int>(X.cols()), K = static_cast<int>(gamma.cols());
  if (gamma.rows() != X.rows() || K < 1)
    bad(fn, "gamma must be N x K with N = " + std::to_string(X.rows()) + " rows and K >= 1, got " +
                std::to_string(gamma.rows()) + " x " + std::to_string(gamma.cols()));
  require_finite(gamma, "fit_lpv_dynamics: gamma");
  if (!(settings.eps > 0) || !std::isfinite(settings.eps)) bad(fn, "eps must be > 0, got " + std::to_string(settings.eps));
  if (settings.max_evaluations < 1) bad(fn, "max_evaluations must be >= 1");
  Eigen::MatrixXd P = P_in.size() == 0 ? Eigen::MatrixXd::Identity(M, M) : P_in;
  if (P.rows() != M || P.cols() != M)
    bad(fn, "P must be " + std::to_string(M) + " x " + std::to_string(M) + " (or empty for the identity)");
  require_finite(P, "fit_lpv_dynamics: P");
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-9 * P.cwiseAbs().maxCoeff()) bad(fn, "P is not symmetric");
  P = 0.5 * (P + P.transpose()).eval();
  if (Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().minCoeff() <= 0)
    bad(fn, "P is not positive definite");

  Parametrisation par;
  par.M = M;
  par.K = K;
  par.eps = settings.eps;
  par.symmetric.assign(K, false);
  for (int k : settings.symmetric_components) {
    if (k < 0 || k >= K) bad(fn, "symmetric_components holds " + std::to_string(k) + ", not in 0.." + std::to_string(K - 1));
    par.symmetric[k] = true;
  }
  for (int k = 0; k < K; ++k) {
    par.offset.push_back(par.size);
    par.size += par.skew_count(k) + M * (M + 1) / 2;
  }
  sqrt_and_inverse(P, par.T, par.Ti);
  par.Pinv = P.inverse();

  const Gram gram = build_gram(X, Xdot, gamma, attractor);
  // The optimiser minimises J + rho sum |A_k|_F^2 with rho = 1e-7 x the mean diagonal of S / N: A_k
  // directions the data never excite (e.g. across a straight-line demonstration) then stay small
  // instead of drifting to stiff values the flat objective does not see. J changes by ~1e-7.
  Gram fit_gram = gram;
  fit_gram.S.diagonal().array() += 1e-7 * std::max(gram.S.diagonal().mean(), 1e-300);
  LpvFitResult result;
  // Unconstrained least squares: A S = R (ridge for components with no weight).
  const Eigen::MatrixXd A_ls = fit_gram.S.ldlt().solve(gram.R.transpose()).transpose();
  result.least_squares_objective = gram.value(A_ls);

  // Start: the ADMM solution (feasible), split into skew and symmetric parts; the symmetric
  // remainder factored (L L' = PSD remainder + a small floor) for the L-BFGS polish.
  const Eigen::MatrixXd shift = 0.5 * par.eps * par.Pinv;
  const Eigen::MatrixXd B0 = admm_feasible_start(fit_gram, par, shift, kAdmmIterations, kAdmmTolerance);
  std::vector<double> x(par.size, 0.0);
  for (int k = 0; k < K; ++k) {
    const Eigen::MatrixXd B = B0.middleCols(k * M, M);
    const Eigen::MatrixXd skew = 0.5 * (B - B.transpose());
    const Eigen::MatrixXd rest = -(0.5 * (B + B.transpose()) + shift);  // = L L' (PSD after the projection)
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(rest);
    const double floor = 1e-9 * std::max(1e-12, es.eigenvalues().cwiseAbs().maxCoeff());
    const Eigen::MatrixXd psd = es.eigenvectors() * es.eigenvalues().cwiseMax(floor).asDiagonal() *
                                es.eigenvectors().transpose();
    const Eigen::MatrixXd L = Eigen::LLT<Eigen::MatrixXd>(0.5 * (psd + psd.transpose())).matrixL();
    double* p = x.data() + par.offset[k];
    if (!par.symmetric[k])
      for (int a = 0; a < M; ++a)
        for (int b = 0; b < a; ++b) *p++ = skew(a, b);
    for (int a = 0; a < M; ++a)
      for (int b = 0; b <= a; ++b) *p++ = L(a, b);
  }

  // Buffers reused by every evaluation (the objective runs thousands of times; no allocation inside).
  Eigen::MatrixXd A(M, K * M), AS(M, K * M), G(M, K * M), B(M, M), tmp(M, M), GB(M, M), GL(M, M);
  std::vector<Eigen::MatrixXd> Ss(K), Ls(K);
  auto assemble = [&](const std::vector<double>& v) {
    for (int k = 0; k < K; ++k) {
      par.decode(v.data(), k, Ss[k], Ls[k]);
      B = Ss[k] - shift;
      B.noalias() -= Ls[k] * Ls[k].transpose();
      tmp.noalias() = B * par.T;
      A.middleCols(k * M, M).noalias() = par.Ti * tmp;
    }
    AS.noalias() = A * fit_gram.S;
  };
  auto objective = [&](const std::vector<double>& v, std::vector<double>& grad) {
    assemble(v);
    if (!grad.empty()) {
      G = (2.0 / fit_gram.N) * (AS - fit_gram.R);
      for (int k = 0; k < K; ++k) {
        // dA = T^-1 dB T  =>  dJ/dB = T^-1 G_A T (T symmetric); dB = dS - dL L' - L dL'.
        tmp.noalias() = G.middleCols(k * M, M) * par.T;
        GB.noalias() = par.Ti * tmp;
        tmp = GB + GB.transpose();
        GL.noalias() = -tmp * Ls[k];
        double* g = grad.data() + par.offset[k];
        if (!par.symmetric[k])
          for (int a = 0; a < M; ++a)
            for (int b = 0; b < a; ++b) *g++ = GB(a, b) - GB(b, a);
        for (int a = 0; a < M; ++a)
          for (int b = 0; b <= a; ++b) *g++ = GL(a, b);
      }
    }
    return (AS.cwiseProduct(A).sum() - 2.0 * A.cwiseProduct(fit_gram.R).sum() + fit_gram.c) / fit_gram.N;
  };
  // The optimiser sees J / mean |xdot|^2, of order 1 whatever the units.
  const double unit = gram.c > 0 ? gram.c / gram.N : 1.0;
  auto scaled = [&](const std::vector<double>& v, std::vector<double>& grad) {
    const double J = objective(v, grad);
    for (double& g : grad) g /= unit;
    return J / unit;
  };
  std::vector<double> none;
  result.initial_objective = objective(x, none);
  minimise(scaled, x, settings.max_evaluations, settings.relative_tolerance, result.evaluations, result.status);
  assemble(x);
  result.objective = gram.value(A);
  result.margins.resize(K);
  for (int k = 0; k < K; ++k) {
    result.A.push_back(A.middleCols(k * M, M));
    result.margins(k) = max_symmetric_eigenvalue(result.A[k].transpose() * P + P * result.A[k]);
  }
  return result;
}

LyapunovFitResult estimate_lyapunov_matrix(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                                           const Eigen::Ref<const Eigen::VectorXd>& attractor,
                                           const LyapunovFitSettings& settings) {
  const char* fn = "estimate_lyapunov_matrix";
  check_inputs(fn, X, Xdot, attractor);
  if (!(settings.negative_weight >= 0)) bad(fn, "negative_weight must be >= 0");
  if (!(settings.conditioning > 0) || !(settings.conditioning < 1)) bad(fn, "conditioning must be in (0, 1)");
  if (settings.max_evaluations < 1) bad(fn, "max_evaluations must be >= 1");
  const int M = static_cast<int>(X.cols());
  // Unit offsets and unit velocities: psi only depends on directions.
  std::vector<Eigen::VectorXd> E, V;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const Eigen::VectorXd e = X.row(i).transpose() - attractor;
    const Eigen::VectorXd v = Xdot.row(i).transpose();
    if (e.norm() <= 1e-12 * (1.0 + attractor.norm()) || v.norm() == 0.0) continue;
    E.push_back(e.normalized());
    V.push_back(v.normalized());
  }
  if (E.empty()) bad(fn, "every point is at the attractor or has zero velocity");
  const double w = settings.negative_weight, r = settings.conditioning;
  auto build_P = [&](const Eigen::MatrixXd& L) {
    Eigen::MatrixXd P = L * L.transpose();
    P.diagonal().array() += r * L.squaredNorm() / M;
    return P;
  };
  auto decode = [&](const std::vector<double>& v) {
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(M, M);
    int p = 0;
    for (int a = 0; a < M; ++a)
      for (int b = 0; b <= a; ++b) L(a, b) = v[p++];
    return L;
  };
  int violating = 0;
  auto cost = [&](const Eigen::MatrixXd& P, Eigen::MatrixXd* G) {
    double J = 0.0;
    violating = 0;
    if (G) G->setZero(M, M);
    for (size_t i = 0; i < E.size(); ++i) {
      const Eigen::VectorXd Pe = P * E[i];
      const double g = Pe.norm();
      const double a = Pe.dot(V[i]);
      const double psi = a / g;
      const double weight = psi > 0 ? 1.0 : -w;
      violating += psi > 0;
      J += weight * psi * psi;
      if (G) {
        // d psi / dP = (V E') / g - a / g^3 (P E E')   (general-matrix gradient)
        *G += (2.0 * weight * psi) * ((V[i] * E[i].transpose()) / g - (a / (g * g * g)) * (Pe * E[i].transpose()));
      }
    }
    return J / static_cast<double>(E.size());
  };
  auto objective = [&](const std::vector<double>& v, std::vector<double>& grad) {
    const Eigen::MatrixXd L = decode(v);
    Eigen::MatrixXd G;
    const double J = cost(build_P(L), grad.empty() ? nullptr : &G);
    if (!grad.empty()) {
      G /= static_cast<double>(E.size());
      const Eigen::MatrixXd GL = (G + G.transpose()) * L + (2.0 * r / M) * G.trace() * L;
      int p = 0;
      for (int a = 0; a < M; ++a)
        for (int b = 0; b <= a; ++b) grad[p++] = GL(a, b);
    }
    return J;
  };
  LyapunovFitResult result;
  std::vector<double> x(M * (M + 1) / 2, 0.0);
  {
    int p = 0;
    for (int a = 0; a < M; ++a)
      for (int b = 0; b <= a; ++b) x[p++] = a == b ? 1.0 : 0.0;
  }
  std::vector<double> none;
  result.objective_identity = objective(x, none);
  minimise(objective, x, settings.max_evaluations, settings.relative_tolerance, result.evaluations, result.status);
  Eigen::MatrixXd P = build_P(decode(x));
  P = 0.5 * (P + P.transpose()).eval();
  P /= Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().maxCoeff();
  result.objective = cost(P, nullptr);
  result.violating_fraction = static_cast<double>(violating) / static_cast<double>(E.size());
  result.P = P;
  return result;
}

}  // namespace dshumanoid
