#include "dshumanoid/ik/qp_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace dshumanoid {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-14;        // relative size below which a direction is zero
constexpr double kFeasTol = 1e-12;    // constraint violation accepted as satisfied
constexpr double kSymmetryTol = 1e-10;  // relative asymmetry of H accepted as round-off
// A Cholesky pivot at most this fraction of its diagonal entry is zero: the pivot's round-off
// is ~n eps of the entry (n ~ 40), so smaller pivots cannot be told from a singular H.
constexpr double kPivotTol = 1e-14;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// (a, b) <- (cc a + ss b, ss a - cc b): the reflection-like rotation of Goldfarb-Idnani,
// identical to the paper's xny form, as whole-column operations that vectorise.
template <typename Column>
void rotate_columns(Column a, Column b, double cc, double ss) {
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    const double t1 = a(k), t2 = b(k);
    a(k) = cc * t1 + ss * t2;
    b(k) = ss * t1 - cc * t2;
  }
}

// Adds the constraint whose transformed normal is d = J' n: Givens rotations zero d below
// position q (applied to J's columns too), then d(0..q) becomes R's new column q.
bool add_constraint(Eigen::MatrixXd& R, Eigen::MatrixXd& J, Eigen::VectorXd& d, int& q, double& R_norm) {
  const int n = static_cast<int>(J.rows());
  for (int j = n - 1; j > q; --j) {
    double cc = d(j - 1), ss = d(j);
    const double h = std::hypot(cc, ss);
    if (h == 0.0) continue;
    d(j) = 0.0;
    ss /= h;
    cc /= h;
    if (cc < 0.0) {
      cc = -cc;
      ss = -ss;
      d(j - 1) = -h;
    } else {
      d(j - 1) = h;
    }
    rotate_columns(J.col(j - 1), J.col(j), cc, ss);
  }
  ++q;
  R.col(q - 1).head(q) = d.head(q);
  if (std::abs(d(q - 1)) <= kEps * R_norm) return false;  // linearly dependent on the active set
  R_norm = std::max(R_norm, std::abs(d(q - 1)));
  return true;
}

// Removes active constraint at position l and restores R's triangular form.
void delete_constraint(Eigen::MatrixXd& R, Eigen::MatrixXd& J, std::vector<int>& active, Eigen::VectorXd& u, int& q,
                       int l) {
  for (int i = l; i < q - 1; ++i) {
    active[i] = active[i + 1];
    u(i) = u(i + 1);
    R.col(i).head(q) = R.col(i + 1).head(q);
  }
  active[q - 1] = -1;
  u(q - 1) = 0.0;
  R.col(q - 1).head(q).setZero();
  --q;
  for (int j = l; j < q; ++j) {
    double cc = R(j, j), ss = R(j + 1, j);
    const double h = std::hypot(cc, ss);
    if (h == 0.0) continue;
    cc /= h;
    ss /= h;
    R(j + 1, j) = 0.0;
    if (cc < 0.0) {
      R(j, j) = -h;
      cc = -cc;
      ss = -ss;
    } else {
      R(j, j) = h;
    }
    const double xny = ss / (1.0 + cc);
    for (int k = j + 1; k < q; ++k) {
      const double t1 = R(j, k), t2 = R(j + 1, k);
      R(j, k) = t1 * cc + t2 * ss;
      R(j + 1, k) = xny * (t1 + R(j, k)) - t2;
    }
    rotate_columns(J.col(j), J.col(j + 1), cc, ss);
    (void)xny;
  }
}

}  // namespace

const char* to_string(QpStatus status) {
  switch (status) {
    case QpStatus::Optimal: return "optimal";
    case QpStatus::Infeasible: return "infeasible";
    case QpStatus::MaxIterations: return "max_iterations";
    case QpStatus::NotConvex: return "not_convex";
    case QpStatus::NumericalError: return "numerical_error";
  }
  return "unknown";
}

