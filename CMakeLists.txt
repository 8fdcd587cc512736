cmake_minimum_required(VERSION 3.25)
project(sai VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SAI_WERROR "Treat compiler warnings as errors (on in CI)" ON)
option(SAI_BUILD_TESTS "Build the test suite" ON)
option(SAI_BUILD_BENCH "Build the benchmarks" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(SAI_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)

# Data under ../shared/data is read at run time, never copied (DESIGN.md §2).
set(SAI_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Default SAI_DATA_DIR")

add_subdirectory(shared)
add_subdirectory(hal)
add_subdirectory(sim)
add_subdirectory(proto)  # before rt/ and host/, which link sai_proto
add_subdirectory(rt)
add_subdirectory(host)
add_subdirectory(tools)

if(SAI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SAI_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Install rules and packages (docs/deployment.md).
include(packaging/install.cmake)
include(packaging/cpack.cmake)
