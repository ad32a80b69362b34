#pragma once
// Checks of Python arguments shared by the bindings: each error names the argument and its value.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>

#include "dshumanoid/math/quaternion.hpp"

namespace dshumanoid_bindings {

/// A finite unit quaternion (w, x, y, z) (norm within 1e-6 of 1).
inline dshumanoid::Quat checked_unit(const dshumanoid::Quat& q, const char* argument) {
  if (!q.allFinite() || std::abs(q.norm() - 1.0) > 1e-6) {
    std::ostringstream msg;
    msg << argument << " = (" << q.transpose() << ") must be a finite unit quaternion (w, x, y, z), norm " << q.norm();
    throw std::invalid_argument(msg.str());
  }
  return q;
}

template <typename Derived>
const Derived& checked_finite(const Eigen::MatrixBase<Derived>& v, const char* argument) {
  if (!v.allFinite()) {
    std::ostringstream msg;
    msg << argument << " = (" << v.transpose() << ") must be finite";
    throw std::invalid_argument(msg.str());
  }
  return v.derived();
}

inline double checked_finite(double v, const char* argument) {
  if (!std::isfinite(v)) throw std::invalid_argument(std::string(argument) + " = " + std::to_string(v) + " must be finite");
  return v;
}

/// A rotation matrix: finite, R^T R = I within 1e-6 (Frobenius), det R = +1.
inline const Eigen::Matrix3d& checked_rotation(const Eigen::Matrix3d& R, const char* argument) {
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (!R.allFinite() || !(orth <= 1e-6) || !(R.determinant() > 0.0)) {
    std::ostringstream msg;
    msg << argument << " must be a rotation matrix (R^T R = I, det R = +1): |R^T R - I| = " << orth
        << ", det R = " << R.determinant();
    throw std::invalid_argument(msg.str());
  }
  return R;
}

/// A Python integer (int or NumPy integer; not bool, not float) in [lo, hi], as NumPy users pass
/// seeds and indices; ValueError naming the argument and the value otherwise.
inline long long checked_integer(const pybind11::handle& h, const char* argument, long long lo, long long hi) {
  namespace py = pybind11;
  const std::string shown = py::repr(h).cast<std::string>();
  const bool array = py::isinstance<py::array>(h) && py::reinterpret_borrow<py::array>(h).ndim() > 0;
  if (PyBool_Check(h.ptr()) || array || !PyIndex_Check(h.ptr()))
    throw std::invalid_argument(std::string(argument) + " must be an integer, got " + shown + " (" +
                                py::str(py::type::handle_of(h).attr("__name__")).cast<std::string>() + ")");
  const py::int_ v = py::reinterpret_steal<py::int_>(PyNumber_Index(h.ptr()));
  const py::int_ lo_py(lo), hi_py(hi);
  if (v < lo_py || v > hi_py)
    throw std::invalid_argument(std::string(argument) + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                "], got " + shown);
  return v.cast<long long>();
}

/// A random seed: an integer in [0, 2^63 - 1].
inline std::uint64_t checked_seed(const pybind11::handle& h, const char* argument = "seed") {
  return static_cast<std::uint64_t>(checked_integer(h, argument, 0, INT64_MAX));
}

}  // namespace dshumanoid_bindings
