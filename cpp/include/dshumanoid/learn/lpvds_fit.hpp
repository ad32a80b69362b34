#pragma once
// Stability-constrained estimation of the LPV-DS dynamics (paper eq. 19-20; Figueroa & Billard,
// CoRL 2018, eq. 11): given the GMM posteriors gamma_k(x_i) of the demonstrations,
//
//   min_{A_k}  J = 1/N sum_i |xdot_i - sum_k gamma_k(x_i) A_k (x_i - x*)|^2     (b_k = -A_k x*)
//   s.t.       A_k' P + P A_k <= -eps I,  k = 0..K-1.
//
// The constraint is built into the parametrisation, so every iterate satisfies it to float64
// rounding (no SDP solver needed): with T = P^(1/2),
//
//   A_k = T^-1 B_k T,   B_k = S_k - L_k L_k' - (eps / 2) P^-1,   S_k skew, L_k lower triangular,
//
// gives A_k' P + P A_k = T (B_k + B_k') T = -2 T L_k L_k' T - eps I <= -eps I, and every A_k that
// satisfies the constraint has such a (S_k, L_k) (Cholesky of the PSD remainder), so nothing is
// lost. The objective is the Gram-reduced quadratic J = tr(A S A') - 2 tr(A R') + c with
// A = [A_0 .. A_K-1] (M x KM), built once in O(N K^2 M^2). ADMM in the B coordinates (exact
// projection onto the feasible set, a diagonal solve in the Kronecker eigenbases of the Hessian)
// gives a feasible start; NLopt's L-BFGS then polishes it over (S_k, L_k). A ridge of 1e-7 x the
// mean diagonal of S keeps the A_k directions the data never excite small.
//
// The Lyapunov matrix P is the identity or estimated first (estimate_lyapunov_matrix) with the
// control-Lyapunov objective of Khansari-Zadeh & Billard 2014 (RAS, "Learning control Lyapunov
// function to ensure stability of dynamical system-based robot reaching motions", eq. 18):
//   min_P  sum_i [psi_i > 0] psi_i^2 - w sum_i [psi_i < 0] psi_i^2,
//   psi_i = (P x~_i)' xdot_i / (|P x~_i| |xdot_i|),  x~ = x - x*,
// over P = L L' + r (|L|_F^2 / M) I (r keeps P well conditioned), normalised to max eigenvalue 1.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dshumanoid/ds/lpv_ds.hpp"

namespace dshumanoid {

struct LpvFitSettings {
  double eps = 1e-3;                  // A_k' P + P A_k <= -eps I (ds-opt's value) [1/s], > 0
  int max_evaluations = 4000;         // NLopt objective evaluations, >= 1
  double relative_tolerance = 1e-10;  // NLopt ftol_rel
  std::vector<int> symmetric_components;  // components constrained to a symmetric T A_k T^-1 (S_k = 0)
};

struct LpvFitResult {
  std::vector<Eigen::MatrixXd> A;  // K system matrices (M x M)
  Eigen::VectorXd margins;         // (K) largest eigenvalue of A_k' P + P A_k (<= -eps)
  double objective = 0.0;          // J at the solution [unit^2/s^2]
  double least_squares_objective = 0.0;  // J of the unconstrained least-squares A (a lower bound)
  double initial_objective = 0.0;  // J at the projected start
  int evaluations = 0;
  std::string status;              // NLopt's result, e.g. "FTOL_REACHED"
};

/// X, Xdot (N x M) demonstrations, gamma (N x K) posteriors, attractor (M), P (M x M SPD, or
/// 0 x 0 for the identity). Throws std::invalid_argument naming the field and row/index for wrong
/// sizes, non-finite values, a P that is not symmetric positive definite, or bad settings.
LpvFitResult fit_lpv_dynamics(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                              const Eigen::Ref<const LpvPoints>& gamma,
                              const Eigen::Ref<const Eigen::VectorXd>& attractor, const Eigen::MatrixXd& P,
                              const LpvFitSettings& settings = {});

/// J for given A_k (the objective fit_lpv_dynamics minimises), for checks against other solvers.
double lpv_velocity_objective(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                              const Eigen::Ref<const LpvPoints>& gamma,
                              const Eigen::Ref<const Eigen::VectorXd>& attractor, const std::vector<Eigen::MatrixXd>& A);

struct LyapunovFitSettings {
  double negative_weight = 1e-6;   // w: reward for psi < 0 (small: it must not outweigh violations)
  double conditioning = 0.02;      // r: P >= r |L|_F^2 / M I
  int max_evaluations = 2000;
  double relative_tolerance = 1e-10;
};

struct LyapunovFitResult {
  Eigen::MatrixXd P;               // (M x M) SPD, max eigenvalue 1
  double objective = 0.0;          // at the solution (identity start: objective_identity)
  double objective_identity = 0.0;  // at P = I
  double violating_fraction = 0.0;  // fraction of points with psi > 0 at the solution
  int evaluations = 0;
  std::string status;
};

/// Points with x = x* or xdot = 0 are ignored. Same errors as fit_lpv_dynamics.
LyapunovFitResult estimate_lyapunov_matrix(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                                           const Eigen::Ref<const Eigen::VectorXd>& attractor,
                                           const LyapunovFitSettings& settings = {});

}  // namespace dshumanoid