QpWorkspace::QpWorkspace(int n, int m_max, int p_max)
    : n_(n), m_max_(m_max), p_max_(p_max), row_count_(n), order_(n), position_(n), bucket_(std::max(0, m_max) + 2),
      A_o_(std::max(1, m_max), n), C_o_(std::max(1, p_max), n), g_o_(n),
      lower_o_(n), upper_o_(n), x_o_(n), L_(n, n), U_(n, n), H_aug_(n, n), Y_eq_(n, std::max(1, m_max)), S_eq_(std::max(1, m_max), std::max(1, m_max)),
      K_(n, n), T_(std::max(1, m_max), n), G_(n, n), u0_(n), x_e_(n), v_(n), nu_(n), lambda_(std::max(1, m_max)),
      bound_state_(n, 0), k_ready_(n, 0), J_(n, n), R_(n, n), d_(n), z_(n), r_(n), u_(n), is_active_(2 * n + std::max(0, p_max), 0) {
  if (n < 1 || m_max < 0 || p_max < 0) throw std::invalid_argument("QpWorkspace: need n >= 1, m_max >= 0 and p_max >= 0");
  bounds_.reserve(n);
  active.reserve(n);
  warm_.reserve(2 * n);
  warm_o_.reserve(2 * n);
  multipliers.resize(n);
}

namespace {

// Finite check that vectorises (Eigen's allFinite() does not): x * 0 is NaN exactly for NaN/Inf.
bool all_finite(const Eigen::Ref<const Eigen::MatrixXd>& M) { return std::isfinite((M.array() * 0.0).sum()); }

std::string number(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

// Throws naming the first non-finite entry of M (called once all_finite failed: cold path).
void throw_not_finite(const Eigen::Ref<const Eigen::MatrixXd>& M, const char* name, bool matrix) {
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (!std::isfinite(M(i, j)))
        throw std::invalid_argument(std::string("solve_qp: ") + name + " must be finite, got " + name + "[" +
                                    (matrix ? std::to_string(i) + ", " + std::to_string(j) : std::to_string(i)) +
                                    "] = " + number(M(i, j)));
  throw std::invalid_argument(std::string("solve_qp: ") + name + " must be finite");
}

// The worst entry pair of H relative to max(|H_ij|, |H_ji|, sqrt|H_ii H_jj|) (the size an entry
// of a positive semidefinite matrix can have): O(n^2), allocation-free.
void check_symmetric(const Eigen::Ref<const Eigen::MatrixXd>& H) {
  const Eigen::Index n = H.rows();
  double worst = 0.0;
  Eigen::Index wi = 0, wj = 0;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) {
      const double a = H(i, j), b = H(j, i);
      if (a == b) continue;
      const double scale = std::max({std::abs(a), std::abs(b), std::sqrt(std::abs(H(i, i) * H(j, j)))});
      const double r = std::abs(a - b) / scale;
      if (r > worst) worst = r, wi = i, wj = j;
    }
  if (worst > kSymmetryTol)
    throw std::invalid_argument("solve_qp: H must be symmetric, but H[" + std::to_string(wj) + ", " + std::to_string(wi) +
                                "] = " + number(H(wj, wi)) + " and H[" + std::to_string(wi) + ", " + std::to_string(wj) +
                                "] = " + number(H(wi, wj)) + " (relative difference " + number(worst) +
                                " > tolerance " + number(kSymmetryTol) + ")");
}

// Left-looking Cholesky P'HP = L L' into the lower triangle of L, P the permutation order
// (row i of P'HP is row order[i] of H, gathered here instead of in a copy of H): column j is
// (P'HP)(j:, j) - L(j:, 0:j) L(j, 0:j)', one matrix-vector product per column. ~2x faster than
// Eigen's blocked LLT at n = 38 (2.2 vs 4.1 us measured), whose blocking pays only for large n.
bool cholesky_lower(const Eigen::Ref<const Eigen::MatrixXd>& H, const std::vector<int>& order, Eigen::MatrixXd& L) {
  const int n = static_cast<int>(H.rows());
  for (int j = 0; j < n; ++j) {
    const auto H_col = H.col(order[j]);
    for (int i = j; i < n; ++i) L(i, j) = H_col(order[i]);
    const double diagonal = L(j, j);
    if (j > 0) L.col(j).tail(n - j).noalias() -= L.block(j, 0, n - j, j) * L.row(j).head(j).transpose();
    const double pivot = L(j, j);
    if (!(pivot > kPivotTol * diagonal) || !(pivot > 0.0)) return false;
    const double d = std::sqrt(pivot);
    L(j, j) = d;
    L.col(j).tail(n - j - 1) /= d;
  }
  return true;
}

// Solves L y = y in place for the rows from `first` on (y above them is zero): one axpy per
// column, skipping zeros; Eigen's blocked triangular solvers cost ~1.5x more at these sizes.
void forward_solve(const Eigen::MatrixXd& L, Eigen::Ref<Eigen::VectorXd> y, int first) {
  const int n = static_cast<int>(L.rows());
  for (int j = first; j < n; ++j) {
    const double yj = y(j) /= L(j, j);
    if (yj != 0.0) y.tail(n - j - 1) -= yj * L.col(j).tail(n - j - 1);
  }
}

// Solves U x = x in place for U = L' stored as its own upper triangle: one axpy per column,
// skipping zeros (the dot-product form on L's columns is bound by the reductions' latency).
// Eigen's row-major view of L' solves slower still.
void back_solve(const Eigen::MatrixXd& U, Eigen::Ref<Eigen::VectorXd> x) {
  for (int j = static_cast<int>(U.rows()) - 1; j >= 0; --j) {
    const double xj = x(j) /= U(j, j);
    if (xj != 0.0) x.head(j) -= xj * U.col(j).head(j);
  }
}

}  // namespace

