find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_core MODULE
  module.cpp
  bind_math.cpp
  bind_model.cpp
  bind_bench.cpp
  bind_ds.cpp
  bind_ds_lpv.cpp
  bind_collision.cpp
  bind_ik.cpp
  bind_control.cpp
  bind_learn.cpp
  bind_learn_metrics.cpp
  bind_walking.cpp
)
target_link_libraries(_core PRIVATE dshumanoid_core)
install(TARGETS _core DESTINATION dshumanoid)
