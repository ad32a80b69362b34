#include "dshumanoid/learn/pc_gmm.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {

namespace {

constexpr int kMaxDim = 8;
// Fixed-capacity storage: the sampler's small matrices never touch the heap.
using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDim, 1>;
using SmallMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDim, kMaxDim>;
constexpr double kNegInf = -std::numeric_limits<double>::infinity();

[[noreturn]] void bad(const std::string& message) { throw std::invalid_argument("fit_pc_gmm: " + message); }

// Uniform in [0, 1) from 53 random bits (std::uniform_real_distribution is not portable).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// log Gamma_M(a), the multivariate gamma function.
double log_multigamma(double a, int M) {
  double r = 0.25 * M * (M - 1) * std::log(M_PI);
  for (int j = 0; j < M; ++j) r += std::lgamma(a - 0.5 * j);
  return r;
}

struct NiwPrior {
  SmallVec mu0;
  double kappa0, nu0;
  SmallMat Lambda0;
  double constant;  // log Gamma_M(nu0/2) and the Lambda0 determinant terms, shared by every cluster
  int M;
};

// Murphy 2007 eq. 266 without the data-independent -n M/2 log(pi), which is added back separately.
double niw_log_marginal_core(const NiwPrior& p, int n, const SmallVec& s, const SmallMat& SS) {
  if (n == 0) return 0.0;
  const double kn = p.kappa0 + n, vn = p.nu0 + n;
  const SmallVec mean = s / n;
  const SmallVec d = mean - p.mu0;
  SmallMat Ln = p.Lambda0 + (SS - n * mean * mean.transpose()) + (p.kappa0 * n / kn) * d * d.transpose();
  Eigen::LLT<SmallMat> llt(Ln);
  const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  return -0.5 * n * p.M * std::log(M_PI) + log_multigamma(0.5 * vn, p.M) - 0.5 * vn * logdet +
         0.5 * p.M * (std::log(p.kappa0) - std::log(kn)) + p.constant;
}

NiwPrior make_prior(const Eigen::VectorXd& mu0, double kappa0, double nu0, const Eigen::MatrixXd& Lambda0) {
  NiwPrior p;
  p.M = static_cast<int>(mu0.size());
  p.mu0 = mu0;
  p.kappa0 = kappa0;
  p.nu0 = nu0;
  p.Lambda0 = Lambda0;
  Eigen::LLT<SmallMat> llt(p.Lambda0);
  const double logdet0 = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  p.constant = -log_multigamma(0.5 * nu0, p.M) + 0.5 * nu0 * logdet0;
  return p;
}

// k nearest neighbours (excluding the point itself) of every row of Y, through a uniform grid for
// M <= 3 (cells visited ring by ring until the k-th distance is inside the ring) and brute force
// otherwise. nbr (N x k) row-major, dist alike.
void nearest_neighbours(const LpvPoints& Y, int k, std::vector<int>& nbr, std::vector<double>& dist) {
  const int N = static_cast<int>(Y.rows()), M = static_cast<int>(Y.cols());
  nbr.assign(static_cast<size_t>(N) * k, -1);
  dist.assign(static_cast<size_t>(N) * k, std::numeric_limits<double>::infinity());
  std::vector<std::pair<double, int>> heap;  // max-heap of the k best (squared distance, index)
  heap.reserve(k + 1);
  auto offer = [&](int i, int j) {
    if (i == j) return;
    const double d2 = (Y.row(i) - Y.row(j)).squaredNorm();
    if (static_cast<int>(heap.size()) < k) {
      heap.emplace_back(d2, j);
      std::push_heap(heap.begin(), heap.end());
    } else if (d2 < heap.front().first) {
      std::pop_heap(heap.begin(), heap.end());
      heap.back() = {d2, j};
      std::push_heap(heap.begin(), heap.end());
    }
  };
  auto store = [&](int i) {
    std::sort_heap(heap.begin(), heap.end());
    for (size_t a = 0; a < heap.size(); ++a) {
      nbr[static_cast<size_t>(i) * k + a] = heap[a].second;
      dist[static_cast<size_t>(i) * k + a] = std::sqrt(heap[a].first);
    }
    heap.clear();
  };
  if (M > 3 || N <= 512) {
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < N; ++j) offer(i, j);
      store(i);
    }
    return;
  }
  const Eigen::RowVectorXd lo = Y.colwise().minCoeff(), hi = Y.colwise().maxCoeff();
  const Eigen::RowVectorXd extent = (hi - lo).cwiseMax(1e-12);
  double h = std::pow(extent.prod() / N, 1.0 / M) * 2.0;
  int dims[3] = {1, 1, 1};
  long cells = 1;
  for (;;) {  // grow the cell until the dense grid has at most 4 N cells
    cells = 1;
    for (int d = 0; d < M; ++d) {
      dims[d] = std::max(1, static_cast<int>(std::ceil(extent(d) / h)));
      cells *= dims[d];
    }
    if (cells <= 4L * N) break;
    h *= 1.5;
  }
  auto cell_of = [&](int i, int* c) {
    for (int d = 0; d < M; ++d) c[d] = std::min(dims[d] - 1, static_cast<int>((Y(i, d) - lo(d)) / h));
  };
  auto flat = [&](const int* c) { return (static_cast<long>(c[2]) * dims[1] + c[1]) * dims[0] + c[0]; };
  std::vector<int> start(cells + 1, 0), order(N);
  std::vector<long> cell_index(N);
  for (int i = 0; i < N; ++i) {
    int c[3] = {0, 0, 0};
    cell_of(i, c);
    cell_index[i] = flat(c);
    ++start[cell_index[i] + 1];
  }
  for (long c = 0; c < cells; ++c) start[c + 1] += start[c];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (int i = 0; i < N; ++i) order[fill[cell_index[i]]++] = i;
  const int max_ring = std::max({dims[0], dims[1], dims[2]});
  for (int i = 0; i < N; ++i) {
    int c[3] = {0, 0, 0};
    cell_of(i, c);
    for (int r = 0; r <= max_ring; ++r) {
      int lo_c[3] = {0, 0, 0}, hi_c[3] = {0, 0, 0};
      for (int d = 0; d < M; ++d) {
        lo_c[d] = c[d] - r;
        hi_c[d] = c[d] + r;
      }
      for (int z = lo_c[2]; z <= hi_c[2]; ++z) {
        if (z < 0 || z >= dims[2]) continue;
        for (int y = lo_c[1]; y <= hi_c[1]; ++y) {
          if (y < 0 || y >= dims[1]) continue;
          for (int x = lo_c[0]; x <= hi_c[0]; ++x) {
            if (x < 0 || x >= dims[0]) continue;
            const int ring = std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])});
            if (ring != r) continue;
            const int q[3] = {x, y, z};
            const long f = flat(q);
            for (int a = start[f]; a < start[f + 1]; ++a) offer(i, order[a]);
          }
        }
      }
      // Every point in ring r + 1 or beyond is at least r h away.
      if (static_cast<int>(heap.size()) == std::min(k, N - 1) && heap.front().first <= (r * h) * (r * h)) break;
    }
    store(i);
  }
}