// Bound guesses in range-space form (Nocedal & Wright, Numerical Optimization, 2nd ed., 16.2).
// With H = L L', Y = L^-1 A', S = Y'Y = A H^-1 A': the equality-only minimum is x_e, and fixing
// the bounds W at their values beta_W gives x = x_e - K_W G^-1 (x_e,W - beta_W), where
// K = H^-1 - H^-1 A' S^-1 A H^-1 is the reduced inverse Hessian, K_W its columns for W and
// G = K_WW (an entry gather); nu = G^-1 (...) are the bound multipliers. A column of K costs
// O(n^2) once per QP, a guess only a gather and a k x k Cholesky.
// The guesses follow the block principal pivoting of Judice & Pires (Comput. Oper. Res. 21(5),
// 1994): flip every infeasible variable (a free one outside its bounds, a fixed one whose
// multiplier has the wrong sign) while the number of infeasibilities falls, at most 3 times
// without a new best, then flip only the infeasible variable of largest index (Murty's single
// pivot, finite on P-matrices) until it does. True (x, active set, multipliers filled) only when
// the KKT conditions hold.
bool solve_with_bound_guess(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                            const Eigen::Ref<const Eigen::VectorXd>& g, const Eigen::Ref<const Eigen::VectorXd>& lower,
                            const Eigen::Ref<const Eigen::VectorXd>& upper, QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x,
                            const std::vector<int>* warm_start) {
  constexpr int kBlockTries = 3;  // block pivots allowed without a new fewest-infeasibilities count
  constexpr double kTol = 1e-10;
  const int n = w.n_;
  const int m = static_cast<int>(A.rows());
  const int max_guesses = 2 * n + 10;  // a guess costs ~0.3 us; the dual method is the fallback
  for (int j = 0; j < n; ++j)  // U = L' for the back solves: O(n^2) once, cheaper than one solve
    for (int i = j; i < n; ++i) w.U_(j, i) = w.L_(i, j);
  const auto U = w.U_.triangularView<Eigen::Upper>();
  std::fill(w.bound_state_.begin(), w.bound_state_.end(), 0);
  if (warm_start)
    for (int c : *warm_start)
      if (c >= m && c < m + 2 * n) {
        const int i = (c - m) / 2;
        if (!std::isinf((c - m) % 2 == 0 ? lower(i) : upper(i))) w.bound_state_[i] = (c - m) % 2 == 0 ? -1 : 1;
      }
  // Once per QP: u0 = L^-1 g; Y, S = Y'Y factored; lambda_e = S^-1 (A x0 - b) with the
  // unconstrained minimum's A x0 = -Y'u0; x_e = -L^-T (u0 + Y lambda_e).
  w.u0_ = g;
  forward_solve(w.L_, w.u0_, 0);
  auto Y = w.Y_eq_.leftCols(m);
  auto S = w.S_eq_.topLeftCorner(m, m);
  Eigen::Ref<Eigen::MatrixXd> S_ref(S);
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt_eq(S_ref);  // factors in place in compute()
  auto lambda = w.lambda_.head(m);
  w.v_ = w.u0_;
  if (m > 0) {
    for (int e = 0; e < m; ++e) {
      int first = 0;
      while (first < n && A(e, first) == 0.0) ++first;
      Y.col(e).head(first).setZero();
      Y.col(e).tail(n - first) = A.row(e).tail(n - first).transpose();
      forward_solve(w.L_, Y.col(e), first);
    }
    S.triangularView<Eigen::Lower>() = Y.transpose().lazyProduct(Y);
    const double S_max = S.diagonal().maxCoeff();
    llt_eq.compute(S);
    if (llt_eq.info() != Eigen::Success) return false;
    // Equalities nearly dependent (pivot^2 below 1e-12 of the largest): the dual method decides.
    if (S.diagonal().cwiseAbs2().minCoeff() <= 1e-12 * S_max) return false;
    lambda.noalias() = -Y.transpose() * w.u0_;
    lambda -= b;
    llt_eq.solveInPlace(lambda);
    w.v_.noalias() += Y * lambda;
  }
  back_solve(w.U_, w.v_);
  w.x_e_ = -w.v_;
  std::fill(w.k_ready_.begin(), w.k_ready_.end(), 0);
  int best_infeasible = n + 1, block_tries = kBlockTries;
  for (int guess = 0; guess < max_guesses; ++guess) {
    w.bounds_.clear();
    for (int i = 0; i < n; ++i)
      if (w.bound_state_[i] != 0) w.bounds_.push_back(i);
    const int k = static_cast<int>(w.bounds_.size());
    if (m + k > n) return false;  // degenerate: leave it to the dual method
    // Columns of K for the guessed bounds: K e_i = L^-T (y - Y t), y = L^-1 e_i (zero above row
    // i), t = S^-1 Y'y (kept for the equality multipliers).
    for (int i : w.bounds_) {
      if (w.k_ready_[i]) continue;
      w.v_.head(i).setZero();
      auto y = w.v_.tail(n - i);
      y.setZero();
      y(0) = 1.0;
      forward_solve(w.L_, w.v_, i);
      if (m > 0) {
        auto t = w.T_.col(i).head(m);
        t.noalias() = Y.bottomRows(n - i).transpose() * y;
        llt_eq.solveInPlace(t);
        w.v_.noalias() -= Y * t;
      }
      back_solve(w.U_, w.v_);
      w.K_.col(i) = w.v_;
      w.k_ready_[i] = 1;
    }
    // nu = G^-1 (x_e,W - beta_W), x = x_e - K_W nu.
    auto nu = w.nu_.head(k);
    x = w.x_e_;
    if (k > 0) {
      auto G = w.G_.topLeftCorner(k, k);
      for (int c = 0; c < k; ++c) {
        const int j = w.bounds_[c];
        for (int a = c; a < k; ++a) G(a, c) = w.K_(w.bounds_[a], j);
        nu(c) = w.x_e_(j) - (w.bound_state_[j] < 0 ? lower(j) : upper(j));
      }
      const double G_max = G.diagonal().maxCoeff();
      Eigen::Ref<Eigen::MatrixXd> G_ref(G);
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt_bounds(G_ref);
      if (llt_bounds.info() != Eigen::Success) return false;
      if (G.diagonal().cwiseAbs2().minCoeff() <= 1e-12 * G_max) return false;  // bounds dependent on A
      llt_bounds.solveInPlace(nu);
      for (int c = 0; c < k; ++c) x.noalias() -= nu(c) * w.K_.col(w.bounds_[c]);
    }
    // Infeasible variables: free ones outside their bounds, fixed ones with a multiplier of the
    // wrong sign (H x + g + A'lambda + nu_i e_i = 0: fixed at lower needs nu <= 0, at upper >= 0).
    auto wrong_sign = [&](int c) {
      const int i = w.bounds_[c];
      return w.bound_state_[i] * nu(c) < -kTol * (1.0 + std::abs(g(i)));
    };
    auto outside = [&](int i) {
      return x(i) < lower(i) - kTol * (1.0 + std::abs(lower(i))) || x(i) > upper(i) + kTol * (1.0 + std::abs(upper(i)));
    };
    int infeasible = 0, last = -1;
    for (int c = 0; c < k; ++c) {
      const int i = w.bounds_[c];
      x(i) = w.bound_state_[i] < 0 ? lower(i) : upper(i);  // exact, not up to round-off
      if (wrong_sign(c)) ++infeasible, last = std::max(last, i);
    }
    for (int i = 0; i < n; ++i)
      if (w.bound_state_[i] == 0 && outside(i)) ++infeasible, last = std::max(last, i);
    if (infeasible == 0) {
      // Round-off check of the equalities (the range-space form squares H's condition number).
      for (int e = 0; e < m; ++e)
        if (std::abs(A.row(e).dot(x) - b(e)) > 1e-9 * (1.0 + std::abs(b(e)))) return false;
      // KKT holds: report like the dual method (equalities first, multipliers u with
      // H x + g = sum u n): lambda = lambda_e - T_W nu.
      for (int c = 0; c < k; ++c) lambda.noalias() -= nu(c) * w.T_.col(w.bounds_[c]).head(m);
      w.active.clear();
      for (int e = 0; e < m; ++e) {
        w.active.push_back(e);
        w.multipliers(e) = -lambda(e);
      }
      for (int c = 0; c < k; ++c) {
        const int i = w.bounds_[c];
        w.active.push_back(m + 2 * i + (w.bound_state_[i] < 0 ? 0 : 1));
        w.multipliers(m + c) = w.bound_state_[i] * nu(c);
      }
      w.v_.noalias() = U * x;  // L'x: x'Hx = |L'x|^2
      w.objective = 0.5 * w.v_.squaredNorm() + g.dot(x);
      w.iterations = guess + 1;
      return true;
    }
    // Next guess: a block pivot (all infeasible variables), or the single pivot on the last one.
    if (infeasible < best_infeasible) best_infeasible = infeasible, block_tries = kBlockTries + 1;
    const bool block = --block_tries >= 0;
    for (int c = 0; c < k; ++c)
      if ((block || w.bounds_[c] == last) && wrong_sign(c)) w.bound_state_[w.bounds_[c]] = 0;
    for (int i = 0; i < n; ++i) {
      if (!(block || i == last) || std::binary_search(w.bounds_.begin(), w.bounds_.end(), i)) continue;
      if (x(i) < lower(i) - kTol * (1.0 + std::abs(lower(i)))) w.bound_state_[i] = -1;
      else if (x(i) > upper(i) + kTol * (1.0 + std::abs(upper(i)))) w.bound_state_[i] = 1;
    }
  }
  return false;
}

