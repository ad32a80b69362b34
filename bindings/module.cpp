// dshumanoid._core: one submodule per C++ folder (math, model, ds, collision, ik, control, learn, walking, bench).
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <utility>

#include "dshumanoid/io/file_not_found.hpp"

namespace py = pybind11;

void bind_math(py::module_& m);
void bind_model(py::module_& m);
void bind_bench(py::module_& m);
void bind_ds(py::module_& m);
void bind_ds_lpv(py::module_& m);
void bind_collision(py::module_& m);
void bind_ik(py::module_& m);
void bind_control(py::module_& m);
void bind_robot_description(py::module_& m);
void bind_learn(py::module_& m);
void bind_learn_metrics(py::module_& m);
void bind_walking(py::module_& m);

namespace {

// Messages of the C++ core that name an argument in C++ spelling, with their Python spelling.
const std::pair<const char*, const char*> kPythonSpellings[] = {{"check_stability = false", "check_stability=False"}};

std::string python_spelling(std::string message) {
  for (const auto& [cpp, python] : kPythonSpellings)
    for (size_t at = message.find(cpp); at != std::string::npos; at = message.find(cpp, at + 1))
      message.replace(at, std::char_traits<char>::length(cpp), python);
  return message;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "dshumanoid C++ core (private: import from dshumanoid instead)";
  // A missing file is FileNotFoundError (as open()); other bad input ValueError, in Python spelling.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const dshumanoid::FileNotFound& e) {
      PyErr_SetString(PyExc_FileNotFoundError, e.what());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, python_spelling(e.what()).c_str());
    }
  });
  // Each submodule's types and functions carry the public module that re-exports them (pybind11 takes
  // a scope's __module__ for its classes): help(), signatures and pickle show dshumanoid.ik.WholeBodyIk.
  auto submodule = [&m](const char* name, const char* doc, const char* public_module) {
    py::module_ sub = m.def_submodule(name, doc);
    sub.attr("__module__") = public_module;
    return sub;
  };
  auto math = submodule("math", "Unit quaternions (w, x, y, z), appendix A eqs. 21-26", "dshumanoid");
  auto model = submodule("model", "Robot kinematic model (URDF) and kinematics", "dshumanoid");
  auto bench = submodule("bench", "In-process C++ timing used by `dshumanoid bench`", "dshumanoid._core.bench");
  bind_math(math);
  bind_model(model);
  auto ds = submodule("ds", "Dynamical-system motion generators (grasp, virtual object, walk, LPV-DS)", "dshumanoid.ds");
  auto collision = submodule("collision", "Self-collision checking with FCL on the robot's meshes", "dshumanoid.collision");
  auto ik = submodule("ik", "Whole-body inverse kinematics (eqs. 16-18) and its QP solver", "dshumanoid.ik");
  auto control = submodule("control", "One control tick: state machine, DS, IK, force tracking, feasibility",
                           "dshumanoid.control");
  auto learn = submodule("learn", "Learning stable LPV-DS from demonstrations (Section IV, eqs. 19-20)",
                         "dshumanoid.learn");
  bind_bench(bench);
  // A type is bound before any signature that names it: help() then shows dshumanoid types, not C++ ones.
  bind_collision(collision);
  bind_robot_description(control);
  bind_ds(ds);
  bind_ds_lpv(ds);
  bind_ik(ik);
  bind_control(control);
  bind_learn(learn);
  bind_learn_metrics(learn);
  auto walking = submodule("walking", "3LP walking model, periodic gait and time-projection footstep control (Sec. III)",
                           "dshumanoid.walking");
  bind_walking(walking);
  // `import dshumanoid._core.ik` and pickles that name the core path (older ones) find the submodules
  py::dict modules = py::module_::import("sys").attr("modules");
  for (const auto& sub : {model, math, bench, ds, collision, ik, control, learn, walking})
    modules[py::str(sub.attr("__name__"))] = sub;
}
