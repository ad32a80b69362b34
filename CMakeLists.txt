cmake_minimum_required(VERSION 3.18)
# SKBUILD_PROJECT_NAME is set by scikit-build-core; a plain CMake build uses "dshumanoid".
if(NOT DEFINED SKBUILD_PROJECT_NAME)
  set(SKBUILD_PROJECT_NAME dshumanoid)
endif()
project(${SKBUILD_PROJECT_NAME} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# SKBUILD is "2" under scikit-build-core, which option() would not read as ON.
if(SKBUILD)
  set(DSH_PYTHON_DEFAULT ON)
else()
  set(DSH_PYTHON_DEFAULT OFF)
endif()
option(DSH_BUILD_PYTHON "Build the dshumanoid._core Python module" ${DSH_PYTHON_DEFAULT})
option(DSH_BUILD_TESTS "Build the C++ GoogleTest suite (run with ctest)" OFF)
set(DSH_ICUB_URDF "" CACHE FILEPATH "iCub URDF used by the C++ tests (from the icub-models package)")
# Datasets beside the project (../shared/data), read by tests only, never copied into the repo.
set(DSH_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test datasets")

add_subdirectory(cpp)
if(DSH_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
if(DSH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