// The two passes on a problem whose variables are already ordered and whose Hessian is
// factored into w.L_ (see solve_qp).
QpStatus solve_qp_ordered(const Eigen::Ref<const Eigen::VectorXd>& g, const Eigen::Ref<const Eigen::MatrixXd>& A,
                          const Eigen::Ref<const Eigen::VectorXd>& b, const Eigen::Ref<const Eigen::MatrixXd>& C,
                          const Eigen::Ref<const Eigen::VectorXd>& d_in, const Eigen::Ref<const Eigen::VectorXd>& lower,
                          const Eigen::Ref<const Eigen::VectorXd>& upper, QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x,
                          const std::vector<int>* warm_start) {
  const int n = w.n_;
  const int m = static_cast<int>(A.rows());
  const int p_rows = static_cast<int>(C.rows());
  // Constraint c >= 2n is inequality row c - 2n (C x >= d); below, bound c / 2 (side c % 2).
  auto row_slack = [&](int j) { return C.row(j).dot(x) - d_in(j); };
  auto inequalities_hold = [&] {
    for (int j = 0; j < p_rows; ++j)
      if (row_slack(j) < -kFeasTol * (1.0 + std::abs(d_in(j)))) return false;
    return true;
  };
  // Guess the bound set first (the warm start's, else none, then the violated ones): in an IK
  // loop it is usually right, and the dual method below remains the exact fallback (and the
  // only pass for more equality rows than variables, some of which must then be dependent).
  // The guess ignores the inequality rows; where they all hold it is their minimiser too.
  w.solved_by_guess = m <= n && solve_with_bound_guess(A, b, g, lower, upper, w, x, warm_start) && inequalities_hold();
  if (w.solved_by_guess) return QpStatus::Optimal;

  Eigen::MatrixXd& J = w.J_;
  Eigen::MatrixXd& R = w.R_;
  Eigen::VectorXd &d = w.d_, &z = w.z_, &r = w.r_, &u = w.u_;
  std::vector<int>& active = w.active;
  active.assign(n, -1);
  std::fill(w.is_active_.begin(), w.is_active_.end(), 0);
  w.iterations = 0;
  // J = L^-T, so that J J' = H^-1.
  J.setIdentity();
  w.L_.transpose().triangularView<Eigen::Upper>().solveInPlace(J);
  R.setZero();
  u.setZero();
  double R_norm = 1.0;
  int q = 0;

  // Unconstrained minimum.
  d.noalias() = J.transpose() * g;
  x.noalias() = -J * d;
  double f = 0.5 * g.dot(x);

  auto compute_step = [&](int q_now) {
    z.noalias() = J.rightCols(n - q_now) * d.tail(n - q_now);
    if (q_now > 0) r.head(q_now) = R.topLeftCorner(q_now, q_now).triangularView<Eigen::Upper>().solve(d.head(q_now));
  };

  // Equalities: full steps, never dropped.
  for (int i = 0; i < m; ++i) {
    d.noalias() = J.transpose() * A.row(i).transpose();
    compute_step(q);
    const double zn = z.dot(A.row(i));
    const double residual = b(i) - A.row(i).dot(x);
    // zn = |d's free part|^2 and |d|^2 = a'H^-1 a: the row's share outside the span of the
    // active rows, independent of the scale of H and A.
    if (zn <= kEps * d.squaredNorm()) {
      if (std::abs(residual) <= 1e-9 * (1.0 + std::abs(b(i)))) continue;  // redundant equality
      return QpStatus::Infeasible;
    }
    const double t2 = residual / zn;
    x += t2 * z;
    f += 0.5 * t2 * t2 * zn;
    u.head(q) -= t2 * r.head(q);
    u(q) = t2;
    active[q] = i;
    if (!add_constraint(R, J, d, q, R_norm)) return QpStatus::Infeasible;
  }
  const int q_eq = q;

  // Bound constraint c = m + 2 i + side: normal s e_i with s = +1 (lower) or -1 (upper);
  // inequality row j: c = m + 2 n + j, normal C.row(j).
  auto slack = [&](int i, int side) { return side == 0 ? x(i) - lower(i) : upper(i) - x(i); };
  auto slack_of = [&](int p) { return p < 2 * n ? slack(p / 2, p % 2) : row_slack(p - 2 * n); };
  auto scale_of = [&](int p) {
    return 1.0 + std::abs(p < 2 * n ? (p % 2 == 0 ? lower(p / 2) : upper(p / 2)) : d_in(p - 2 * n));
  };
  w.warm_.clear();
  if (warm_start)
    for (int c : *warm_start)
      if (c >= m && c < m + 2 * n) w.warm_.push_back(c - m);

  const int max_iterations = 10 * (n + m + p_rows) + 10;
  while (true) {
    if (++w.iterations > max_iterations) return QpStatus::MaxIterations;
    // Most violated inactive constraint: the warm-start bounds first, else any bound; a row more violated wins.
    int p = -1;
    double s_p = -kFeasTol;
    for (int c : w.warm_) {
      const int i = c / 2, side = c % 2;
      if (w.is_active_[c] || std::isinf(side == 0 ? lower(i) : upper(i))) continue;
      const double s = slack(i, side);
      if (s < s_p * (1.0 + std::abs(side == 0 ? lower(i) : upper(i)))) s_p = s, p = c;
    }
    if (p < 0) {
      for (int i = 0; i < n; ++i) {
        for (int side = 0; side < 2; ++side) {
          const double bound = side == 0 ? lower(i) : upper(i);
          if (std::isinf(bound) || w.is_active_[2 * i + side]) continue;
          const double s = slack(i, side);
          if (s < s_p * (1.0 + std::abs(bound))) s_p = s, p = 2 * i + side;
        }
      }
    }
    for (int j = 0; j < p_rows; ++j) {
      if (w.is_active_[2 * n + j]) continue;
      const double s = row_slack(j);
      if (s < s_p * (1.0 + std::abs(d_in(j)))) s_p = s, p = 2 * n + j;
    }
    if (p < 0) break;  // all constraints hold: optimal
    const bool bound = p < 2 * n;
    const int ip = bound ? p / 2 : p - 2 * n;
    const double sign = p % 2 == 0 ? 1.0 : -1.0;
    double u_plus = 0.0;
    while (true) {
      if (bound) d = sign * J.row(ip).transpose();
      else d.noalias() = J.transpose() * C.row(ip).transpose();
      compute_step(q);
      // Partial (dual) step: the first active bound or row whose multiplier would reach zero.
      double t1 = kInf;
      int l = -1;
      for (int k = q_eq; k < q; ++k) {
        if (r(k) > 0.0 && u(k) / r(k) < t1) t1 = u(k) / r(k), l = k;
      }
      const double zn = bound ? sign * z(ip) : z.dot(C.row(ip));
      const double t2 = std::abs(zn) > kEps ? -s_p / zn : kInf;
      const double t = std::min(t1, t2);
      if (std::isinf(t)) return QpStatus::Infeasible;
      if (std::isinf(t2)) {  // dual step only
        u.head(q) -= t * r.head(q);
        u_plus += t;
        w.is_active_[active[l] - m] = 0;
        delete_constraint(R, J, active, u, q, l);
        continue;
      }
      x += t * z;
      f += t * zn * (0.5 * t + u_plus);
      u.head(q) -= t * r.head(q);
      u_plus += t;
      if (t == t2) {  // full step: p becomes active
        u(q) = u_plus;
        active[q] = m + p;
        w.is_active_[p] = 1;
        if (!add_constraint(R, J, d, q, R_norm)) return QpStatus::Infeasible;
        break;
      }
      w.is_active_[active[l] - m] = 0;  // partial step: drop l, retry p
      delete_constraint(R, J, active, u, q, l);
      s_p = slack_of(p);
      if (s_p >= -kFeasTol * scale_of(p)) break;
    }
  }
  active.resize(q);
  // Active bounds hold exactly, not up to the round-off of the steps from the unconstrained
  // minimum (which is far outside the bounds when H is small against g).
  for (int k = q_eq; k < q; ++k) {
    const int c = active[k] - m;
    if (c < 2 * n) x(c / 2) = c % 2 == 0 ? lower(c / 2) : upper(c / 2);
  }
  w.multipliers.head(q) = u.head(q);
  w.objective = f;
  return QpStatus::Optimal;
}

