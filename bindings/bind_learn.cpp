// dshumanoid._core.learn: PC-GMM clustering (learn/pc_gmm.hpp) and the stability-constrained
// LPV-DS fit (learn/lpvds_fit.hpp). NumPy in and out, points as rows; the C++ runs without the GIL.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "argument_checks.hpp"
#include "dshumanoid/learn/lpvds_fit.hpp"
#include "dshumanoid/learn/pc_gmm.hpp"
#include "ndarray_rows.hpp"

namespace py = pybind11;
using namespace dshumanoid;

namespace {

using dshumanoid_bindings::Array;
using dshumanoid_bindings::shape_of;
using dshumanoid_bindings::stack_square;

Eigen::Map<const LpvPoints> points(const Array& a, const std::string& fn, const char* name, long cols = -1) {
  if (a.ndim() != 2 || (cols >= 0 && a.shape(1) != cols))
    throw std::invalid_argument(fn + ": " + name + " must have shape (N, " + (cols >= 0 ? std::to_string(cols) : "M") +
                                "), got " + shape_of(a));
  return Eigen::Map<const LpvPoints>(a.data(), a.shape(0), a.shape(1));
}

Eigen::Map<const Eigen::VectorXd> vector(const Array& a, const std::string& fn, const char* name, long size) {
  if (a.ndim() != 1 || a.shape(0) != size)
    throw std::invalid_argument(fn + ": " + name + " must have shape (" + std::to_string(size) + ",), got " +
                                shape_of(a));
  return Eigen::Map<const Eigen::VectorXd>(a.data(), size);
}

std::vector<Eigen::MatrixXd> unstack(const Array& A, const std::string& fn, long K, long M) {
  if (A.ndim() != 3 || A.shape(0) != K || A.shape(1) != M || A.shape(2) != M)
    throw std::invalid_argument(fn + ": A must have shape (K, M, M) = (" + std::to_string(K) + ", " +
                                std::to_string(M) + ", " + std::to_string(M) + "), got " + shape_of(A));
  std::vector<Eigen::MatrixXd> out;
  for (long k = 0; k < K; ++k) out.push_back(Eigen::Map<const LpvPoints>(A.data() + k * M * M, M, M));
  return out;
}

Eigen::MatrixXd optional_P(const py::object& P, const std::string& fn, long M) {
  if (P.is_none()) return {};
  const Array Pa = Array::ensure(P);
  if (!Pa || Pa.ndim() != 2 || Pa.shape(0) != M || Pa.shape(1) != M)
    throw std::invalid_argument(fn + ": P must be None or an array of shape (" + std::to_string(M) + ", " +
                                std::to_string(M) + ")");
  return Eigen::Map<const LpvPoints>(Pa.data(), M, M);
}

}  // namespace