class DdcrpSampler {
 public:
  DdcrpSampler(const LpvPoints& Y, const std::vector<int>& nbr, const std::vector<double>& log_f, int k,
               double log_alpha, const NiwPrior& prior)
      : Y_(Y), nbr_(nbr), log_f_(log_f), k_(k), log_alpha_(log_alpha), prior_(prior),
        N_(static_cast<int>(Y.rows())), M_(static_cast<int>(Y.cols())) {
    link_.resize(N_);
    label_.resize(N_);
    first_child_.assign(N_, -1);
    next_sib_.assign(N_, -1);
    prev_sib_.assign(N_, -1);
    stamp_.assign(N_, 0);
    n_.assign(N_, 0);
    s_.assign(N_, SmallVec::Zero(M_));
    SS_.assign(N_, SmallMat::Zero(M_, M_));
    logml_.assign(N_, 0.0);
    for (int i = 0; i < N_; ++i) {  // start: everyone alone (self-links)
      link_[i] = i;
      label_[i] = i;
      n_[i] = 1;
      s_[i] = Y_.row(i).transpose();
      SS_[i] = s_[i] * s_[i].transpose();
      logml_[i] = niw_log_marginal_core(prior_, 1, s_[i], SS_[i]);
    }
    queue_.reserve(N_);
    cand_cluster_.reserve(k_ + 1);
    cand_delta_.reserve(k_ + 1);
    weights_.resize(k_ + 1);
  }

