// Bindings of learn/pc_gmm.hpp and learn/lpvds_fit.hpp.
#include <pybind11/pybind11.h>
namespace py = pybind11;
void bind_learn(py::module_& m) { (void)m; }
