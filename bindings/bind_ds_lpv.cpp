// dshumanoid._core.ds.LpvDS: the LPV-DS of eq. 19 (cpp/include/dshumanoid/ds/lpv_ds.hpp) and its
// model files (lpv_ds_io.hpp). NumPy in and out, points as rows; batches are looped in C++ with
// the GIL released.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/lpv_ds.hpp"
#include "dshumanoid/ds/lpv_ds_io.hpp"
#include "ndarray_rows.hpp"
#include "signals.hpp"

namespace py = pybind11;
using namespace dshumanoid;

namespace {

using dshumanoid_bindings::Array;
using dshumanoid_bindings::shape_of;
using dshumanoid_bindings::stack_square;

std::string dims(std::initializer_list<long> d, const char* names) {
  std::string s = std::string(names) + " = (";
  bool first = true;
  for (long v : d) {
    s += (first ? "" : ", ") + std::to_string(v);
    first = false;
  }
  return s + (d.size() == 1 ? ",)" : ")");
}

void require_shape(const Array& a, std::initializer_list<long> expected, const char* field, const char* names,
                   const char* note = "") {
  bool ok = a.ndim() == static_cast<py::ssize_t>(expected.size());
  size_t i = 0;
  for (long v : expected) ok = ok && a.shape(i++) == v;
  if (!ok)
    throw std::invalid_argument(std::string("LpvDS: ") + field + " must have shape " + dims(expected, names) + note +
                                ", got " + shape_of(a));
}

// One scratch workspace per Python thread for the single-point calls (resized per model size).
LpvDsWorkspace& workspace() {
  thread_local LpvDsWorkspace ws;
  return ws;
}

LpvDS make_lpv_ds(const Array& priors, const Array& mu, const Array& sigma, const Array& A, const Array& attractor,
                  const py::object& P, const std::string& name, bool check_stability, const py::object& starts) {
  if (priors.ndim() != 1)
    throw std::invalid_argument("LpvDS: priors must have shape (K,), got " + shape_of(priors));
  if (attractor.ndim() != 1)
    throw std::invalid_argument("LpvDS: attractor must have shape (M,), got " + shape_of(attractor));
  const long K = static_cast<long>(priors.shape(0)), M = static_cast<long>(attractor.shape(0));
  require_shape(mu, {K, M}, "mu", "(K, M)", " (one row per component)");
  require_shape(sigma, {K, M, M}, "sigma", "(K, M, M)");
  require_shape(A, {K, M, M}, "A", "(K, M, M)");
  LpvDsParameters p;
  p.name = name;
  p.priors = Eigen::Map<const Eigen::VectorXd>(priors.data(), K);
  p.attractor = Eigen::Map<const Eigen::VectorXd>(attractor.data(), M);
  p.mu = Eigen::Map<const LpvPoints>(mu.data(), K, M).transpose();
  for (long k = 0; k < K; ++k) {
    p.sigma.push_back(Eigen::Map<const LpvPoints>(sigma.data() + k * M * M, M, M));
    p.A.push_back(Eigen::Map<const LpvPoints>(A.data() + k * M * M, M, M));
  }
  if (!P.is_none()) {
    const Array Pa = Array::ensure(P);
    if (!Pa) throw std::invalid_argument("LpvDS: P must be a float array of shape (M, M) or None");
    require_shape(Pa, {M, M}, "P", "(M, M)");
    p.P = Eigen::Map<const LpvPoints>(Pa.data(), M, M);
  }
  if (!starts.is_none()) {
    const Array S = Array::ensure(starts);
    if (!S) throw std::invalid_argument("LpvDS: starts must be a float array of shape (n, M) or None");
    if (S.size() != 0) {
      if (S.ndim() != 2 || S.shape(1) != M)
        throw std::invalid_argument("LpvDS: starts must have shape (n, M) with M = " + std::to_string(M) + ", got " +
                                    shape_of(S));
      p.starts = Eigen::Map<const LpvPoints>(S.data(), S.shape(0), M);
    }
  }
  return LpvDS(std::move(p), check_stability);
}

[[noreturn]] void bad_points(const LpvDS& ds, const Array& x, const char* what) {
  throw std::invalid_argument(std::string("LpvDS.") + what + ": x must have shape (M,) or (N, M) with M = " +
                              std::to_string(ds.M()) + ", got " + shape_of(x));
}

// f applied to (M,) -> (cols,) or (N, M) -> (N, cols) through the batch function.
[[noreturn]] void overflow(const char* what, long row, double x_norm) {
  throw std::invalid_argument(std::string("LpvDS.") + what + ": the result overflows" +
                              (row >= 0 ? " at row " + std::to_string(row) : std::string()) + " (|x| = " +
                              std::to_string(x_norm) + "): x is too far from the model for doubles");
}

template <typename Single, typename Batch>
py::array points_call(const LpvDS& ds, const Array& x, long cols, const char* what, Single single, Batch batch) {
  if (x.ndim() == 1) {
    const Eigen::Map<const Eigen::VectorXd> xv(x.data(), x.shape(0));
    Array out({static_cast<py::ssize_t>(cols)});
    Eigen::Map<Eigen::VectorXd> ov(out.mutable_data(), cols);
    single(xv, ov);
    if (!ov.allFinite()) overflow(what, -1, xv.norm());
    return out;
  }
  if (x.ndim() != 2) bad_points(ds, x, what);
  const Eigen::Map<const LpvPoints> X(x.data(), x.shape(0), x.shape(1));
  Array out({static_cast<py::ssize_t>(x.shape(0)), static_cast<py::ssize_t>(cols)});
  Eigen::Map<LpvPoints> O(out.mutable_data(), x.shape(0), cols);
  {
    py::gil_scoped_release release;
    batch(X, O);
  }
  if (!O.allFinite())  // finite inputs (checked) so far out that the result leaves the doubles
    for (Eigen::Index r = 0; r < O.rows(); ++r)
      if (!O.row(r).allFinite()) overflow(what, static_cast<long>(r), X.row(r).norm());
  return out;
}

template <typename Scalar>
py::object scalar_call(const LpvDS& ds, const Array& x, const char* what, Scalar f) {
  if (x.ndim() == 1) return py::float_(f(Eigen::Map<const Eigen::VectorXd>(x.data(), x.shape(0))));
  if (x.ndim() != 2) bad_points(ds, x, what);
  if (x.shape(1) != ds.M()) bad_points(ds, x, what);
  Array out({static_cast<py::ssize_t>(x.shape(0))});
  for (py::ssize_t n = 0; n < x.shape(0); ++n)
    out.mutable_data()[n] = f(Eigen::Map<const Eigen::VectorXd>(x.data() + n * ds.M(), ds.M()));
  return std::move(out);
}

}  // namespace

