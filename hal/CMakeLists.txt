# sai_hal: hal::Arm / hal::FtSensor interfaces, the backend registry (registry.hpp), the mock
# backend and the canopen backend (socketcan/: transport, CANopen master, CiA 402 profile, drive
# emulator). Depends on shared only.
file(GLOB_RECURSE SAI_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sai_hal STATIC ${SAI_HAL_SOURCES})
sai_include_view(sai_hal PUBLIC hal)
target_link_libraries(sai_hal PUBLIC sai_shared Threads::Threads)
