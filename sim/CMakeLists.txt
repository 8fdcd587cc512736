# sai_sim: the digital twin's arm (plant, F/T model, sim HAL backend). Depends on shared, hal.
file(GLOB_RECURSE SAI_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/arm/*.cpp)
add_library(sai_sim STATIC ${SAI_SIM_SOURCES})
target_link_libraries(sai_sim PUBLIC sai_hal sai_shared)

# Further sim components (liquid/, pour/, train/, the sai-sim binary) bring their own CMakeLists.
foreach(dir liquid pour train app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The `sim` HAL backend's registration (hal/registry.hpp) and the held liquid (backend/
# liquid_twin.*, PBF from liquid/). An object library, so that its static registrar is always
# linked into the binaries that list it (sai-rt, tests, benches).
add_library(sai_sim_backend OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/backend/sim_backend.cpp
                                   ${CMAKE_CURRENT_SOURCE_DIR}/backend/liquid_twin.cpp)
target_include_directories(sai_sim_backend PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_sim_backend PUBLIC sai_pour sai_liquid sai_sim sai_hal sai_shared)
