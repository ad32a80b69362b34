#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>

#include "dshumanoid/bench/ds_bench.hpp"
#include "dshumanoid/ik/qp_solver.hpp"
#include "dshumanoid/bench/kinematics_bench.hpp"

namespace py = pybind11;
using namespace dshumanoid;

void bind_bench(py::module_& m) {
  m.def(
      "time_kinematics",
      [](const RobotModel& model, const Eigen::MatrixXd& configurations, const std::vector<std::string>& frames,
         int repeats) {
        std::vector<int> ids;
        for (const auto& f : frames) ids.push_back(model.frame_id(f));
        KinematicsTimings t;
        {
          py::gil_scoped_release release;
          t = time_kinematics(model, configurations, ids, repeats);
        }
        py::dict out;
        out["fk_us"] = t.fk_us;
        out["fk_jac_us"] = t.fk_jac_us;
        out["checksum"] = t.checksum;
        return out;
      },
      py::arg("model"), py::arg("configurations"), py::arg("frames"), py::arg("repeats") = 20,
      "Per-configuration mean time [us] of C++ forward_kinematics and of FK + frame Jacobians + CoM Jacobian.");
  m.def("time_grasp_step", &time_grasp_step, py::arg("samples") = 200, py::arg("repeats") = 200,
        py::call_guard<py::gil_scoped_release>(),
        "Per-sample mean time [us] of one C++ grasp tick: virtual-object DS + box grasp points + grasp-DS of both hands.");
  m.def(
      "time_qp",
      [](const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
         const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, int repeats, bool warm) {
        QpWorkspace w(static_cast<int>(g.size()), std::max<int>(1, static_cast<int>(A.rows())));
        Eigen::VectorXd x(g.size());
        solve_qp(H, g, A, b, lower, upper, w, x);
        const std::vector<int> guess = w.active;  // the IK loop passes the previous solve's set
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 0; r < repeats; ++r) solve_qp(H, g, A, b, lower, upper, w, x, warm ? &guess : nullptr);
        return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / repeats;
      },
      py::arg("H"), py::arg("g"), py::arg("A"), py::arg("b"), py::arg("lower"), py::arg("upper"), py::arg("repeats") = 100,
      py::arg("warm") = false, py::call_guard<py::gil_scoped_release>(),
      "Mean time [us] of one C++ solve_qp call on this QP (warm: warm-started from its own active set).");
}