static_assert(LpvDS::kMaxRolloutBytes == std::size_t{256} << 20 && LpvDS::kRolloutPollMilliseconds == 20,
              "the rollout docstring states these limits");

void bind_ds_lpv(py::module_& m) {
  py::class_<LpvDS>(m, "LpvDS",
                    "LPV-DS of eq. 19: x_dot = sum_k gamma_k(x) (A_k x + b_k), b_k = -A_k x*, with the\n"
                    "Gaussian posteriors gamma_k(x) = pi_k N(x; mu_k, Sigma_k) / sum_j pi_j N(x; mu_j, Sigma_j)\n"
                    "(log-sum-exp: finite and summing to 1 far from the data too). State dimension M >= 1,\n"
                    "K >= 1 components, components indexed from 0. Immutable.\n\n"
                    "Stability (eq. 20): V(x) = (x - x*)' P (x - x*) decreases along the flow when every\n"
                    "A_k' P + P A_k is negative definite; stability_margins holds the largest eigenvalue of\n"
                    "each. With check_stability=True (default) construction and loading fail with ValueError\n"
                    "naming the component and its eigenvalue; check_stability=False accepts the DS unchecked.\n\n"
                    "LpvDS(priors (K,), mu (K, M) one ROW per component, sigma (K, M, M), A (K, M, M),\n"
                    "      attractor (M,), P (M, M) or None (= identity), name='', *, check_stability=True,\n"
                    "      starts (n, M) or None (demonstration start points, metadata)).\n"
                    "priors must be > 0 and sum to 1 within 1e-6; sigma[k] and P symmetric positive definite.")
      .def(py::init(&make_lpv_ds), py::arg("priors"), py::arg("mu"), py::arg("sigma"), py::arg("A"),
           py::arg("attractor"), py::arg("P") = py::none(), py::arg("name") = "", py::kw_only(),
           py::arg("check_stability") = true, py::arg("starts") = py::none(),
           "priors (K,) > 0 summing to 1 (1e-6); mu (K, M), one ROW per component; sigma (K, M, M) SPD;\n"
           "A (K, M, M); attractor (M,); P (M, M) SPD or None (identity); starts (n, M) demo start points.")
      .def_static(
          "from_text_folder",
          [](const std::filesystem::path& path, bool check) { return load_lpv_ds_text_folder(path.string(), check); },
          py::arg("path"), py::kw_only(), py::arg("check_stability") = true,
          "Load an lpvDS-lib text folder (files dimensions = K then M, Priors, Mu, Sigma, A_k, attractor).\n"
          "The priors are divided by their sum (kept as prior_scale): the files do not normalise them.")
      .def_static(
          "from_ds_opt_yaml",
          [](const std::filesystem::path& path, bool check) { return load_lpv_ds_ds_opt_yaml(path.string(), check); },
          py::arg("path"), py::kw_only(), py::arg("check_stability") = true,
          "Load ds-opt's YAML export (name, K, M, Priors, Mu, Sigma, A column-major, attractor, x0_all, dt).\n"
          "Priors normalised as in from_text_folder; x0_all becomes starts, dt becomes dt.")
      .def_static(
          "load",
          [](const std::filesystem::path& path, bool check, const std::optional<Eigen::MatrixXd>& P) {
            return load_lpv_ds(path.string(), check, P ? &*P : nullptr);
          },
          py::arg("path"), py::kw_only(), py::arg("check_stability") = true, py::arg("P") = py::none(),
          "Load any model file: a folder is read as lpvDS-lib text; a .yml/.yaml file as our format when it\n"
          "has the 'format' tag (see save), otherwise as a ds-opt export (its optional P field: M rows of M\n"
          "numbers or M*M column-major). P (M, M) SPD given: the Lyapunov matrix the model was learned with,\n"
          "replacing the stored one (the stability check uses it). ValueError naming the file.")
      .def("save", [](const LpvDS& ds, const std::filesystem::path& path) { save_lpv_ds_yaml(ds, path.string()); },
           py::arg("path"),
           "Write our YAML format (17 significant digits: load(path) gives back the same numbers).")
      .def("export_text_folder",
           [](const LpvDS& ds, const std::filesystem::path& path) { export_lpv_ds_text_folder(ds, path.string()); },
           py::arg("path"),
           "Write an lpvDS-lib text folder (priors multiplied back by prior_scale; a file P is added when\n"
           "P is not the identity).")
      .def(
          "velocity",
          [](const LpvDS& ds, const Array& x) {
            return points_call(
                ds, x, ds.M(), "velocity",
                [&](const auto& xv, auto& ov) { ds.velocity(xv, workspace(), ov); },
                [&](const auto& X, auto& O) { ds.velocity_batch(X, O); });
          },
          py::arg("x"), "x_dot = f(x): x (M,) -> (M,), or a batch x (N, M) -> (N, M) (one point per row).")
      .def(
          "posteriors",
          [](const LpvDS& ds, const Array& x) {
            return points_call(
                ds, x, ds.K(), "posteriors",
                [&](const auto& xv, auto& ov) { ds.posteriors(xv, workspace(), ov); },
                [&](const auto& X, auto& O) { ds.posteriors_batch(X, O); });
          },
          py::arg("x"), "Mixing weights gamma_k(x): x (M,) -> (K,), or x (N, M) -> (N, K); rows sum to 1.")
      .def(
          "lyapunov",
          [](const LpvDS& ds, const Array& x) {
            return scalar_call(ds, x, "lyapunov", [&](const auto& xv) { return ds.lyapunov(xv); });
          },
          py::arg("x"), "Lyapunov function V(x) = (x - x*)' P (x - x*): x (M,) -> float, or x (N, M) -> (N,).")
      .def(
          "lyapunov_derivative",
          [](const LpvDS& ds, const Array& x) {
            return scalar_call(ds, x, "lyapunov_derivative",
                               [&](const auto& xv) { return ds.lyapunov_derivative(xv, workspace()); });
          },
          py::arg("x"), "dV/dt = 2 (x - x*)' P f(x): x (M,) -> float, or x (N, M) -> (N,).")
      .def(
          "rollout",
          [](const LpvDS& ds, const Array& x0, double dt, int max_steps, double tolerance) {
            if (x0.ndim() != 1)
              throw std::invalid_argument("LpvDS.rollout: x0 must have shape (M,) with M = " + std::to_string(ds.M()) +
                                          ", got " + shape_of(x0));
            const Eigen::Map<const Eigen::VectorXd> x(x0.data(), x0.shape(0));
            // Every ~20 ms: Ctrl-C (a pending signal) ends the rollout with KeyboardInterrupt, or
            // whatever the signal handler raised.
            const std::function<void()> poll = dshumanoid_bindings::python_signal_poll();
            py::gil_scoped_release release;
            return ds.integrate(x, dt, max_steps, tolerance, poll);
          },
          py::arg("x0"), py::arg("dt") = 0.01, py::arg("max_steps") = 10000, py::arg("tolerance") = 1e-3,
          "Explicit-Euler rollout from x0 (M,) with step dt [s]: trajectory (n, M) including x0, stopping at\n"
          "the first state with |x - x*| < tolerance (the last row) or after max_steps steps. RuntimeError if\n"
          "the state overflows (a diverging, unchecked DS); ValueError when max_steps + 1 rows of M doubles\n"
          "would exceed 256 MiB. Runs without the GIL and checks for signals about every 20 ms: Ctrl-C raises\n"
          "KeyboardInterrupt.")
      .def_property_readonly("M", &LpvDS::M, "State dimension.")
      .def_property_readonly("K", &LpvDS::K, "Number of components (Gaussians / linear DS).")
      .def_property_readonly("name", [](const LpvDS& ds) { return ds.name(); }, "Free text naming the DS in error messages.")
      .def_property_readonly("priors", [](const LpvDS& ds) { return Eigen::VectorXd(ds.priors()); },
                             "pi (K,), summing to 1.")
      .def_property_readonly("mu", [](const LpvDS& ds) { return LpvPoints(ds.mu().transpose()); },
                             "Gaussian means (K, M), one row per component.")
      .def_property_readonly("sigma", [](const LpvDS& ds) { return stack_square(ds.sigma(), ds.M()); },
                             "Covariances (K, M, M).")
      .def_property_readonly("A", [](const LpvDS& ds) { return stack_square(ds.A(), ds.M()); },
                             "System matrices (K, M, M).")
      .def_property_readonly("b", [](const LpvDS& ds) { return LpvPoints(ds.b().transpose()); },
                             "b_k = -A_k x*, (K, M), one row per component.")
      .def_property_readonly("attractor", [](const LpvDS& ds) { return Eigen::VectorXd(ds.attractor()); },
                             "x* (M,).")
      .def_property_readonly("P", [](const LpvDS& ds) { return LpvPoints(ds.P()); },
                             "Lyapunov matrix (M, M) used by the stability check (identity by default).")
      .def_property_readonly("stability_margins", [](const LpvDS& ds) { return Eigen::VectorXd(ds.stability_margins()); },
                             "Largest eigenvalue of A_k' P + P A_k per component (K,); all < 0 <=> certified stable.")
      .def_property_readonly("stable", &LpvDS::stable, "All stability margins < 0.")
      .def_property_readonly("starts", [](const LpvDS& ds) { return LpvPoints(ds.starts()); },
                             "Demonstration start points (n, M) (ds-opt's x0_all); may have 0 rows.")
      .def_property_readonly("prior_scale", &LpvDS::prior_scale,
                             "Sum of the priors as stored in the original file (1 when built from arrays);\n"
                             "priors * prior_scale are the file's values.")
      .def_property_readonly("dt", &LpvDS::dt, "Sample time of the demonstrations [s] (ds-opt's dt); 0 = unknown.")
      .def("__repr__", [](const LpvDS& ds) {
        return "<LpvDS '" + ds.name() + "' M=" + std::to_string(ds.M()) + " K=" + std::to_string(ds.K()) +
               (ds.stable() ? " stable" : " NOT certified stable") + ">";
      });
}
