#pragma once
// Dense strictly convex QP with equalities and variable bounds, solved by the dual active-set
// method of Goldfarb & Idnani (Math. Programming 27, 1983), written from the paper:
//   min 1/2 x' H x + g' x   s.t.   A x = b (m rows),   lower <= x <= upper (+-inf disables).
// Why this method: it needs no feasible starting point (it starts at the unconstrained
// minimum), detects infeasibility, and bounds cost O(n) each since their normals are unit
// vectors. Before it, a warm-started primal-dual active-set pass (Hintermueller, Ito & Kunisch,
// SIAM J. Optim. 2002) guesses the bound set, solves the equality-constrained KKT system by a
// Schur complement and accepts the result only when the KKT conditions hold, so it is exact; in
// an IK loop the previous tick's bounds are usually right and one factorisation suffices
// (~2-3x faster than the dual method here). Measured times: docs/benchmarks.md.
// All memory lives in QpWorkspace; solve() allocates nothing.

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <vector>

namespace dshumanoid {

enum class QpStatus { Optimal, Infeasible, MaxIterations, NotConvex };

const char* to_string(QpStatus status);

class QpWorkspace {
 public:
  QpWorkspace(int n, int m_max);
  int n() const { return n_; }
  int m_max() const { return m_max_; }

  // Active constraints after a solve: equality rows are 0..m-1, the lower bound of variable i
  // is m + 2 i and its upper bound m + 2 i + 1.
  std::vector<int> active;
  Eigen::VectorXd multipliers;  // of the active constraints, same order (>= 0 for bounds)
  int iterations = 0;
  double objective = 0.0;
  bool solved_by_guess = false;  // the primal-dual pass (from the warm start, or no bound) solved it

 private:
  friend QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                           const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                           const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                           QpWorkspace&, Eigen::Ref<Eigen::VectorXd>, const std::vector<int>*);
  int n_, m_max_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::MatrixXd H_free_, Y_, S_;
  Eigen::VectorXd rhs_, x_free_, lambda_, grad_, Ab_;
  std::vector<signed char> bound_state_;  // -1 at lower, +1 at upper, 0 free
  std::vector<int> free_;
  int active_set_iterations = 0;
  friend bool solve_with_bound_guess(const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                     const Eigen::Ref<const Eigen::MatrixXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                     const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>&,
                                     QpWorkspace&, Eigen::Ref<Eigen::VectorXd>, const std::vector<int>*);
  Eigen::MatrixXd J_, R_;
  Eigen::VectorXd d_, z_, r_, u_, slack_;
  std::vector<char> is_active_;
  std::vector<int> warm_;
};

/// Solves into x (n). m = A.rows() <= workspace.m_max(); A may have zero rows. When
/// warm_start is given (e.g. the previous tick's `active`), violated bounds found in it are
/// added first, which usually saves the drop steps. Throws std::invalid_argument on sizes or
/// non-finite input; returns NotConvex when H is not positive definite and Infeasible when the
/// constraints cannot all hold (x is then the last dual iterate, not to be used).
QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                  const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                  QpWorkspace& workspace, Eigen::Ref<Eigen::VectorXd> x,
                  const std::vector<int>* warm_start = nullptr);

}  // namespace dshumanoid
