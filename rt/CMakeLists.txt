# sai_rt: RT runtime, servo loop, F/T pipeline, planners (plan/, nmpc/), comms (every
# rt/<component>/*.cpp); the sai-rt binary (main.cpp). Depends on shared, hal, proto, FCL, libccd,
# NLopt, OctoMap, ZeroMQ (DESIGN.md §2). main.cpp picks the HAL backend by name through
# hal/registry.hpp and includes no backend header; the sim backend comes from sai_sim_backend.
find_package(fcl REQUIRED)
find_package(NLopt REQUIRED)
find_package(octomap REQUIRED)
pkg_check_modules(CCD REQUIRED IMPORTED_TARGET ccd)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(nlohmann_json REQUIRED)  # rt/report/histogram_dump.cpp
# OMPL: NMPC-MP's global guidance (rt/nmpc/guidance.cpp), run only in its own non-RT worker
# thread. Its CMake config lists unversioned boost .so files that only the -dev packages ship;
# libompl.so carries its boost dependencies, so only it is linked (as bench/plan does).
find_package(ompl REQUIRED)
find_library(SAI_OMPL_LIBRARY NAMES ompl PATHS ${OMPL_LIBRARY_DIRS} REQUIRED)

file(GLOB_RECURSE SAI_RT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(sai_rt STATIC ${SAI_RT_SOURCES})
target_link_libraries(sai_rt PUBLIC sai_hal sai_shared sai_proto fcl NLopt::nlopt PkgConfig::CCD
                                    PkgConfig::ZMQ ${OCTOMAP_LIBRARIES})
target_include_directories(sai_rt SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_include_directories(sai_rt SYSTEM PRIVATE ${OMPL_INCLUDE_DIR} ${OMPL_INCLUDE_DIRS})
target_link_libraries(sai_rt PUBLIC ${SAI_OMPL_LIBRARY})
target_link_libraries(sai_rt PRIVATE nlohmann_json::nlohmann_json)

add_executable(sai-rt main.cpp)
# sai_sim_backend registers the `sim` backend with the HAL registry; main.cpp includes no sim/
# header (scripts/check-layers.sh checks it).
target_link_libraries(sai-rt PRIVATE sai_rt sai_sim_backend sai_hal sai_proto sai_shared CLI11::CLI11
                                     nlohmann_json::nlohmann_json)
