find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fcl REQUIRED)
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
find_package(NLopt REQUIRED)
find_package(yaml-cpp REQUIRED)
# Debian's libnlopt-cxx-dev exports NLopt::nlopt_cxx, plain NLopt builds NLopt::nlopt.
if(TARGET NLopt::nlopt_cxx)
  set(DSH_NLOPT_TARGET NLopt::nlopt_cxx)
else()
  set(DSH_NLOPT_TARGET NLopt::nlopt)
endif()

add_library(dshumanoid_core STATIC
  src/math/quaternion.cpp
  src/model/robot_model.cpp
  src/model/urdf_loader.cpp
  src/model/kinematics.cpp
  src/model/statics.cpp
  src/bench/kinematics_bench.cpp
  src/bench/ds_bench.cpp
  src/ds/lpv_ds.cpp
  src/ds/lpv_ds_io.cpp
  src/ds/stability.cpp
  src/ds/quaternion_ds.cpp
  src/ds/grasp_ds.cpp
  src/ds/coordinated_grasp.cpp
  src/ds/virtual_object_ds.cpp
  src/ds/walk_ds.cpp
  src/ik/qp_solver.cpp
  src/ik/whole_body_ik.cpp
  src/ik/force_tracking.cpp
  src/ik/feasibility.cpp
  src/control/controller.cpp
  src/control/walk_command.cpp
  src/control/estimator.cpp
  src/control/robot_description.cpp
  src/control/sensor_layout.cpp
  src/control/behaviours/grasp.cpp
  src/control/behaviours/walk.cpp
  src/io/yaml_checks.cpp
  src/collision/mesh_io.cpp
  src/collision/self_collision.cpp
  src/learn/trajectory_metrics.cpp
  src/learn/pc_gmm.cpp
  src/learn/lpvds_fit.cpp
  src/walking/three_lp.cpp
  src/walking/gait.cpp
  src/walking/time_projection.cpp
)
set_target_properties(dshumanoid_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(dshumanoid_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_features(dshumanoid_core PUBLIC cxx_std_17)
target_compile_options(dshumanoid_core PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(dshumanoid_core
  PUBLIC Eigen3::Eigen
  PRIVATE fcl urdfdom::urdfdom_model console_bridge::console_bridge yaml-cpp ${DSH_NLOPT_TARGET})
target_include_directories(dshumanoid_core PRIVATE ${urdfdom_INCLUDE_DIRS})
