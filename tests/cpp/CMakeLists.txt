find_package(GTest REQUIRED)
include(GoogleTest)

# The iCub URDF comes from the icub-models Python package; the test scripts pass its path.
if(NOT DSH_ICUB_URDF)
  message(WARNING "DSH_ICUB_URDF is not set: the iCub tests will fail with a message saying so")
endif()

# dsh_add_test(<name> [ALLOCATION_COUNTER] <sources>...)
# ALLOCATION_COUNTER links support/allocation_counter.cpp, which replaces the global operator
# new/delete and (on glibc) malloc/calloc/realloc with counting versions for the whole executable.
function(dsh_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 DSH_TEST "ALLOCATION_COUNTER" "" "")
  add_executable(${name} ${DSH_TEST_UNPARSED_ARGUMENTS})
  if(DSH_TEST_ALLOCATION_COUNTER)
    target_sources(${name} PRIVATE support/allocation_counter.cpp)
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE dshumanoid_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    DSH_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    DSH_ICUB_URDF="${DSH_ICUB_URDF}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

dsh_add_test(test_quaternion math/test_quaternion.cpp)
dsh_add_test(test_urdf_loader model/test_urdf_loader.cpp)
dsh_add_test(test_kinematics model/test_kinematics.cpp)
dsh_add_test(test_statics model/test_statics.cpp)
# Separate binary: it replaces the global operator new to count allocations.
dsh_add_test(test_kinematics_no_alloc ALLOCATION_COUNTER model/test_kinematics_no_alloc.cpp)
dsh_add_test(test_lpv_ds ALLOCATION_COUNTER ds/test_lpv_ds.cpp)
dsh_add_test(test_grasp_ds ds/test_grasp_ds.cpp)
dsh_add_test(test_coordinated_grasp ds/test_coordinated_grasp.cpp)
target_compile_definitions(test_lpv_ds PRIVATE DSH_SHARED_DATA_DIR="${DSH_SHARED_DATA_DIR}")
dsh_add_test(test_self_collision ALLOCATION_COUNTER collision/test_self_collision.cpp)
dsh_add_test(test_whole_body_ik ik/test_whole_body_ik.cpp)
dsh_add_test(test_qp_solver ALLOCATION_COUNTER ik/test_qp_solver.cpp)
dsh_add_test(test_task_set ik/test_task_set.cpp)
dsh_add_test(test_whole_body_ik_no_alloc ALLOCATION_COUNTER ik/test_whole_body_ik_no_alloc.cpp)
dsh_add_test(test_controller ALLOCATION_COUNTER control/test_controller.cpp)
dsh_add_test(test_walk ALLOCATION_COUNTER control/test_walk.cpp)
dsh_add_test(test_trajectory_metrics learn/test_trajectory_metrics.cpp)
dsh_add_test(test_file_not_found io/test_file_not_found.cpp)
dsh_add_test(test_pc_gmm learn/test_pc_gmm.cpp)
dsh_add_test(test_lpvds_fit learn/test_lpvds_fit.cpp)
dsh_add_test(test_three_lp walking/test_three_lp.cpp)
dsh_add_test(test_gait walking/test_gait.cpp)
dsh_add_test(test_time_projection ALLOCATION_COUNTER walking/test_time_projection.cpp)
