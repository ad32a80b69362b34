#include "dshumanoid/ik/qp_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace dshumanoid {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-14;        // relative size below which a direction is zero
constexpr double kFeasTol = 1e-12;    // constraint violation accepted as satisfied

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
  }
  return "unknown";
}

QpWorkspace::QpWorkspace(int n, int m_max)
    : n_(n), m_max_(m_max), llt_(n), H_free_(n, n), Y_(n, std::max(1, m_max)),
      S_(std::max(1, m_max), std::max(1, m_max)), rhs_(n), x_free_(n), lambda_(std::max(1, m_max)), grad_(n),
      Ab_(std::max(1, m_max)), bound_state_(n, 0), J_(n, n), R_(n, n), d_(n), z_(n), r_(n), u_(n), slack_(2 * n),
      is_active_(2 * n, 0) {
  free_.reserve(n);
  if (n < 1 || m_max < 0) throw std::invalid_argument("QpWorkspace: need n >= 1 and m_max >= 0");
  active.reserve(n);
  warm_.reserve(2 * n);
  multipliers.resize(n);
}

// Primal-dual active set on the bounds: fix the guessed bounds, solve the equality-constrained
// KKT system for the free variables by a Schur complement, update the guess from the primal and
// dual violations; true (with x, active set and multipliers filled) only when KKT holds.
bool solve_with_bound_guess(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                            const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                            const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                            QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start) {
  constexpr int kMaxGuesses = 4;
  constexpr double kTol = 1e-10;
  const int n = w.n_;
  const int m = static_cast<int>(A.rows());
  std::fill(w.bound_state_.begin(), w.bound_state_.end(), 0);
  if (warm_start)
    for (int c : *warm_start)
      if (c >= m && c < m + 2 * n) {
        const int i = (c - m) / 2;
        if (!std::isinf((c - m) % 2 == 0 ? lower(i) : upper(i))) w.bound_state_[i] = (c - m) % 2 == 0 ? -1 : 1;
      }
  for (int guess = 0; guess < kMaxGuesses; ++guess) {
    w.active_set_iterations = guess + 1;
    w.free_.clear();
    for (int i = 0; i < n; ++i) {
      if (w.bound_state_[i] == 0) w.free_.push_back(i);
      else x(i) = w.bound_state_[i] < 0 ? lower(i) : upper(i);
    }
    const int nf = static_cast<int>(w.free_.size());
    if (nf < m) return false;
    // H_FF and rhs = -(g_F + H_FB x_B); A_F; b' = b - A_B x_B.
    auto Hff = w.H_free_.topLeftCorner(nf, nf);
    auto rhs = w.rhs_.head(nf);
    for (int a = 0; a < nf; ++a) {
      const int ia = w.free_[a];
      double r = -g(ia);
      for (int j = 0; j < n; ++j)
        if (w.bound_state_[j] != 0) r -= H(ia, j) * x(j);
      rhs(a) = r;
      for (int c = 0; c < nf; ++c) Hff(a, c) = H(ia, w.free_[c]);
    }
    // In-place factorisations on the workspace blocks: no allocation when nf changes.
    Eigen::Ref<Eigen::MatrixXd> Hff_ref(Hff);
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt_free(Hff_ref);
    if (llt_free.info() != Eigen::Success) return false;
    auto xf = w.x_free_.head(nf);
    if (m > 0) {
      auto Y = w.Y_.topLeftCorner(nf, m);
      auto bp = w.Ab_.head(m);
      for (int k = 0; k < m; ++k) {
        double r = b(k);
        for (int j = 0; j < n; ++j)
          if (w.bound_state_[j] != 0) r -= A(k, j) * x(j);
        bp(k) = r;
        for (int a = 0; a < nf; ++a) Y(a, k) = A(k, w.free_[a]);
      }
      // Y = L^-1 A_F', S = Y'Y = A_F H_FF^-1 A_F'.
      llt_free.matrixL().solveInPlace(Y);
      auto S = w.S_.topLeftCorner(m, m);
      S.noalias() = Y.transpose() * Y;
      Eigen::Ref<Eigen::MatrixXd> S_ref(S);
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt_schur(S_ref);
      if (llt_schur.info() != Eigen::Success) return false;
      // lambda = S^-1 (A_F H^-1 rhs - b'); x_F = H^-1 (rhs - A_F' lambda).
      xf = rhs;
      llt_free.matrixL().solveInPlace(xf);  // L^-1 rhs
      auto lambda = w.lambda_.head(m);
      lambda.noalias() = Y.transpose() * xf;
      lambda -= bp;
      llt_schur.solveInPlace(lambda);
      xf.noalias() -= Y * lambda;
      llt_free.matrixU().solveInPlace(xf);
    } else {
      xf = rhs;
      llt_free.solveInPlace(xf);
    }
    for (int a = 0; a < nf; ++a) x(w.free_[a]) = xf(a);
    // Gradient of the Lagrangian without the bound terms: r = H x + g + A' lambda.
    w.grad_.noalias() = H * x;
    w.grad_ += g;
    if (m > 0) w.grad_.noalias() += A.transpose() * w.lambda_.head(m);
    bool optimal = true;
    for (int i = 0; i < n; ++i) {
      const double scale = 1.0 + std::abs(g(i));
      if (w.bound_state_[i] == 0) {
        if (x(i) < lower(i) - kTol * (1.0 + std::abs(lower(i)))) w.bound_state_[i] = -1, optimal = false;
        else if (x(i) > upper(i) + kTol * (1.0 + std::abs(upper(i)))) w.bound_state_[i] = 1, optimal = false;
      } else if (w.bound_state_[i] * w.grad_(i) > kTol * scale) {  // multiplier of the wrong sign
        w.bound_state_[i] = 0;
        optimal = false;
      }
    }
    if (!optimal) continue;
    // KKT holds: report like the dual method (equalities first, multipliers u with H x + g = sum u n).
    int bounds = 0;
    for (int i = 0; i < n; ++i) bounds += w.bound_state_[i] != 0;
    if (m + bounds > n) return false;  // degenerate: leave it to the dual method
    w.active.clear();
    int q = 0;
    for (int k = 0; k < m; ++k) {
      w.active.push_back(k);
      w.multipliers(q++) = -w.lambda_(k);
    }
    for (int i = 0; i < n; ++i) {
      if (w.bound_state_[i] == 0) continue;
      w.active.push_back(m + 2 * i + (w.bound_state_[i] < 0 ? 0 : 1));
      w.multipliers(q++) = w.bound_state_[i] < 0 ? w.grad_(i) : -w.grad_(i);
    }
    w.d_.noalias() = H * x;
    w.objective = 0.5 * x.dot(w.d_) + g.dot(x);
    w.iterations = guess + 1;
    return true;
  }
  return false;
}