  void sweep(std::mt19937_64& rng, std::vector<int>& order) {
    for (int a = N_ - 1; a > 0; --a) std::swap(order[a], order[rng() % (a + 1)]);
    for (int i : order) resample(i, rng);
  }

  // log p(links) + sum log p(X_c) up to a constant.
  double log_posterior() const {
    double lp = 0.0;
    for (int i = 0; i < N_; ++i) {
      if (link_[i] == i) {
        lp += log_alpha_;
      } else {
        for (int a = 0; a < k_; ++a)
          if (nbr_[static_cast<size_t>(i) * k_ + a] == link_[i]) lp += log_f_[static_cast<size_t>(i) * k_ + a];
      }
    }
    for (int c = 0; c < N_; ++c)
      if (n_[c] > 0) lp += logml_[c];
    return lp;
  }

  int clusters() const {
    int K = 0;
    for (int c = 0; c < N_; ++c) K += n_[c] > 0;
    return K;
  }
  const std::vector<int>& labels() const { return label_; }

 private:
  void detach(int i) {
    const int p = link_[i];
    if (p == i) return;
    if (prev_sib_[i] >= 0) next_sib_[prev_sib_[i]] = next_sib_[i];
    else first_child_[p] = next_sib_[i];
    if (next_sib_[i] >= 0) prev_sib_[next_sib_[i]] = prev_sib_[i];
    prev_sib_[i] = next_sib_[i] = -1;
  }
  void attach(int i, int p) {
    link_[i] = p;
    if (p == i) return;
    next_sib_[i] = first_child_[p];
    prev_sib_[i] = -1;
    if (first_child_[p] >= 0) prev_sib_[first_child_[p]] = i;
    first_child_[p] = i;
  }

  void resample(int i, std::mt19937_64& rng) {
    const int c = link_[i];
    detach(i);
    // T = the points whose links lead to i: i's cluster after removing its link.
    ++current_stamp_;
    queue_.clear();
    queue_.push_back(i);
    stamp_[i] = current_stamp_;
    for (size_t h = 0; h < queue_.size(); ++h)
      for (int ch = first_child_[queue_[h]]; ch >= 0; ch = next_sib_[ch]) {
        stamp_[ch] = current_stamp_;
        queue_.push_back(ch);
      }
    const bool on_cycle = stamp_[c] == current_stamp_;  // then removing the link splits nothing
    int zT = label_[i];
    if (!on_cycle) {  // split T off its cluster
      const int z = zT;
      zT = free_id(z);
      n_[zT] = 0;
      s_[zT].setZero();
      SS_[zT].setZero();
      for (int t : queue_) {
        const auto y = Y_.row(t).transpose();
        n_[zT] += 1;
        s_[zT] += y;
        SS_[zT] += y * y.transpose();
        label_[t] = zT;
      }
      n_[z] -= n_[zT];
      s_[z] -= s_[zT];
      SS_[z] -= SS_[zT];
      logml_[z] = niw_log_marginal_core(prior_, n_[z], s_[z], SS_[z]);
      logml_[zT] = niw_log_marginal_core(prior_, n_[zT], s_[zT], SS_[zT]);
    }
    // Candidate links: self, and the neighbours (merge terms cached per distinct cluster).
    cand_cluster_.clear();
    cand_delta_.clear();
    weights_[0] = log_alpha_;
    double best = weights_[0];
    for (int a = 0; a < k_; ++a) {
      const size_t e = static_cast<size_t>(i) * k_ + a;
      const int j = nbr_[e];
      double w = log_f_[e];
      if (j < 0 || w == kNegInf) {
        weights_[a + 1] = kNegInf;
        continue;
      }
      const int zj = label_[j];
      if (zj != zT) w += merge_delta(zT, zj);
      weights_[a + 1] = w;
      best = std::max(best, w);
    }
    double total = 0.0;
    for (int a = 0; a <= k_; ++a) total += weights_[a] == kNegInf ? 0.0 : std::exp(weights_[a] - best);
    double u = uniform01(rng) * total;
    int pick = 0;
    for (int a = 0; a <= k_; ++a) {
      if (weights_[a] == kNegInf) continue;
      u -= std::exp(weights_[a] - best);
      pick = a;
      if (u <= 0.0) break;
    }
    const int j = pick == 0 ? i : nbr_[static_cast<size_t>(i) * k_ + pick - 1];
    attach(i, j);
    const int zj = label_[j];
    if (zj != zT) {  // merge T into j's cluster
      n_[zj] += n_[zT];
      s_[zj] += s_[zT];
      SS_[zj] += SS_[zT];
      logml_[zj] = niw_log_marginal_core(prior_, n_[zj], s_[zj], SS_[zj]);
      for (int t : queue_) label_[t] = zj;
      n_[zT] = 0;
      free_ids_.push_back(zT);
    }
  }

