#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "dshumanoid/bench/ds_bench.hpp"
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
}
