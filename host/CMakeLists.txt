# host/: sai-host and its components, each with its own target: netmon/ -> sai_netmon (the
# deadline detector), skill/ -> sai_skill (Skill-CPD), gateway/ -> sai_host.
add_library(sai_netmon STATIC netmon/deadline_detector.cpp)
target_link_libraries(sai_netmon PUBLIC sai_shared)
add_subdirectory(skill)

# sai_host: the operator gateway (issue 4 §3); sai-host: the host server binary.
file(GLOB SAI_HOST_GATEWAY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gateway/*.cpp)
add_library(sai_host STATIC ${SAI_HOST_GATEWAY_SOURCES})
target_include_directories(sai_host PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_host PUBLIC sai_skill sai_netmon sai_proto sai_shared)
add_executable(sai-host main.cpp)
target_link_libraries(sai-host PRIVATE sai_host sai_skill sai_proto sai_shared CLI11::CLI11)
