// dshumanoid._core.learn: trajectory metrics of learn/trajectory_metrics.hpp (DTW distance, LPV-DS
// rollouts from demonstration starts). Sequences are float64 arrays (N, M), points as rows; a 1-D
// array (N,) is read as N points of one coordinate. The loops run in C++ with the GIL released.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dshumanoid/learn/trajectory_metrics.hpp"
#include "ndarray_rows.hpp"
#include "signals.hpp"

namespace py = pybind11;
using namespace dshumanoid;

namespace {

using dshumanoid_bindings::Array;
using dshumanoid_bindings::shape_of;

// A (N, M) or (N,) float array as a row-major map; the array must outlive the map.
struct PointsArg {
  Array array;
  Eigen::Map<const LpvPoints> map;
};

PointsArg as_points(const py::handle& obj, const std::string& name) {
  Array a = Array::ensure(obj);
  if (!a) throw std::invalid_argument(name + " must be a float array of shape (N, M) or (N,)");
  if (a.ndim() == 1) {
    Eigen::Map<const LpvPoints> map(a.data(), a.shape(0), 1);
    return {std::move(a), map};
  }
  if (a.ndim() != 2) throw std::invalid_argument(name + " must have shape (N, M) or (N,), got " + shape_of(a));
  Eigen::Map<const LpvPoints> map(a.data(), a.shape(0), a.shape(1));
  return {std::move(a), map};
}

std::vector<PointsArg> as_points_list(const py::sequence& seq, const std::string& name) {
  std::vector<PointsArg> out;
  out.reserve(seq.size());
  for (size_t i = 0; i < seq.size(); ++i) out.push_back(as_points(seq[i], name + "[" + std::to_string(i) + "]"));
  return out;
}

int window_arg(const std::optional<int>& window) {
  if (window && *window < 0)
    throw std::invalid_argument("window is " + std::to_string(*window) + ", expected >= 0 or None (no window)");
  return window ? *window : kDtwNoWindow;
}

py::list to_list(const std::vector<LpvPoints>& paths) {
  py::list out;
  for (const auto& p : paths) out.append(py::cast(p));
  return out;
}

}  // namespace

void bind_learn_metrics(py::module_& m) {
  // ---- trajectory metrics (learn/trajectory_metrics.hpp), issue 6
  m.def(
      "dtw_distance",
      [](const py::object& s, const py::object& t, std::optional<int> window) {
        const PointsArg S = as_points(s, "s"), T = as_points(t, "t");
        const int w = window_arg(window);
        py::gil_scoped_release release;
        return dtw_distance(S.map, T.map, w);
      },
      py::arg("s"), py::arg("t"), py::arg("window") = py::none(),
      "Dynamic time warping distance between s (n_s, M) and t (n_t, M): the sum of the Euclidean costs\n"
      "|s_i - t_j| along the optimal warping path (Sakoe & Chiba 1978), in the units of the points.\n"
      "window: Sakoe-Chiba half-width (cells with |i - j| <= max(window, |n_s - n_t|)), None = no band.\n"
      "Symmetric; 0 for identical sequences. ValueError for empty input, differing M, NaN/Inf.");
  m.def(
      "dtw_distances",
      [](const py::sequence& s, const py::sequence& t, std::optional<int> window) {
        if (s.size() != t.size())
          throw std::invalid_argument("dtw_distances: " + std::to_string(s.size()) + " sequences in s but " +
                                      std::to_string(t.size()) + " in t (pairs s[i], t[i])");
        const std::vector<PointsArg> S = as_points_list(s, "s"), T = as_points_list(t, "t");
        const int w = window_arg(window);
        Array out({static_cast<py::ssize_t>(S.size())});
        double* o = out.mutable_data();
        {
          py::gil_scoped_release release;
          for (size_t i = 0; i < S.size(); ++i) {
            try {
              o[i] = dtw_distance(S[i].map, T[i].map, w);
            } catch (const std::invalid_argument& e) {
              throw std::invalid_argument("dtw_distances: pair " + std::to_string(i) + ": " + e.what());
            }
          }
        }
        return out;
      },
      py::arg("s"), py::arg("t"), py::arg("window") = py::none(),
      "DTW distance of each pair (s[i], t[i]) of two equally long lists of sequences: (n_pairs,).\n"
      "Same definition and window as dtw_distance; errors name the pair index.");
  m.def(
      "lpv_rollouts",
      [](const LpvDS& ds, const py::object& starts, double dt, int max_steps, double tolerance) {
        const PointsArg S = as_points(starts, "starts");
        std::vector<LpvPoints> paths;
        {
          py::gil_scoped_release release;
          paths = lpv_rollouts(ds, S.map, dt, max_steps, tolerance, dshumanoid_bindings::python_signal_poll());
        }
        return to_list(paths);
      },
      py::arg("ds"), py::arg("starts"), py::arg("dt") = 0.01, py::arg("max_steps") = 3000,
      py::arg("tolerance") = 1e-3,
      "Explicit-Euler rollouts of an LpvDS from each row of starts (n, M), step dt [s]: a list of n\n"
      "trajectories (n_i, M) including their start, each stopping at the first state within tolerance\n"
      "of the attractor (its last row) or after max_steps steps (LpvDS.rollout per start).");
  m.def(
      "evaluate_rollouts",
      [](const LpvDS& ds, const py::sequence& demos, double dt, int max_steps, double tolerance, int start_index,
         std::optional<int> dtw_window, bool compare_from_start) {
        std::vector<LpvPoints> D;
        {
          const std::vector<PointsArg> args = as_points_list(demos, "demos");
          for (const auto& a : args) D.emplace_back(a.map);
        }
        RolloutSettings settings;
        settings.dt = dt;
        settings.max_steps = max_steps;
        settings.tolerance = tolerance;
        settings.start_index = start_index;
        settings.dtw_window = window_arg(dtw_window);
        settings.compare_from_start = compare_from_start;
        settings.poll = dshumanoid_bindings::python_signal_poll();
        RolloutEvaluation r;
        {
          py::gil_scoped_release release;
          r = evaluate_rollouts(ds, D, settings);
        }
        py::dict out;
        out["rollouts"] = to_list(r.rollouts);
        out["dtw"] = r.dtw;
        out["final_distance"] = r.final_distance;
        out["steps"] = r.steps;
        out["converged"] = py::array(py::cast(r.converged)).attr("astype")("bool");
        return out;
      },
      py::arg("ds"), py::arg("demos"), py::kw_only(), py::arg("dt") = 0.01, py::arg("max_steps") = 3000,
      py::arg("tolerance") = 1e-3, py::arg("start_index") = 19, py::arg("dtw_window") = 20,
      py::arg("compare_from_start") = false,
      "The ds-opt LASA protocol for one DS: a rollout (dt [s], at most max_steps steps, stopping within\n"
      "tolerance of x*) from row start_index (0-based; 19 = the 20th point) of every demo (n_i, M), scored\n"
      "by DTW (window dtw_window, None = no band) against the whole demo, or against its rows from\n"
      "start_index on with compare_from_start=True. Returns a dict: rollouts (list of (n_i, M)), dtw (n,),\n"
      "final_distance (n,) = |x_last - x*|, steps (n,) int, converged (n,) bool (final distance < tolerance).\n"
      "ValueError naming the demo for a wrong M, NaN/Inf, a demo of <= start_index points.");
}
