# sai_shared: math, kinematics, robot models, config loading, RT primitives, filters.
# May depend on Eigen and yaml-cpp (and liburdfdom for URDF chains) only (DESIGN.md §2).
file(GLOB_RECURSE SAI_SHARED_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sai_shared STATIC ${SAI_SHARED_SOURCES})
target_include_directories(sai_shared PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_shared PUBLIC Eigen3::Eigen yaml-cpp Threads::Threads
                                 PRIVATE PkgConfig::URDFDOM)
target_compile_definitions(sai_shared PUBLIC SAI_DEFAULT_DATA_DIR="${SAI_DEFAULT_DATA_DIR}"
                                             SAI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
