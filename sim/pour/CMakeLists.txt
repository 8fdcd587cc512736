# sai_pour: the pouring scene and the learning environment (DESIGN.md §6).
file(GLOB SAI_POUR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sai_pour STATIC ${SAI_POUR_SOURCES})
target_include_directories(sai_pour PUBLIC ${PROJECT_SOURCE_DIR})
# sai_host_pour: Algorithm 4's action handler (host/pour/action_handler.hpp), one definition.
target_link_libraries(sai_pour PUBLIC sai_liquid sai_sim sai_host_pour sai_shared)
# PNG output of render.cpp (libpng, Debian libpng-dev).
find_package(PNG REQUIRED)
target_link_libraries(sai_pour PRIVATE PNG::PNG)