  double merge_delta(int zT, int zj) {
    for (size_t a = 0; a < cand_cluster_.size(); ++a)
      if (cand_cluster_[a] == zj) return cand_delta_[a];
    const double merged = niw_log_marginal_core(prior_, n_[zT] + n_[zj], s_[zT] + s_[zj], SS_[zT] + SS_[zj]);
    const double d = merged - logml_[zT] - logml_[zj];
    cand_cluster_.push_back(zj);
    cand_delta_.push_back(d);
    return d;
  }

  int free_id(int avoid) {
    if (free_ids_.empty()) {  // ids are 0..N-1 and at most N clusters exist, so one is unused
      for (int c = 0; c < N_; ++c)
        if (n_[c] == 0 && c != avoid) free_ids_.push_back(c);
    }
    const int id = free_ids_.back();
    free_ids_.pop_back();
    return id;
  }

  const LpvPoints& Y_;
  const std::vector<int>& nbr_;
  const std::vector<double>& log_f_;
  const int k_;
  const double log_alpha_;
  const NiwPrior& prior_;
  const int N_, M_;
  std::vector<int> link_, label_, first_child_, next_sib_, prev_sib_, stamp_, queue_, free_ids_;
  int current_stamp_ = 0;
  std::vector<int> n_;
  std::vector<SmallVec> s_;
  std::vector<SmallMat> SS_;
  std::vector<double> logml_;
  std::vector<int> cand_cluster_;
  std::vector<double> cand_delta_;
  std::vector<double> weights_;
};

// Renumbers labels 0..K-1 by first appearance; returns K.
int renumber(std::vector<int>& labels) {
  std::vector<int> map(labels.size(), -1);
  int K = 0;
  for (int& l : labels) {
    if (map[l] < 0) map[l] = K++;
    l = map[l];
  }
  return K;
}

}  // namespace

double niw_log_marginal(int n, const Eigen::Ref<const Eigen::VectorXd>& s, const Eigen::Ref<const Eigen::MatrixXd>& SS,
                        const Eigen::Ref<const Eigen::VectorXd>& mu0, double kappa0, double nu0,
                        const Eigen::Ref<const Eigen::MatrixXd>& Lambda0) {
  const int M = static_cast<int>(mu0.size());
  if (M < 1 || M > kMaxDim) throw std::invalid_argument("niw_log_marginal: dimension must be 1..8, got " + std::to_string(M));
  if (s.size() != M || SS.rows() != M || SS.cols() != M || Lambda0.rows() != M || Lambda0.cols() != M)
    throw std::invalid_argument("niw_log_marginal: s (M), SS (M x M) and Lambda0 (M x M) must match mu0 (M)");
  if (n < 0 || !(kappa0 > 0) || !(nu0 > M - 1))
    throw std::invalid_argument("niw_log_marginal: need n >= 0, kappa0 > 0, nu0 > M - 1");
  const NiwPrior p = make_prior(mu0, kappa0, nu0, Lambda0);
  return niw_log_marginal_core(p, n, SmallVec(s), SmallMat(SS));
}