QpStatus solve_qp_impl(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                       const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                       const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& d,
                       const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                       QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start,
                       bool check_symmetry) {
  const int n = w.n_;
  const int m = static_cast<int>(A.rows());
  if (H.rows() != n || H.cols() != n || g.size() != n || x.size() != n || lower.size() != n || upper.size() != n)
    throw std::invalid_argument("solve_qp: H (n x n), g, lower, upper, x (n) must match the workspace size n = " +
                                std::to_string(n) + ", got H " + std::to_string(H.rows()) + " x " + std::to_string(H.cols()) +
                                ", g " + std::to_string(g.size()) + ", lower " + std::to_string(lower.size()) + ", upper " +
                                std::to_string(upper.size()) + ", x " + std::to_string(x.size()));
  if (m > w.m_max_ || (m > 0 && A.cols() != n) || b.size() != m)
    throw std::invalid_argument("solve_qp: A must be m x n and b (m) with m <= m_max = " + std::to_string(w.m_max_) +
                                ", got A " + std::to_string(m) + " x " + std::to_string(A.cols()) + ", b " +
                                std::to_string(b.size()) + " (n = " + std::to_string(n) + ")");
  const int p = static_cast<int>(C.rows());
  if (p > w.p_max_ || (p > 0 && C.cols() != n) || d.size() != p)
    throw std::invalid_argument("solve_qp: C must be p x n and d (p) with p <= p_max = " + std::to_string(w.p_max_) +
                                ", got C " + std::to_string(p) + " x " + std::to_string(C.cols()) + ", d " +
                                std::to_string(d.size()) + " (n = " + std::to_string(n) + ")");
  if (!all_finite(H)) throw_not_finite(H, "H", true);
  if (!all_finite(g)) throw_not_finite(g, "g", false);
  if (!all_finite(A)) throw_not_finite(A, "A", true);
  if (!all_finite(b)) throw_not_finite(b, "b", false);
  if (p > 0 && !all_finite(C)) throw_not_finite(C, "C", true);
  if (p > 0 && !all_finite(d)) throw_not_finite(d, "d", false);
  for (int i = 0; i < n; ++i)
    if (!(lower(i) <= upper(i)) || lower(i) == kInf || upper(i) == -kInf)
      throw std::invalid_argument("solve_qp: bounds of variable " + std::to_string(i) + " are invalid: lower = " +
                                  number(lower(i)) + ", upper = " + number(upper(i)) +
                                  " (need lower <= upper, lower < +inf, upper > -inf)");
  if (check_symmetry) check_symmetric(H);
  w.solved_by_guess = false;
  // No solution: x and the objective say so instead of holding a stale or partial iterate.
  auto no_solution = [&](QpStatus status) {
    x.setConstant(kNaN);
    w.active.clear();
    w.objective = status == QpStatus::Infeasible ? kInf : kNaN;
    return status;
  };
  // Variables touched by fewer equality rows first (stable): a row of A then starts late in
  // this order and its forward solve L^-1 a' skips the leading zeros (IK: the feet rows touch
  // only the base and the legs, 18 of 38 variables: Y = L^-1 A' costs a third). Exactness does
  // not depend on the order; x, the active set and the warm start are mapped back and forth.
  // Stable counting sort by row count (O(n + m); an insertion sort cost ~1.5 us on the iCub,
  // whose legs, the most-touched joints, come first).
  std::fill(w.bucket_.begin(), w.bucket_.begin() + m + 2, 0);
  for (int i = 0; i < n; ++i) {
    int count = 0;
    for (int k = 0; k < m; ++k) count += A(k, i) != 0.0;
    w.row_count_[i] = count;
    ++w.bucket_[count + 1];
  }
  for (int c = 1; c <= m + 1; ++c) w.bucket_[c] += w.bucket_[c - 1];  // first position per count
  for (int i = 0; i < n; ++i) w.order_[w.bucket_[w.row_count_[i]]++] = i;
  for (int i = 0; i < n; ++i) w.position_[w.order_[i]] = i;
  // One Cholesky factor of the reordered H serves both passes.
  double rho = 0.0;
  if (!cholesky_lower(H, w.order_, w.L_)) {
    // Cold path. Positive definite only on the null space of A: H + rho A'A has the same
    // minimiser and multipliers on A x = b, and is positive definite for rho large enough.
    const double a_scale = m > 0 ? A.rowwise().squaredNorm().maxCoeff() : 0.0;
    if (!(a_scale > 0.0)) return no_solution(QpStatus::NotConvex);
    const double h_diag = H.diagonal().cwiseAbs().maxCoeff();
    const double h_scale = h_diag > 0.0 ? h_diag : 1.0;
    w.K_.noalias() = A.transpose() * A;  // K_ is scratch until the guess pass
    bool factored = false;
    for (double factor : {1.0, 1e3, 1e6}) {
      rho = factor * h_scale / a_scale;
      w.H_aug_ = H + rho * w.K_;
      if ((factored = cholesky_lower(w.H_aug_, w.order_, w.L_))) break;
    }
    if (!factored) return no_solution(QpStatus::NotConvex);
  }
  for (int c = 0; c < n; ++c) {
    const int oc = w.order_[c];
    w.g_o_(c) = rho == 0.0 ? g(oc) : g(oc) - rho * A.col(oc).dot(b);
    w.lower_o_(c) = lower(oc);
    w.upper_o_(c) = upper(oc);
    for (int k = 0; k < m; ++k) w.A_o_(k, c) = A(k, oc);
    for (int k = 0; k < p; ++k) w.C_o_(k, c) = C(k, oc);
  }
  const std::vector<int>* warm = nullptr;
  if (warm_start) {
    w.warm_o_.clear();
    for (int c : *warm_start)
      if (c >= m && c < m + 2 * n) w.warm_o_.push_back(m + 2 * w.position_[(c - m) / 2] + (c - m) % 2);
    warm = &w.warm_o_;
  }
  const QpStatus status =
      solve_qp_ordered(w.g_o_, w.A_o_.topRows(m), b, w.C_o_.topRows(p), d, w.lower_o_, w.upper_o_, w, w.x_o_, warm);
  if (status != QpStatus::Optimal) return no_solution(status);
  for (int i = 0; i < n; ++i) x(w.order_[i]) = w.x_o_(i);
  for (int& c : w.active)
    if (c >= m && c < m + 2 * n) c = m + 2 * w.order_[(c - m) / 2] + (c - m) % 2;
  if (rho != 0.0) {  // the passes saw H + rho A'A: the objective of H itself
    w.v_.noalias() = H * x;
    w.objective = 0.5 * x.dot(w.v_) + g.dot(x);
  }
  if (!all_finite(x) || !std::isfinite(w.objective)) return no_solution(QpStatus::NumericalError);
  return QpStatus::Optimal;
}

namespace {
// No inequality rows, without allocating: a map of no entries.
Eigen::Map<const Eigen::MatrixXd> no_rows(Eigen::Index n) { return Eigen::Map<const Eigen::MatrixXd>(nullptr, 0, n); }
Eigen::Map<const Eigen::VectorXd> no_entries() { return Eigen::Map<const Eigen::VectorXd>(nullptr, 0); }
}  // namespace

QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                  const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                  QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start) {
  return solve_qp_impl(H, g, A, b, no_rows(g.size()), no_entries(), lower, upper, w, x, warm_start, true);
}

QpStatus solve_qp_symmetric(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                            const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                            const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                            QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start) {
  return solve_qp_impl(H, g, A, b, no_rows(g.size()), no_entries(), lower, upper, w, x, warm_start, false);
}

QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                  const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& d,
                  const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                  QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start) {
  return solve_qp_impl(H, g, A, b, C, d, lower, upper, w, x, warm_start, true);
}

QpStatus solve_qp_symmetric(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                            const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                            const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& d,
                            const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                            QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start) {
  return solve_qp_impl(H, g, A, b, C, d, lower, upper, w, x, warm_start, false);
}

}  // namespace dshumanoid
