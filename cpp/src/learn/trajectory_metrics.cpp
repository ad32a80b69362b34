#include "dshumanoid/learn/trajectory_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace dshumanoid {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Throws naming the sequence and the first row holding a NaN/Inf.
void check_finite_rows(const Eigen::Ref<const LpvPoints>& X, const std::string& what) {
  if (X.allFinite()) return;
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    if (!X.row(r).allFinite())
      throw std::invalid_argument(what + " row " + std::to_string(r) + " is not finite (NaN or Inf)");
}

// Euclidean distance between two points of kM coordinates (kM = Eigen::Dynamic: m coordinates).
template <int kM>
inline double point_distance(const double* a, const double* b, int m) {
  double sum = 0.0;
  const int n = kM == Eigen::Dynamic ? m : kM;
  for (int k = 0; k < n; ++k) {
    const double d = a[k] - b[k];
    sum += d * d;
  }
  return std::sqrt(sum);
}

// The recursion of the header comment on two rolling rows of D (prev = row i-1, cur = row i).
// Only the band [lo - 1, hi + 1] of a row is read by the next one, so only that part is written:
// the band cells, plus +inf just outside it. The costs of a row are computed first in their own
// loop (independent square roots, which the compiler vectorises); the min-recursion that follows
// is a serial chain through cur[j - 1]. This halves the time of a wide band.
template <int kM>
double dtw_rows(const double* s, Eigen::Index ns, const double* t, Eigen::Index nt, int m, Eigen::Index w) {
  std::vector<double> prev(static_cast<size_t>(nt) + 1, kInf), cur(static_cast<size_t>(nt) + 1, kInf);
  std::vector<double> cost(static_cast<size_t>(nt) + 1, 0.0);
  prev[0] = 0.0;
  for (Eigen::Index i = 1; i <= ns; ++i) {
    const Eigen::Index lo = std::max<Eigen::Index>(1, i - w), hi = std::min<Eigen::Index>(nt, i + w);
    const double* si = s + (i - 1) * m;
    for (Eigen::Index j = lo; j <= hi; ++j) cost[j] = point_distance<kM>(si, t + (j - 1) * m, m);
    cur[lo - 1] = kInf;  // D(i, lo - 1) is outside the band (or D(i, 0))
    double left = kInf;  // cur[j - 1], kept in a register
    for (Eigen::Index j = lo; j <= hi; ++j) {
      left = cost[j] + std::min(std::min(prev[j], prev[j - 1]), left);
      cur[j] = left;
    }
    if (hi + 1 <= nt) cur[hi + 1] = kInf;
    std::swap(prev, cur);
  }
  return prev[nt];
}

}  // namespace

double dtw_distance(const Eigen::Ref<const LpvPoints>& s, const Eigen::Ref<const LpvPoints>& t, int window) {
  const std::string tag = "dtw_distance";
  if (s.rows() == 0 || t.rows() == 0)
    throw std::invalid_argument(tag + ": empty sequence (s has " + std::to_string(s.rows()) + " points, t has " +
                                std::to_string(t.rows()) + ")");
  if (s.cols() != t.cols())
    throw std::invalid_argument(tag + ": s has " + std::to_string(s.cols()) + " coordinates per point, t has " +
                                std::to_string(t.cols()));
  if (s.cols() == 0) throw std::invalid_argument(tag + ": points have 0 coordinates");
  if (window < kDtwNoWindow)
    throw std::invalid_argument(tag + ": window is " + std::to_string(window) + ", expected >= 0 or -1 (no window)");
  check_finite_rows(s, tag + ": s");
  check_finite_rows(t, tag + ": t");
  const Eigen::Index ns = s.rows(), nt = t.rows();
  // Widened to |n_s - n_t| so that (n_s, n_t) is reachable; -1 = the whole matrix.
  const Eigen::Index w = window == kDtwNoWindow ? std::max(ns, nt)
                                                : std::max<Eigen::Index>(window, std::abs(ns - nt));
  const int m = static_cast<int>(s.cols());
  // Contiguous row-major copies only when the Refs are strided views (a Ref of a RowMajor matrix
  // has a unit inner stride, so only the outer stride can differ from m).
  const LpvPoints s_copy = s.outerStride() == m ? LpvPoints() : LpvPoints(s);
  const LpvPoints t_copy = t.outerStride() == m ? LpvPoints() : LpvPoints(t);
  const double* sp = s.outerStride() == m ? s.data() : s_copy.data();
  const double* tp = t.outerStride() == m ? t.data() : t_copy.data();
  switch (m) {
    case 2: return dtw_rows<2>(sp, ns, tp, nt, m, w);
    case 3: return dtw_rows<3>(sp, ns, tp, nt, m, w);
    default: return dtw_rows<Eigen::Dynamic>(sp, ns, tp, nt, m, w);
  }
}

