// dshumanoid._core: one submodule per C++ folder (math, model, ds, bench).
#include <pybind11/pybind11.h>

namespace py = pybind11;

void bind_math(py::module_& m);
void bind_model(py::module_& m);
void bind_bench(py::module_& m);
void bind_ds(py::module_& m);
void bind_ds_lpv(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "dshumanoid C++ core (private: import from dshumanoid instead)";
  auto math = m.def_submodule("math", "Unit quaternions (w, x, y, z), appendix A eqs. 21-26");
  auto model = m.def_submodule("model", "Robot kinematic model (URDF) and kinematics");
  auto bench = m.def_submodule("bench", "In-process C++ timing used by `dshumanoid bench`");
  bind_math(math);
  bind_model(model);
  auto ds = m.def_submodule("ds", "Dynamical-system motion generators (grasp, virtual object, walk, LPV-DS)");
  bind_bench(bench);
  bind_ds(ds);
  bind_ds_lpv(ds);
}