void bind_learn(py::module_& m) {
  m.def(
      "fit_pc_gmm",
      [](const Array& X, const Array& Xdot, double alpha, double length_scale, int neighbours, int sweeps,
         const py::object& seed, double kappa0, double nu0, double prior_spread, int min_cluster_size, int max_points, double direction_weight) {
        const auto x = points(X, "fit_pc_gmm", "positions");
        const auto v = points(Xdot, "fit_pc_gmm", "velocities");
        PcGmmSettings s;
        s.alpha = alpha;
        s.length_scale = length_scale;
        s.neighbours = neighbours;
        s.sweeps = sweeps;
        s.seed = dshumanoid_bindings::checked_seed(seed);
        s.kappa0 = kappa0;
        s.nu0 = nu0;
        s.prior_spread = prior_spread;
        s.min_cluster_size = min_cluster_size;
        s.max_points = max_points;
        s.direction_weight = direction_weight;
        PcGmmResult r;
        {
          py::gil_scoped_release release;
          r = fit_pc_gmm(x, v, s);
        }
        py::dict out;
        out["labels"] = Eigen::VectorXi(r.labels);
        out["K"] = r.K;
        out["priors"] = r.priors;
        out["mu"] = Eigen::MatrixXd(r.mu.transpose());
        out["sigma"] = stack_square(r.sigma, static_cast<long>(x.cols()));
        out["log_posterior"] = r.log_posterior;
        out["best_sweep"] = r.best_sweep;
        out["length_scale"] = r.length_scale;
        out["clusters_per_sweep"] = r.clusters_per_sweep;
        return out;
      },
      py::arg("positions"), py::arg("velocities"), py::kw_only(), py::arg("alpha") = 2.0,
      py::arg("length_scale") = 0.0, py::arg("neighbours") = 8, py::arg("sweeps") = 30, py::arg("seed") = 0,
      py::arg("kappa0") = 1.0, py::arg("nu0") = 0.0, py::arg("prior_spread") = 0.3, py::arg("min_cluster_size") = 0,
      py::arg("max_points") = 1000, py::arg("direction_weight") = 1.0,
      "Physically-consistent GMM clustering (ddCRP + NIW, collapsed Gibbs) of positions (N, M) with\n"
      "velocities (N, M). Returns a dict: labels (N,) int, K, priors (K,), mu (K, M), sigma (K, M, M),\n"
      "log_posterior (sweeps,), best_sweep, length_scale [1/unit], clusters_per_sweep.");

  m.def(
      "fit_lpv_dynamics",
      [](const Array& X, const Array& Xdot, const Array& gamma, const Array& attractor, const py::object& P,
         double eps, int max_evaluations, double relative_tolerance, std::vector<int> symmetric_components) {
        const std::string fn = "fit_lpv_dynamics";
        const auto x = points(X, fn, "positions");
        const long M = static_cast<long>(x.cols());
        const auto v = points(Xdot, fn, "velocities", M);
        const auto g = points(gamma, fn, "gamma");
        const auto a = vector(attractor, fn, "attractor", M);
        const Eigen::MatrixXd Pm = optional_P(P, fn, M);
        LpvFitSettings s;
        s.eps = eps;
        s.max_evaluations = max_evaluations;
        s.relative_tolerance = relative_tolerance;
        s.symmetric_components = std::move(symmetric_components);
        LpvFitResult r;
        {
          py::gil_scoped_release release;
          r = fit_lpv_dynamics(x, v, g, a, Pm, s);
        }
        py::dict out;
        out["A"] = stack_square(r.A, M);
        out["margins"] = r.margins;
        out["objective"] = r.objective;
        out["least_squares_objective"] = r.least_squares_objective;
        out["initial_objective"] = r.initial_objective;
        out["evaluations"] = r.evaluations;
        out["status"] = r.status;
        return out;
      },
      py::arg("positions"), py::arg("velocities"), py::arg("gamma"), py::arg("attractor"), py::arg("P") = py::none(),
      py::kw_only(), py::arg("eps") = 1e-3, py::arg("max_evaluations") = 4000,
      py::arg("relative_tolerance") = 1e-10, py::arg("symmetric_components") = std::vector<int>{},
      "Stability-constrained A_k of eq. 19-20: min 1/N sum |xdot - sum_k gamma_k A_k (x - x*)|^2 s.t.\n"
      "A_k' P + P A_k <= -eps I (exactly, by parametrisation). positions, velocities (N, M), gamma (N, K),\n"
      "attractor (M,), P (M, M) or None = identity. Returns a dict: A (K, M, M), margins (K,), objective,\n"
      "least_squares_objective, initial_objective, evaluations, status.");

  m.def(
      "lpv_velocity_objective",
      [](const Array& X, const Array& Xdot, const Array& gamma, const Array& attractor, const Array& A) {
        const std::string fn = "lpv_velocity_objective";
        const auto x = points(X, fn, "positions");
        const long M = static_cast<long>(x.cols());
        const auto g = points(gamma, fn, "gamma");
        return lpv_velocity_objective(x, points(Xdot, fn, "velocities", M), g, vector(attractor, fn, "attractor", M),
                                      unstack(A, fn, static_cast<long>(g.cols()), M));
      },
      py::arg("positions"), py::arg("velocities"), py::arg("gamma"), py::arg("attractor"), py::arg("A"),
      "1/N sum |xdot - sum_k gamma_k A_k (x - x*)|^2 for A (K, M, M) [unit^2/s^2].");

  m.def(
      "estimate_lyapunov_matrix",
      [](const Array& X, const Array& Xdot, const Array& attractor, double negative_weight, double conditioning,
         int max_evaluations, double relative_tolerance) {
        const std::string fn = "estimate_lyapunov_matrix";
        const auto x = points(X, fn, "positions");
        const long M = static_cast<long>(x.cols());
        const auto v = points(Xdot, fn, "velocities", M);
        const auto a = vector(attractor, fn, "attractor", M);
        LyapunovFitSettings s;
        s.negative_weight = negative_weight;
        s.conditioning = conditioning;
        s.max_evaluations = max_evaluations;
        s.relative_tolerance = relative_tolerance;
        LyapunovFitResult r;
        {
          py::gil_scoped_release release;
          r = estimate_lyapunov_matrix(x, v, a, s);
        }
        py::dict out;
        out["P"] = r.P;
        out["objective"] = r.objective;
        out["objective_identity"] = r.objective_identity;
        out["violating_fraction"] = r.violating_fraction;
        out["evaluations"] = r.evaluations;
        out["status"] = r.status;
        return out;
      },
      py::arg("positions"), py::arg("velocities"), py::arg("attractor"), py::kw_only(),
      py::arg("negative_weight") = 1e-6, py::arg("conditioning") = 0.02, py::arg("max_evaluations") = 2000,
      py::arg("relative_tolerance") = 1e-10,
      "Lyapunov matrix P (M, M) of V = (x - x*)' P (x - x*) from demonstrations (Khansari-Zadeh & Billard 2014\n"
      "control-Lyapunov objective). Returns a dict: P (max eigenvalue 1), objective, objective_identity,\n"
      "violating_fraction (points where V grows along the demonstration), evaluations, status.");

  m.def("niw_log_marginal", &niw_log_marginal, py::arg("n"), py::arg("sum"), py::arg("sum_outer"), py::arg("mu0"),
        py::arg("kappa0"), py::arg("nu0"), py::arg("Lambda0"),
        "log NIW marginal likelihood of n points with sum (M,) and sum of outer products (M, M) (Murphy 2007).");
}
