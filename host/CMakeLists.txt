# host/: sai-host and its components. Components with their own CMakeLists (skill/ -> sai_skill,
# pour/ -> sai_host_pour, ...) are added here.
foreach(dir skill pour)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# sai_foxglove: the Foxglove WebSocket server (issue 19 §2) on Boost.Beast (header-only).
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(sai_foxglove STATIC foxglove/foxglove_server.cpp foxglove/scene.cpp)
target_include_directories(sai_foxglove PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_foxglove PUBLIC sai_proto sai_shared Threads::Threads
                                   PRIVATE Boost::boost nlohmann_json::nlohmann_json)

# sai_host_record: MCAP session recordings and replay (issue 19 §1; the format is shared/mcap).
add_library(sai_host_record STATIC record/recorder.cpp record/replay.cpp)
target_include_directories(sai_host_record PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_host_record PUBLIC sai_mcap sai_foxglove sai_proto sai_shared Threads::Threads)

# sai_host: the operator gateway (issue 4 §3); sai-host: the host server binary.
file(GLOB SAI_HOST_GATEWAY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gateway/*.cpp)
add_library(sai_host STATIC ${SAI_HOST_GATEWAY_SOURCES})
target_include_directories(sai_host PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_host PUBLIC sai_skill sai_host_record sai_foxglove sai_proto sai_shared)
add_executable(sai-host main.cpp)
target_link_libraries(sai-host PRIVATE sai_host)
