# sai_sim: the digital twin's arm (plant, F/T model, sim HAL backend). Depends on shared, hal.
file(GLOB_RECURSE SAI_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/arm/*.cpp)
add_library(sai_sim STATIC ${SAI_SIM_SOURCES})
sai_include_view(sai_sim PUBLIC sim/arm)
target_link_libraries(sai_sim PUBLIC sai_hal sai_shared)

# Further sim components, each with its own CMakeLists: the PBF solver, the pouring scene, the
# PourNet trainer (sai-train, the only LibTorch user), the sai-sim binary.
add_subdirectory(liquid)
add_subdirectory(pour)
add_subdirectory(train)
add_subdirectory(app)

# The `sim` HAL backend's registration (hal/registry.hpp) and the held liquid (backend/
# liquid_twin.*, PBF from liquid/). An object library, so that its static registrar is always
# linked into the binaries that list it (sai-rt, tests, benches).
add_library(sai_sim_backend OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/backend/sim_backend.cpp
                                   ${CMAKE_CURRENT_SOURCE_DIR}/backend/liquid_twin.cpp)
sai_include_view(sai_sim_backend PUBLIC sim/backend)
target_link_libraries(sai_sim_backend PUBLIC sai_pour sai_liquid sai_sim sai_shared PRIVATE sai_hal)