std::vector<LpvPoints> lpv_rollouts(const LpvDS& ds, const Eigen::Ref<const LpvPoints>& starts, double dt,
                                    int max_steps, double tolerance, const std::function<void()>& poll) {
  if (starts.cols() != ds.M())
    throw std::invalid_argument("lpv_rollouts: starts must have M = " + std::to_string(ds.M()) +
                                " columns, got " + std::to_string(starts.cols()));
  std::vector<LpvPoints> out;
  out.reserve(static_cast<size_t>(starts.rows()));
  for (Eigen::Index r = 0; r < starts.rows(); ++r) {
    try {
      out.push_back(ds.integrate(starts.row(r).transpose(), dt, max_steps, tolerance, poll));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("lpv_rollouts: start " + std::to_string(r) + ": " + e.what());
    } catch (const std::runtime_error& e) {
      throw std::runtime_error("lpv_rollouts: start " + std::to_string(r) + ": " + e.what());
    }
  }
  return out;
}

RolloutEvaluation evaluate_rollouts(const LpvDS& ds, const std::vector<LpvPoints>& demos,
                                    const RolloutSettings& settings) {
  const std::string tag = "evaluate_rollouts";
  if (demos.empty()) throw std::invalid_argument(tag + ": no demonstrations");
  if (settings.start_index < 0)
    throw std::invalid_argument(tag + ": start_index is " + std::to_string(settings.start_index) + ", expected >= 0");
  if (settings.dtw_window < kDtwNoWindow)
    throw std::invalid_argument(tag + ": dtw_window is " + std::to_string(settings.dtw_window) +
                                ", expected >= 0 or -1 (no window)");
  // Validate every demo before rolling anything out.
  for (size_t d = 0; d < demos.size(); ++d) {
    const std::string demo = tag + ": demo " + std::to_string(d);
    if (demos[d].cols() != ds.M())
      throw std::invalid_argument(demo + " has " + std::to_string(demos[d].cols()) + " columns, expected M = " +
                                  std::to_string(ds.M()));
    if (demos[d].rows() <= settings.start_index)
      throw std::invalid_argument(demo + " has " + std::to_string(demos[d].rows()) +
                                  " points, needs more than start_index = " + std::to_string(settings.start_index));
    check_finite_rows(demos[d], demo);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(demos.size());
  RolloutEvaluation out;
  out.rollouts.reserve(demos.size());
  out.dtw.resize(n);
  out.final_distance.resize(n);
  out.steps.resize(n);
  out.converged.resize(n);
  for (Eigen::Index d = 0; d < n; ++d) {
    const LpvPoints& demo = demos[static_cast<size_t>(d)];
    const Eigen::VectorXd x0 = demo.row(settings.start_index).transpose();
    try {
      out.rollouts.push_back(ds.integrate(x0, settings.dt, settings.max_steps, settings.tolerance, settings.poll));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(tag + ": demo " + std::to_string(d) + ": " + e.what());
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(tag + ": demo " + std::to_string(d) + ": " + e.what());
    }
    const LpvPoints& path = out.rollouts.back();
    const Eigen::Index first = settings.compare_from_start ? settings.start_index : 0;
    out.dtw(d) = dtw_distance(path, demo.bottomRows(demo.rows() - first), settings.dtw_window);
    out.final_distance(d) = (path.row(path.rows() - 1).transpose() - ds.attractor()).norm();
    out.steps(d) = static_cast<int>(path.rows() - 1);
    out.converged(d) = out.final_distance(d) < settings.tolerance ? 1 : 0;
  }
  return out;
}

}  // namespace dshumanoid
