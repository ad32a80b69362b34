#pragma once
// Trajectory metrics for learned DS (issue 6): the dynamic time warping (DTW) distance between a
// rollout and a demonstration, and LPV-DS rollouts from the demonstrations' start points scored
// with it, as in the LASA protocol of ds-opt (rollouts dt 0.01 s, at most 3000 steps, from the
// 20th point of each demo; DTW window max(20, |n_s - n_t|)).
//
// DTW (Sakoe & Chiba 1978, "Dynamic programming algorithm optimization for spoken word
// recognition"; the windowed form used by ds-opt's evaluation):
//
//   D(0, 0) = 0,  D(i, 0) = D(0, j) = +inf                            (i, j >= 1)
//   D(i, j) = |s_i - t_j| + min(D(i-1, j), D(i, j-1), D(i-1, j-1))    for |i - j| <= w
//   D(i, j) = +inf                                                    for |i - j| >  w
//   dtw(s, t) = D(n_s, n_t),   w = max(window, |n_s - n_t|)
//
// with the Euclidean cost between points (rows). The window is widened to |n_s - n_t| so that a
// warping path always exists; the distance is the sum of the costs along the optimal path, in the
// units of the points. It is symmetric, dtw(s, t) = dtw(t, s), and 0 for identical sequences.
// Memory O(n_t) (two rows of D), time O(n_s * min(n_t, 2 w + 1)).

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "dshumanoid/ds/lpv_ds.hpp"

namespace dshumanoid {

/// window value meaning "no Sakoe-Chiba band" (every cell of D reachable).
constexpr int kDtwNoWindow = -1;

/// DTW distance between s (n_s x M) and t (n_t x M), points as rows (see the header comment).
/// window >= 0 is the band half-width (widened to |n_s - n_t|), kDtwNoWindow (-1) for none.
/// std::invalid_argument for an empty sequence, differing M, M = 0, a NaN/Inf entry (naming the
/// sequence and row) or window < -1.
double dtw_distance(const Eigen::Ref<const LpvPoints>& s, const Eigen::Ref<const LpvPoints>& t,
                    int window = kDtwNoWindow);

/// Settings of the rollout evaluation; defaults from the ds-opt LASA protocol (facts file).
struct RolloutSettings {
  double dt = 0.01;               // explicit-Euler step [s]
  int max_steps = 3000;           // steps at most per rollout
  double tolerance = 1e-3;        // stop once |x - x*| < tolerance [state units]
  int start_index = 19;           // a rollout starts at demo row start_index (0-based: the 20th point)
  int dtw_window = 20;            // Sakoe-Chiba half-width (widened to |n_s - n_t|); -1 = none
  bool compare_from_start = false;  // DTW against the whole demo (false, as the reference evaluation
                                    // code does) or only its rows start_index.. (true)
  std::function<void()> poll;       // run about every 20 ms by the rollouts (LpvDS::integrate), e.g. Ctrl-C
};

/// Rollouts of one DS from every demonstration and their scores (one entry per demonstration).
struct RolloutEvaluation {
  std::vector<LpvPoints> rollouts;  // trajectory (n_i x M) including its start point
  Eigen::VectorXd dtw;              // DTW distance rollout <-> demo (n_demos) [state units]
  Eigen::VectorXd final_distance;   // |x_last - x*| (n_demos) [state units]
  Eigen::VectorXi steps;            // Euler steps taken (n_demos)
  Eigen::VectorXi converged;        // 1 when the rollout ended within tolerance of x* (n_demos)
};

/// Explicit-Euler rollouts of ds from each row of starts (n x M): LpvDS::integrate per start.
std::vector<LpvPoints> lpv_rollouts(const LpvDS& ds, const Eigen::Ref<const LpvPoints>& starts, double dt,
                                    int max_steps, double tolerance,
                                    const std::function<void()>& poll = {});

/// Rolls ds out from row settings.start_index of every demonstration (n_i x M, n_i > start_index)
/// and scores each rollout against its demo. std::invalid_argument naming the demo index for a
/// wrong size, NaN/Inf or a demo too short; std::runtime_error (naming the demo) if a rollout
/// diverges (only possible for a DS built unchecked).
RolloutEvaluation evaluate_rollouts(const LpvDS& ds, const std::vector<LpvPoints>& demos,
                                    const RolloutSettings& settings = {});

}  // namespace dshumanoid
