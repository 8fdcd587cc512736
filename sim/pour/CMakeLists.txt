# sai_pour: the pouring scene and the learning environment (DESIGN.md §6).
file(GLOB SAI_POUR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sai_pour STATIC ${SAI_POUR_SOURCES})
sai_include_view(sai_pour PUBLIC sim/pour)
# sai_host_pour: Algorithm 4's action handler (host/pour/action_handler.hpp), one definition,
# used by pour_env.cpp only.
target_link_libraries(sai_pour PUBLIC sai_liquid sai_shared PRIVATE sai_host_pour)
# PNG output of render.cpp (libpng, Debian libpng-dev).
find_package(PNG REQUIRED)
target_link_libraries(sai_pour PRIVATE PNG::PNG)
