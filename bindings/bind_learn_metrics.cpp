// Bindings of learn/trajectory_metrics.hpp (filled in by the metrics work of issue 6).
#include <pybind11/pybind11.h>
namespace py = pybind11;
void bind_learn_metrics(py::module_& m) { (void)m; }