QpStatus solve_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                  const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
                  QpWorkspace& w, Eigen::Ref<Eigen::VectorXd> x, const std::vector<int>* warm_start) {
  const int n = w.n_;
  const int m = static_cast<int>(A.rows());
  if (H.rows() != n || H.cols() != n || g.size() != n || x.size() != n || lower.size() != n || upper.size() != n)
    throw std::invalid_argument("solve_qp: H (n x n), g, lower, upper, x (n) must match the workspace size n = " +
                                std::to_string(n));
  if (m > w.m_max_ || (m > 0 && A.cols() != n) || b.size() != m)
    throw std::invalid_argument("solve_qp: A must be m x n and b (m) with m <= m_max = " + std::to_string(w.m_max_));
  if (!H.allFinite() || !g.allFinite() || !A.allFinite() || !b.allFinite())
    throw std::invalid_argument("solve_qp: H, g, A, b must be finite");
  for (int i = 0; i < n; ++i)
    if (std::isnan(lower(i)) || std::isnan(upper(i)) || lower(i) > upper(i))
      throw std::invalid_argument("solve_qp: bounds of variable " + std::to_string(i) + " are invalid");
  if (m > n) return QpStatus::Infeasible;
  // Guess the bound set first (the warm start's, else none): in an IK loop it is usually right,
  // and the dual method below remains the exact fallback.
  w.solved_by_guess = solve_with_bound_guess(H, g, A, b, lower, upper, w, x, warm_start);
  if (w.solved_by_guess) return QpStatus::Optimal;

  Eigen::MatrixXd& J = w.J_;
  Eigen::MatrixXd& R = w.R_;
  Eigen::VectorXd &d = w.d_, &z = w.z_, &r = w.r_, &u = w.u_;
  std::vector<int>& active = w.active;
  active.assign(n, -1);
  std::fill(w.is_active_.begin(), w.is_active_.end(), 0);
  w.iterations = 0;

  w.llt_.compute(H);
  if (w.llt_.info() != Eigen::Success) return QpStatus::NotConvex;
  // J = L^-T, so that J J' = H^-1.
  J.setIdentity();
  w.llt_.matrixU().solveInPlace(J);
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
    if (std::abs(zn) <= kEps * std::max(1.0, A.row(i).squaredNorm())) {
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

  // Bound constraint c = m + 2 i + side: normal s e_i with s = +1 (lower) or -1 (upper).
  auto slack = [&](int i, int side) { return side == 0 ? x(i) - lower(i) : upper(i) - x(i); };
  w.warm_.clear();
  if (warm_start)
    for (int c : *warm_start)
      if (c >= m && c < m + 2 * n) w.warm_.push_back(c - m);

  const int max_iterations = 10 * (n + m) + 10;
  while (true) {
    if (++w.iterations > max_iterations) return QpStatus::MaxIterations;
    // Most violated inactive bound, preferring the warm-start ones.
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
    if (p < 0) break;  // all constraints hold: optimal
    const int ip = p / 2;
    const double sign = p % 2 == 0 ? 1.0 : -1.0;
    double u_plus = 0.0;
    while (true) {
      d = sign * J.row(ip).transpose();
      compute_step(q);
      // Partial (dual) step: the first active bound whose multiplier would reach zero.
      double t1 = kInf;
      int l = -1;
      for (int k = q_eq; k < q; ++k) {
        if (r(k) > 0.0 && u(k) / r(k) < t1) t1 = u(k) / r(k), l = k;
      }
      const double zn = sign * z(ip);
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
      s_p = slack(ip, p % 2);
      if (s_p >= -kFeasTol * (1.0 + std::abs(p % 2 == 0 ? lower(ip) : upper(ip)))) break;
    }
  }
  active.resize(q);
  w.multipliers.head(q) = u.head(q);
  w.objective = f;
  return QpStatus::Optimal;
}

}  // namespace dshumanoid
