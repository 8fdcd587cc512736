cmake_minimum_required(VERSION 3.25)
project(sai VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Release (-O3 -DNDEBUG) by default: what goes on the robot is what the default suite tests, and CI
# builds it (one tree for "the default" and "Release"). RelWithDebInfo (-O2 -g) for a debugger.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SAI_WERROR "Treat compiler warnings as errors (on in CI)" ON)
option(SAI_BUILD_TESTS "Build the test suite" ON)
option(SAI_BUILD_BENCH "Build the benchmarks" ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)
if(SAI_WERROR)
  add_compile_options(-Werror)
endif()
# gcc 12 at -O3 (Release; -Os likewise) reports a false -Wrestrict inside libstdc++'s
# operator+(const char*, std::string&&) (GCC bug 105329, fixed in gcc 13), a screenful per use:
# off for those builds of gcc < 13, so the default build is quiet and builds with -Werror.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options($<$<CONFIG:Release,MinSizeRel>:-Wno-restrict>)
endif()

# Sanitizer builds (CI builds them in their own trees, only for the tests they run):
#   -DSAI_SANITIZE=address,undefined   ASan + UBSan (any UB aborts the test)
#   -DSAI_SANITIZE=thread              TSan
set(SAI_SANITIZE "" CACHE STRING "Sanitizers: empty (none), address,undefined, address, undefined or thread")
if(SAI_SANITIZE)
  if(NOT SAI_SANITIZE MATCHES "^(address,undefined|undefined,address|address|undefined|thread)$")
    message(FATAL_ERROR "SAI_SANITIZE='${SAI_SANITIZE}' is not supported: use address,undefined "
                        "(ASan + UBSan) or thread (TSan); TSan cannot be combined with ASan")
  endif()
  add_compile_options(-fsanitize=${SAI_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SAI_SANITIZE})
  if(SAI_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
  # Tells code (the tests' allocation counter) that a sanitizer owns malloc.
  add_compile_definitions(SAI_SANITIZER_BUILD=1)
endif()
# UBSan doubles the compile time of code-heavy translation units (s26, one TU each, CPU s under
# ASan alone -> ASan + UBSan: protoc's sai.pb.cc 9.8 -> 20.7, test_hsmm.cpp 12.0 -> 17.5,
# host/skill/cpd.cpp 6.3 -> 10.3), most of it the null, alignment and vptr checks. The ASan tree
# keeps every UBSan check on sai's own code (the code under test) and drops, to fit CI's budget:
#  * all of UBSan on protoc's generated code (not ours; ASan stays on it; the fuzz tree runs
#    protobuf decoding under clang's UBSan);
#  * null, alignment and vptr in the tests' own translation units (the drivers: gtest's macros
#    and fixtures), where they cost 1/3 of the compile. A header-only template that only a test
#    instantiates (e.g. the SPSC queue) loses those three checks with it; ASan still reports a
#    null dereference as the SEGV it is.
set(SAI_GENERATED_SANITIZE_OPTIONS "")
set(SAI_TEST_SANITIZE_OPTIONS "")
if(SAI_SANITIZE MATCHES "undefined")
  set(SAI_GENERATED_SANITIZE_OPTIONS -fno-sanitize=undefined)
  set(SAI_TEST_SANITIZE_OPTIONS -fno-sanitize=null,alignment,vptr)
endif()
# gcc 12 warns (-Wtsan) that TSan does not model std::atomic_thread_fence. Boost.Asio's
# std_fenced_block (under Boost.Beast: sai_foxglove, sai_web, test_web_server) has one, so with
# -Werror the TSan tree did not build. The targets that include Boost.Asio add these options: the
# warning stays visible, not an error. sai's own code has no fence, and every other target keeps
# -Wtsan as an error, so a fence added to sai's own thread hand-offs (which TSan could not check)
# still fails the TSan build.
set(SAI_ASIO_COMPILE_OPTIONS "")
if(SAI_SANITIZE STREQUAL "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(SAI_ASIO_COMPILE_OPTIONS -Wno-error=tsan)
endif()

# libFuzzer harnesses (tests/fuzz): a separate tree configured with clang++-16
# (scripts/test.sh --fuzz does it), building only the fuzz targets and the libraries they need.
# libstdc++ 12 gates <expected> on __cpp_concepts >= 202002L, which clang 16 does not define yet.
option(SAI_FUZZ "Build the libFuzzer harnesses (needs clang++-16 and libclang-rt-16-dev)" OFF)
if(SAI_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR CMAKE_CXX_COMPILER_VERSION VERSION_LESS 16)
    message(FATAL_ERROR "SAI_FUZZ=ON needs clang 16 or newer (got ${CMAKE_CXX_COMPILER_ID} "
                        "${CMAKE_CXX_COMPILER_VERSION}): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++-16 (Debian: clang-16 libclang-rt-16-dev)")
  endif()
  if(SAI_SANITIZE)
    message(FATAL_ERROR "SAI_FUZZ=ON brings its own sanitizers (address,undefined); leave SAI_SANITIZE empty")
  endif()
  add_compile_options(-D__cpp_concepts=202002L -Wno-builtin-macro-redefined -Wno-macro-redefined
                      -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(SAI_SANITIZER_BUILD=1)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
# Command lines (shared/cli/cli.hpp) and every --json output: header-only, Debian's packages.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)

# Data under ../shared/data is read at run time, never copied (DESIGN.md §2).
set(SAI_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Default SAI_DATA_DIR")

# No repository-root include path: every library exports only its own folders
# (cmake/include_view.cmake), so a forbidden include does not compile.
include(cmake/include_view.cmake)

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
if(SAI_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
if(SAI_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Install rules and packages (docs/deployment.md).
include(packaging/install.cmake)
include(packaging/cpack.cmake)
