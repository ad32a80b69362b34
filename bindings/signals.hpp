#pragma once
// A poll for long GIL-free loops: takes the GIL briefly and turns a pending signal (Ctrl-C) into
// the Python exception its handler raised (KeyboardInterrupt), ending the loop.

#include <pybind11/pybind11.h>

#include <functional>

namespace dshumanoid_bindings {

inline std::function<void()> python_signal_poll() {
  return [] {
    pybind11::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) throw pybind11::error_already_set();
  };
}

}  // namespace dshumanoid_bindings
