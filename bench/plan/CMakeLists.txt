# sai-bench: scenario benchmarks (issue 3, 20): `sai-bench plan --scene NAME|FILE [--json]
# [--repeats N] [--baseline rrtconnect|rmrc] ...` (`--help`) runs NMPC-MP (or a baseline) in the
# closed loop on the sim arm. Command line: CLI11; JSON: nlohmann-json.
# OMPL's CMake config also lists unversioned boost .so files that only the -dev packages ship;
# libompl.so itself carries its boost dependencies, so only it is linked.
find_package(ompl REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_library(SAI_OMPL_LIBRARY NAMES ompl PATHS ${OMPL_LIBRARY_DIRS} REQUIRED)
# The closed-loop scene runner is shared with the NMPC tests, so it lives in tests/support/ (tests
# must not include bench/ headers).
add_executable(sai-bench main.cpp rrt_baseline.cpp ${PROJECT_SOURCE_DIR}/tests/support/closed_loop.cpp)
target_link_libraries(sai-bench PRIVATE sai_rt sai_sim sai_hal sai_shared ${SAI_OMPL_LIBRARY}
                                        CLI11::CLI11 nlohmann_json::nlohmann_json)
target_include_directories(sai-bench SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
sai_include_view(sai-bench PRIVATE bench/plan tests/support)
target_compile_definitions(sai-bench PRIVATE SAI_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
