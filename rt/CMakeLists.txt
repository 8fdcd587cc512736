# sai_rt: RT runtime, servo loop, F/T pipeline (and every other rt/<component>/); the sai-rt
# binary (main.cpp). Depends on shared and hal; main.cpp also on sim for the --hal sim backend.
file(GLOB_RECURSE SAI_RT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(sai_rt STATIC ${SAI_RT_SOURCES})
target_link_libraries(sai_rt PUBLIC sai_hal sai_shared)

add_executable(sai-rt main.cpp)
target_link_libraries(sai-rt PRIVATE sai_rt sai_sim sai_hal sai_shared)
