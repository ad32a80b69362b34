#pragma once
// Linear parameter varying dynamical system (LPV-DS), paper eq. 19-20 (Figueroa & Billard 2018):
//
//   x_dot = f(x) = sum_k gamma_k(x) (A_k x + b_k),   b_k = -A_k x*,   k = 0..K-1 (0-based here)
//   gamma_k(x)   = pi_k N(x; mu_k, Sigma_k) / sum_j pi_j N(x; mu_j, Sigma_j)
//
// for a state of any dimension M >= 1. With b_k = -A_k x*, f(x) = sum_k gamma_k(x) A_k (x - x*),
// which is how it is evaluated (f(x*) is exactly 0).
//
// Stability (Proposition 2, eq. 20): V(x) = (x - x*)' P (x - x*) is a Lyapunov function when
// A_k' P + P A_k is negative definite for every k (then dV/dt = 2 (x - x*)' P f(x) < 0 for x != x*,
// because the gammas are a convex combination). The "stability margin" of component k is the largest
// eigenvalue of A_k' P + P A_k; the model is certified stable when every margin is < 0.
//
// The posteriors are computed in log space: log(pi_k N_k(x)) = log pi_k - 1/2 log det Sigma_k
// - M/2 log(2 pi) - 1/2 |L_k^-1 (x - mu_k)|^2 with the Cholesky factor Sigma_k = L_k L_k' and the
// log-determinants precomputed at construction, then normalised with log-sum-exp. Far from all the
// data (where every N_k underflows to 0 in double) the gammas stay finite and sum to 1: the
// component with the smallest (log-prior-weighted) Mahalanobis distance takes over.
//
// Model/workspace split as in the rest of the library: an LpvDS is immutable after construction and
// may be shared between threads; the single-point calls that take an LpvDsWorkspace do not allocate.

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace dshumanoid {

/// Points stored as rows: N x M row-major (NumPy's (N, M) C-ordered layout).
using LpvPoints = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Raw parameters of an LPV-DS; validated by the LpvDS constructor.
struct LpvDsParameters {
  std::string name;                    // free text, used in error messages
  Eigen::VectorXd priors;              // pi (K): > 0, sum 1 within 1e-6
  Eigen::MatrixXd mu;                  // Gaussian means (M x K), column k = mu_k
  std::vector<Eigen::MatrixXd> sigma;  // K covariances (M x M), symmetric positive definite
  std::vector<Eigen::MatrixXd> A;      // K system matrices (M x M)
  Eigen::VectorXd attractor;           // x* (M)
  Eigen::MatrixXd P;                   // Lyapunov matrix (M x M), SPD; empty (0 x 0) = identity

  // ---- metadata carried with the model (not used by the DS itself)
  LpvPoints starts;          // demonstration start points (n x M, may be 0 rows), ds-opt's x0_all
  double prior_scale = 1.0;  // sum of the priors as stored in the original file (they are normalised
                             // on load; gamma_k does not change when all pi_k are scaled alike)
  double dt = 0.0;           // sample time of the demonstrations [s] (ds-opt's dt); 0 = unknown
};

/// Scratch memory of one caller for the single-point calls (create with LpvDS::create_workspace).
struct LpvDsWorkspace {
  Eigen::VectorXd e;      // x - x* (M)
  Eigen::VectorXd z;      // whitened offset L_k^-1 (x - mu_k) (M)
  Eigen::VectorXd gamma;  // posteriors of the last call (K)
  Eigen::VectorXd xdot;   // scratch velocity (M), used by lyapunov_derivative
  void resize(int M, int K);
};

class LpvDS {
 public:
  static constexpr double kPriorSumTolerance = 1e-6;      // |sum pi_k - 1|
  static constexpr double kSymmetryTolerance = 1e-9;      // |S - S'| <= tol * max|S| for Sigma_k, P

  /// Validates sizes, finiteness, Sigma_k and P symmetric positive definite, priors > 0 summing to
  /// 1, prior_scale > 0, dt >= 0, starts (n x M) finite; computes the stability margins. With
  /// check_stability (the default) a component whose A_k' P + P A_k is not negative definite
  /// throws std::invalid_argument naming the component index and its largest eigenvalue; pass
  /// check_stability = false to accept such a (then uncertified) DS.
  explicit LpvDS(LpvDsParameters parameters, bool check_stability = true);

  // ---- parameters
  int M() const { return M_; }
  int K() const { return K_; }
  const LpvDsParameters& parameters() const { return p_; }
  const std::string& name() const { return p_.name; }
  const Eigen::VectorXd& priors() const { return p_.priors; }
  const Eigen::MatrixXd& mu() const { return p_.mu; }
  const std::vector<Eigen::MatrixXd>& sigma() const { return p_.sigma; }
  const std::vector<Eigen::MatrixXd>& A() const { return p_.A; }
  /// b_k = -A_k x*, column k (M x K).
  const Eigen::MatrixXd& b() const { return b_; }
  const Eigen::VectorXd& attractor() const { return p_.attractor; }
  const Eigen::MatrixXd& P() const { return p_.P; }
  const LpvPoints& starts() const { return p_.starts; }
  double prior_scale() const { return p_.prior_scale; }
  double dt() const { return p_.dt; }

  // ---- stability
  /// Largest eigenvalue of A_k' P + P A_k for each component (K); all < 0 <=> certified stable.
  const Eigen::VectorXd& stability_margins() const { return margins_; }
  bool stable() const { return margins_.maxCoeff() < 0.0; }

  LpvDsWorkspace create_workspace() const;

  // ---- single point, no allocation (throws std::invalid_argument for a wrong size or NaN/Inf x).
  // A workspace made for other sizes is resized on first use (that call allocates).
  /// gamma (K) = posteriors at x (M).
  void posteriors(const Eigen::Ref<const Eigen::VectorXd>& x, LpvDsWorkspace& ws,
                  Eigen::Ref<Eigen::VectorXd> gamma) const;
  /// xdot (M) = f(x); ws.gamma holds the posteriors at x afterwards, ws.e = x - x*. xdot may alias x.
  void velocity(const Eigen::Ref<const Eigen::VectorXd>& x, LpvDsWorkspace& ws,
                Eigen::Ref<Eigen::VectorXd> xdot) const;
  /// dV/dt = 2 (x - x*)' P f(x) along the flow.
  double lyapunov_derivative(const Eigen::Ref<const Eigen::VectorXd>& x, LpvDsWorkspace& ws) const;
  /// V(x) = (x - x*)' P (x - x*).
  double lyapunov(const Eigen::Ref<const Eigen::VectorXd>& x) const;

  // ---- allocating conveniences
  Eigen::VectorXd posteriors(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  Eigen::VectorXd velocity(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  double lyapunov_derivative(const Eigen::Ref<const Eigen::VectorXd>& x) const;

  // ---- batches: one point per row; the whole batch is validated before anything is written
  /// X (N x M) -> gamma (N x K).
  void posteriors_batch(const Eigen::Ref<const LpvPoints>& X, Eigen::Ref<LpvPoints> gamma) const;
  /// X (N x M) -> Xdot (N x M).
  void velocity_batch(const Eigen::Ref<const LpvPoints>& X, Eigen::Ref<LpvPoints> Xdot) const;
  LpvPoints posteriors_batch(const Eigen::Ref<const LpvPoints>& X) const;
  LpvPoints velocity_batch(const Eigen::Ref<const LpvPoints>& X) const;

  /// Largest trajectory integrate() may return: (max_steps + 1) x M doubles at most this many
  /// bytes (256 MiB; while it grows, the trajectory can hold up to 3x that).
  static constexpr std::size_t kMaxRolloutBytes = std::size_t{256} << 20;
  /// integrate() calls its poll about this often [ms] (the clock is read every 64 steps).
  static constexpr int kRolloutPollMilliseconds = 20;

  /// Explicit-Euler rollout x_{n+1} = x_n + dt f(x_n) from x0 (M). Returns the trajectory (n x M)
  /// including x0; stops at the first state with |x - x*| < tolerance (that state is the last row)
  /// or after max_steps steps (max_steps + 1 rows). dt > 0, 0 <= max_steps with (max_steps + 1)
  /// M 8 bytes <= kMaxRolloutBytes, tolerance > 0 (std::invalid_argument naming the value).
  /// std::runtime_error when the state leaves the doubles (a diverging, unchecked DS).
  /// poll, when given, runs about every kRolloutPollMilliseconds (e.g. to check for Ctrl-C); an
  /// exception it throws ends the rollout and propagates.
  LpvPoints integrate(const Eigen::Ref<const Eigen::VectorXd>& x0, double dt, int max_steps, double tolerance,
                      const std::function<void()>& poll = {}) const;

 private:
  // Writes gamma (K) and, when xdot != nullptr, f(x) (M) for one finite point x (M).
  template <int kM>
  void evaluate(const double* x, double* gamma, double* xdot, double* e, double* z) const;
  void evaluate_dispatch(const double* x, double* gamma, double* xdot, double* e, double* z) const;
  void ensure_workspace(LpvDsWorkspace& ws) const;  // resizes (allocates) a workspace of other sizes
  void check_point(const Eigen::Ref<const Eigen::VectorXd>& x, const char* what) const;
  void check_batch(const Eigen::Ref<const LpvPoints>& X, Eigen::Index out_rows, Eigen::Index out_cols,
                   Eigen::Index expected_cols, const char* what) const;

  LpvDsParameters p_;
  int M_ = 0;
  int K_ = 0;
  Eigen::MatrixXd b_;           // (M x K)
  Eigen::VectorXd margins_;     // (K)
  // Packed for the hot loop, component k at offset k * M * M (row-major M x M blocks):
  std::vector<double> chol_;        // lower Cholesky factors L_k (upper parts zero)
  std::vector<double> chol_inv_diag_;  // 1 / (L_k)_ii, (K * M)
  std::vector<double> A_rows_;      // A_k row-major
  std::vector<double> mu_;          // mu_k contiguous (K * M)
  std::vector<double> log_weight_;  // log pi_k - 1/2 log det Sigma_k - M/2 log(2 pi) (K)
};

}  // namespace dshumanoid
