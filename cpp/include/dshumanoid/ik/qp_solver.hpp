#pragma once
// Dense strictly convex QP with equalities, general inequalities and variable bounds, solved by
// the dual active-set method of Goldfarb & Idnani (Math. Programming 27, 1983), written from the paper:
//   min 1/2 x' H x + g' x   s.t.   A x = b (m rows),   C x >= d (p rows),   lower <= x <= upper
// (+-inf disables a bound).
// Why this method: it needs no feasible starting point (it starts at the unconstrained
// minimum), detects infeasibility, and bounds cost O(n) each since their normals are unit
// vectors. Before it, a primal-dual pass guesses the bound set (the warm start's, else none,
// then block principal pivoting, Judice & Pires 1994) and solves each guess in range-space form
// on the one Cholesky factor of H (a guess costs a gather and a small Cholesky), accepting the
// result only when the KKT conditions hold, so it is exact; the dual method is the fallback
// (cycling, degenerate sets: 1 of 60 cold IK QPs). The guess pass ignores the inequality rows:
// its result stands when they all hold there (then it is the minimiser with them too), else the
// dual method solves the whole problem. Measured times: docs/benchmarks.md.
// An H that is only positive definite on the null space of A is solved as H + rho A'A (the
// same minimiser on A x = b; rho tried at 1, 1e3, 1e6 times |H| / |A|^2).
// All memory lives in QpWorkspace; solve() allocates nothing.

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <vector>

namespace dshumanoid {

/// Optimal: x is the minimiser (finite). Infeasible: the constraints cannot all hold (an
/// inconsistent or linearly dependent set). MaxIterations: the dual method did not finish.
/// NotConvex: H is not positive definite on the null space of A to working precision (a
/// Cholesky pivot at most 1e-14 of its diagonal entry, also with H + rho A'A).
/// NumericalError: the result overflowed (not finite), e.g. an H tiny against g.
/// On any status but Optimal, x is NaN, `active` is empty and `objective` is +inf (Infeasible)
/// or NaN (the others): never a number that looks like a solution.
enum class QpStatus { Optimal, Infeasible, MaxIterations, NotConvex, NumericalError };

const char* to_string(QpStatus status);

class QpWorkspace {
 public:
  /// n variables, at most m_max equality rows and p_max inequality rows.
  QpWorkspace(int n, int m_max, int p_max = 0);
  int n() const { return n_; }
  int m_max() const { return m_max_; }
  int p_max() const { return p_max_; }

  // Active constraints after a solve: equality rows are 0..m-1, the lower bound of variable i
  // is m + 2 i and its upper bound m + 2 i + 1, inequality row j is m + 2 n + j.
  std::vector<int> active;
  Eigen::VectorXd multipliers;  // of the active constraints, same order (>= 0 for bounds)
  int iterations = 0;
  double objective = 0.0;
  bool solved_by_guess = false;  // the primal-dual pass (from the warm start, or no bound) solved it

 private:
  friend QpStatus solve_qp_impl(const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                QpWorkspace&, Eigen::Ref<Eigen::VectorXd>, const std::vector<int>*, bool);
  friend QpStatus solve_qp_ordered(const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::MatrixXd>&,
                                   const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::MatrixXd>&,
                                   const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                   const Eigen::Ref<const Eigen::VectorXd>&, QpWorkspace&, Eigen::Ref<Eigen::VectorXd>,
                                   const std::vector<int>*);
  friend bool solve_with_bound_guess(const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                     const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                     const Eigen::Ref<const Eigen::VectorXd>&, QpWorkspace&, Eigen::Ref<Eigen::VectorXd>,
                                     const std::vector<int>*);
  int n_, m_max_, p_max_;
  // the problem with its variables reordered (fewest equality rows first): order_[new] = old;
  // H is not copied (the Cholesky gathers it)
  std::vector<int> row_count_, order_, position_, bucket_, warm_o_;
  Eigen::MatrixXd A_o_, C_o_;
  Eigen::VectorXd g_o_, lower_o_, upper_o_, x_o_;
  Eigen::MatrixXd L_;  // H = L L' (lower triangle), shared by both passes
  Eigen::MatrixXd U_;  // L' (upper triangle) for the column-oriented back solves of the guesses
  Eigen::MatrixXd H_aug_;  // H + rho A'A when H is positive definite only on the null space of A
  // bound guesses (range space): Y_eq = L^-1 A' (n x m), S_eq = Y_eq'Y_eq factored, columns i of
  // K (reduced inverse Hessian) and T (S^-1 Y_eq' L^-1 e_i) filled on demand, G = K_WW factored,
  // u0 = L^-1 g, x_e = equality-only minimum, nu = bound multipliers
  Eigen::MatrixXd Y_eq_, S_eq_, K_, T_, G_;
  Eigen::VectorXd u0_, x_e_, v_, nu_, lambda_;
  std::vector<signed char> bound_state_;  // -1 fixed at lower, +1 at upper, 0 free
  std::vector<signed char> k_ready_;      // K_/T_ column i computed for this QP
  std::vector<int> bounds_;               // guessed bounds, ascending variable index
  // dual method: J = L^-T Q, R upper triangular, as in Goldfarb & Idnani
  Eigen::MatrixXd J_, R_;
  Eigen::VectorXd d_, z_, r_, u_;
  std::vector<char> is_active_;
  std::vector<int> warm_;
};

/// Solves into x (n). m = A.rows() <= workspace.m_max(); A may have zero rows and more rows
/// than variables (dependent rows that agree are skipped, others make it Infeasible). When
/// warm_start is given (e.g. the previous tick's `active`), violated bounds found in it are
/// added first, which usually saves the drop steps. Throws std::invalid_argument naming the
/// argument (and entry) on: sizes; a non-finite H, g, A or b; H not symmetric (an entry pair
/// differing by more than 1e-10 of max(|H_ij|, |H_ji|, sqrt|H_ii H_jj|)); a bound pair with
/// lower > upper, NaN, lower = +inf or upper = -inf. See QpStatus for the outcomes.
QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                  const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                  QpWorkspace& workspace, Eigen::Ref<Eigen::VectorXd> x,
                  const std::vector<int>* warm_start = nullptr);

/// solve_qp for a caller whose H is symmetric by construction (the IK: J'WJ + damping I): skips
/// only the O(n^2) symmetry check (an asymmetric H would be read from a mix of both triangles);
/// every other check stays.
QpStatus solve_qp_symmetric(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                            const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                            const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                            QpWorkspace& workspace, Eigen::Ref<Eigen::VectorXd> x,
                            const std::vector<int>* warm_start = nullptr);

/// The same with general inequality rows C x >= d (p = C.rows() <= workspace.p_max(); C may have
/// zero rows). Also throws std::invalid_argument on C's or d's sizes and non-finite entries. An
/// inequality row is active with id m + 2 n + j; a warm start's inequality ids are ignored (the
/// rows of the next QP need not be the same).
QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                  const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& d,
                  const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                  QpWorkspace& workspace, Eigen::Ref<Eigen::VectorXd> x,
                  const std::vector<int>* warm_start = nullptr);
QpStatus solve_qp_symmetric(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                            const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                            const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& d,
                            const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                            QpWorkspace& workspace, Eigen::Ref<Eigen::VectorXd> x,
                            const std::vector<int>* warm_start = nullptr);

}  // namespace dshumanoid
