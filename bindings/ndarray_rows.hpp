#pragma once
// NumPy (M,) or (N, M) float64 arrays viewed as N x M row-major Eigen maps, for DS bindings
// that evaluate one state or a batch in one call.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

namespace dshumanoid_bindings {

namespace py = pybind11;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// "(N, M)" or "(M,)" for error messages.
inline std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

struct Rows {
  Eigen::Map<const RowMatrix> view;
  bool batched;  // the input was (N, M) rather than (M,)
};

inline Rows as_rows(const Array& a, Eigen::Index cols, const std::string& name) {
  if (a.ndim() == 1 && a.shape(0) == cols) return {Eigen::Map<const RowMatrix>(a.data(), 1, cols), false};
  if (a.ndim() == 2 && a.shape(1) == cols) return {Eigen::Map<const RowMatrix>(a.data(), a.shape(0), cols), true};
  throw std::invalid_argument(name + " must have shape (" + std::to_string(cols) + ",) or (N, " +
                              std::to_string(cols) + "), got " + shape_of(a));
}

/// An output array shaped like the input: (cols,) or (N, cols).
inline Array like_rows(const Rows& rows, Eigen::Index cols) {
  if (!rows.batched) return Array({static_cast<py::ssize_t>(cols)});
  return Array({static_cast<py::ssize_t>(rows.view.rows()), static_cast<py::ssize_t>(cols)});
}

/// K matrices (M x M) as one (K, M, M) array.
inline Array stack_square(const std::vector<Eigen::MatrixXd>& mats, Eigen::Index M) {
  Array out({static_cast<py::ssize_t>(mats.size()), static_cast<py::ssize_t>(M), static_cast<py::ssize_t>(M)});
  for (size_t k = 0; k < mats.size(); ++k) Eigen::Map<RowMatrix>(out.mutable_data() + k * M * M, M, M) = mats[k];
  return out;
}

}  // namespace dshumanoid_bindings
