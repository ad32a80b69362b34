// dshumanoid._core: one submodule per C++ folder (math, model, ds, collision, ik, control, learn, bench).
#include <pybind11/pybind11.h>

namespace py = pybind11;

void bind_math(py::module_& m);
void bind_model(py::module_& m);
void bind_bench(py::module_& m);
void bind_ds(py::module_& m);
void bind_ds_lpv(py::module_& m);
void bind_collision(py::module_& m);
void bind_ik(py::module_& m);
void bind_control(py::module_& m);
void bind_learn(py::module_& m);
void bind_learn_metrics(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "dshumanoid C++ core (private: import from dshumanoid instead)";
  auto math = m.def_submodule("math", "Unit quaternions (w, x, y, z), appendix A eqs. 21-26");
  auto model = m.def_submodule("model", "Robot kinematic model (URDF) and kinematics");
  auto bench = m.def_submodule("bench", "In-process C++ timing used by `dshumanoid bench`");
  bind_math(math);
  bind_model(model);
  auto ds = m.def_submodule("ds", "Dynamical-system motion generators (grasp, virtual object, walk, LPV-DS)");
  auto collision = m.def_submodule("collision", "Self-collision checking with FCL on the robot's meshes");
  auto ik = m.def_submodule("ik", "Whole-body inverse kinematics (eqs. 16-18) and its QP solver");
  auto control = m.def_submodule("control", "One control tick: state machine, DS, IK, force tracking, feasibility");
  auto learn = m.def_submodule("learn", "Learning stable LPV-DS from demonstrations (Section IV, eqs. 19-20)");
  bind_bench(bench);
  bind_control(control);
  bind_ik(ik);
  bind_collision(collision);
  bind_ds(ds);
  bind_ds_lpv(ds);
  bind_learn(learn);
  bind_learn_metrics(learn);
  // pickle finds a class by its __module__ (dshumanoid._core.model, ...): make each one importable
  py::dict modules = py::module_::import("sys").attr("modules");
  for (const auto& sub : {model, math, bench, ds, collision, ik, control, learn})
    modules[py::str(sub.attr("__name__"))] = sub;
}
