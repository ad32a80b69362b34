#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "argument_checks.hpp"
#include "dshumanoid/math/quaternion.hpp"

namespace py = pybind11;
using namespace dshumanoid;

using dshumanoid_bindings::checked_finite;
using dshumanoid_bindings::checked_rotation;
using dshumanoid_bindings::checked_unit;

void bind_math(py::module_& m) {
  m.def("quat_identity", &quat_identity, "Identity quaternion (1, 0, 0, 0), shape (4,).");
  m.def("quat_multiply",
        [](const Quat& a, const Quat& b) { return quat_multiply(checked_unit(a, "q1"), checked_unit(b, "q2")); },
        py::arg("q1"), py::arg("q2"), "Hamilton product q1 (x) q2 (eq. 22); (4,) unit quaternions (w,x,y,z).");
  m.def("quat_conjugate", [](const Quat& q) { return quat_conjugate(checked_unit(q, "q")); }, py::arg("q"),
        "Conjugate (w, -x, -y, -z) = inverse of a unit quaternion.");
  m.def("quat_normalize", &quat_normalize, py::arg("q"), "q / |q|; ValueError for a zero or non-finite q.");
  m.def("quat_log", [](const Quat& q) { return quat_log(checked_unit(q, "q")); }, py::arg("q"),
        "Geometric log (eq. 24): arccos(w) u/|u|, (3,), half the rotation vector [rad]; 0 when u = 0 "
        "(identity and antipode (-1,0,0,0)).");
  m.def("quat_exp", [](const Eigen::Vector3d& r) { return quat_exp(checked_finite(r, "r")); }, py::arg("r"),
        "Exponential (eq. 26): (cos|r|, sin|r| r/|r|), (4,); inverse of quat_log for |r| <= pi.");
  m.def("quat_angular_velocity",
        [](const Quat& q1, const Quat& q2, double dt, bool shortest) {
          return quat_angular_velocity(checked_unit(q1, "q1"), checked_unit(q2, "q2"), dt, shortest);
        },
        py::arg("q1"), py::arg("q2"), py::arg("dt"), py::arg("shortest_path") = false,
        "World-frame angular velocity [rad/s], (3,), rotating q2 onto q1 in dt [s]: 2 log(q1 (x) conj(q2)) / dt.");
  m.def("quat_integrate",
        [](const Quat& q, const Eigen::Vector3d& w, double dt) {
          if (!std::isfinite(dt)) throw std::invalid_argument("dt must be finite");
          return quat_integrate(checked_unit(q, "q"), checked_finite(w, "w"), dt);
        },
        py::arg("q"), py::arg("w"), py::arg("dt"),
        "q(t+dt) = exp(w dt/2) (x) q(t) for a world-frame angular velocity w [rad/s], (3,).");
  m.def("quat_to_matrix", [](const Quat& q) { return quat_to_matrix(checked_unit(q, "q")); }, py::arg("q"),
        "3x3 rotation matrix of a unit quaternion (w, x, y, z).");
  m.def("quat_from_matrix", [](const Eigen::Matrix3d& R) { return quat_from_matrix(checked_rotation(R, "R")); },
        py::arg("R"), "Unit quaternion (w >= 0) of a 3x3 rotation matrix; ValueError when R is not one.");
  m.def("rotation_log", [](const Eigen::Matrix3d& R) { return rotation_log(checked_rotation(R, "R")); }, py::arg("R"),
        "Rotation vector [rad] (axis * angle, angle in [0, pi]) of R; ValueError when R is not a rotation.");
}