PcGmmResult fit_pc_gmm(const Eigen::Ref<const LpvPoints>& X, const Eigen::Ref<const LpvPoints>& Xdot,
                       const PcGmmSettings& settings) {
  const int N = static_cast<int>(X.rows()), M = static_cast<int>(X.cols());
  if (Xdot.rows() != X.rows() || Xdot.cols() != X.cols()) {
    std::ostringstream os;
    os << "positions are " << N << " x " << M << " but velocities are " << Xdot.rows() << " x " << Xdot.cols();
    bad(os.str());
  }
  if (M < 1 || M > kMaxDim) bad("the dimension M must be 1..8, got " + std::to_string(M));
  if (N < 2) bad("need at least 2 points, got " + std::to_string(N));
  require_finite(X, "fit_pc_gmm: positions");
  require_finite(Xdot, "fit_pc_gmm: velocities");
  const PcGmmSettings& s = settings;
  if (!(s.alpha > 0) || !std::isfinite(s.alpha)) bad("alpha must be > 0, got " + std::to_string(s.alpha));
  if (!(s.length_scale >= 0) || !std::isfinite(s.length_scale))
    bad("length_scale must be >= 0 (0 = auto), got " + std::to_string(s.length_scale));
  if (s.neighbours < 1) bad("neighbours must be >= 1, got " + std::to_string(s.neighbours));
  if (s.sweeps < 1) bad("sweeps must be >= 1, got " + std::to_string(s.sweeps));
  if (!(s.kappa0 > 0)) bad("kappa0 must be > 0, got " + std::to_string(s.kappa0));
  if (!(s.prior_spread > 0) || !std::isfinite(s.prior_spread))
    bad("prior_spread must be > 0, got " + std::to_string(s.prior_spread));
  if (s.min_cluster_size < 0) bad("min_cluster_size must be >= 0, got " + std::to_string(s.min_cluster_size));

  if (s.max_points < 0) bad("max_points must be >= 0 (0 = all), got " + std::to_string(s.max_points));
  if (!(s.direction_weight >= 0) || !std::isfinite(s.direction_weight))
    bad("direction_weight must be >= 0, got " + std::to_string(s.direction_weight));
  if (s.direction_weight > 0 && 2 * M > kMaxDim)
    bad("direction_weight > 0 needs M <= 4 (the sampler's features are 2 M <= 8), got M = " + std::to_string(M));

  // Centre and scale by one factor: tr(cov Y) / M = 1.
  const Eigen::RowVectorXd centre = X.colwise().mean();
  const double variance = (X.rowwise() - centre).squaredNorm() / (static_cast<double>(N) * M);
  const double scale = variance > 0 ? std::sqrt(variance) : 1.0;
  const int stride = s.max_points > 0 && N > s.max_points ? (N + s.max_points - 1) / s.max_points : 1;
  const int n = (N + stride - 1) / stride;  // sampled rows 0, stride, 2 stride, ...
  LpvPoints Y(n, M), U(n, M);               // centred, scaled positions; unit velocity directions (0 if zero)
  for (int a = 0; a < n; ++a) {
    Y.row(a) = (X.row(a * stride) - centre) / scale;
    U.row(a) = Xdot.row(a * stride);
    const double norm = U.row(a).norm();
    if (norm > 0) U.row(a) /= norm;
  }

  const int k = std::min(s.neighbours, std::max(1, n - 1));
  std::vector<int> nbr;
  std::vector<double> dist;
  if (n > 1) nearest_neighbours(Y, k, nbr, dist);
  else nbr.assign(k, -1), dist.assign(k, std::numeric_limits<double>::infinity());
  double l_y = s.length_scale * scale;  // length scale in Y units
  if (l_y == 0.0) {
    double sum = 0.0;
    long count = 0;
    for (double d : dist)
      if (std::isfinite(d)) {
        sum += d;
        ++count;
      }
    const double mean = count > 0 ? sum / count : 0.0;
    l_y = mean > 0 ? 1.0 / mean : 1.0;
  }
  std::vector<double> log_f(nbr.size(), kNegInf);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < k; ++a) {
      const size_t e = static_cast<size_t>(i) * k + a;
      if (nbr[e] < 0) continue;
      const double cosine = U.row(i).dot(U.row(nbr[e]));
      const double direction = 0.5 * (1.0 + cosine);
      if (direction > 1e-12) log_f[e] = -l_y * dist[e] + std::log(direction);
    }

  // Likelihood features: positions, and with direction_weight > 0 also the scaled unit velocities.
  const int D = s.direction_weight > 0 ? 2 * M : M;
  if (s.nu0 != 0.0 && !(s.nu0 > D - 1))
    bad("nu0 must be > D - 1 = " + std::to_string(D - 1) + " (D = " + std::to_string(D) +
        " features: M, or 2 M with direction_weight > 0) or 0 = auto, got " + std::to_string(s.nu0));
  LpvPoints F(n, D);
  F.leftCols(M) = Y;
  if (D > M) F.rightCols(M) = s.direction_weight * U;
  const double nu0 = s.nu0 == 0.0 ? std::max(D + 2.0, n / 10.0) : s.nu0;
  const NiwPrior prior = make_prior(Eigen::VectorXd::Zero(D), s.kappa0, nu0,
                                    Eigen::MatrixXd::Identity(D, D) *
                                        (s.prior_spread * s.prior_spread * (nu0 - D - 1 > 0 ? nu0 - D - 1 : 1.0)));
  DdcrpSampler sampler(F, nbr, log_f, k, std::log(s.alpha), prior);
  std::mt19937_64 rng(s.seed);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;

  PcGmmResult result;
  result.length_scale = l_y / scale;
  result.log_posterior.resize(s.sweeps);
  std::vector<int> best_labels;
  double best_lp = kNegInf;
  for (int sweep = 0; sweep < s.sweeps; ++sweep) {
    sampler.sweep(rng, order);
    const double lp = sampler.log_posterior();
    result.log_posterior(sweep) = lp;
    result.clusters_per_sweep.push_back(sampler.clusters());
    if (lp > best_lp) {
      best_lp = lp;
      best_labels = sampler.labels();
      result.best_sweep = sweep;
    }
  }

  // Absorb small clusters into the cluster of their nearest neighbour outside them.
  std::vector<int> labels = best_labels;
  int K = renumber(labels);
  const int min_size = s.min_cluster_size > 0 ? s.min_cluster_size : std::max(M + 2, n / 100);
  for (;;) {
    std::vector<int> size(K, 0);
    for (int l : labels) ++size[l];
    int smallest = -1;
    for (int c = 0; c < K; ++c)
      if (size[c] < min_size && (smallest < 0 || size[c] < size[smallest])) smallest = c;
    if (smallest < 0 || K == 1) break;
    int target = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (labels[i] != smallest) continue;
      for (int j = 0; j < n; ++j) {
        if (labels[j] == smallest) continue;
        const double d = (Y.row(i) - Y.row(j)).squaredNorm();
        if (d < best_d) {
          best_d = d;
          target = labels[j];
        }
      }
    }
    for (int& l : labels)
      if (l == smallest) l = target;
    K = renumber(labels);
  }

  // Rows the sampler did not see take the label of the nearest sampled row.
  result.K = K;
  result.labels.resize(N);
  for (int i = 0; i < N; ++i) {
    if (i % stride == 0) {
      result.labels(i) = labels[i / stride];
      continue;
    }
    const Eigen::RowVectorXd y = (X.row(i) - centre) / scale;
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int a = 0; a < n; ++a) {
      const double d = (Y.row(a) - y).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = a;
      }
    }
    result.labels(i) = labels[best];
  }
  labels.assign(result.labels.data(), result.labels.data() + N);
  result.priors = Eigen::VectorXd::Zero(K);
  result.mu = Eigen::MatrixXd::Zero(M, K);
  result.sigma.assign(K, Eigen::MatrixXd::Zero(M, M));
  for (int i = 0; i < N; ++i) {
    result.priors(labels[i]) += 1.0;
    result.mu.col(labels[i]) += X.row(i).transpose();
  }
  for (int c = 0; c < K; ++c) result.mu.col(c) /= result.priors(c);
  for (int i = 0; i < N; ++i) {
    const Eigen::VectorXd d = X.row(i).transpose() - result.mu.col(labels[i]);
    result.sigma[labels[i]] += d * d.transpose();
  }
  const double ridge = 1e-6 * variance;  // keeps a cluster of collinear points positive definite
  for (int c = 0; c < K; ++c) {
    result.sigma[c] /= result.priors(c);
    result.sigma[c] = 0.5 * (result.sigma[c] + result.sigma[c].transpose()).eval();
    result.sigma[c].diagonal().array() += ridge > 0 ? ridge : 1e-12;
  }
  result.priors /= N;
  return result;
}

}  // namespace dshumanoid
