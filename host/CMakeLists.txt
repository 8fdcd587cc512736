# host/: sai-host and its components, each with its own target: netmon/ -> sai_netmon (the
# deadline detector), skill/ -> sai_skill (Skill-CPD), pour/ -> sai_host_pour (PourNet policy
# runtime and pouring controllers, no LibTorch), gateway/ -> sai_host.
add_library(sai_netmon STATIC netmon/deadline_detector.cpp)
sai_include_view(sai_netmon PUBLIC host/netmon)
target_link_libraries(sai_netmon PUBLIC sai_shared)
add_subdirectory(skill)
add_subdirectory(pour)

# sai_host_net: the lifecycle of sai-host's Boost.Beast servers (host/net/beast_listener.hpp: io
# thread, acceptor, shutdown), shared by sai_foxglove and sai_web.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(sai_host_net STATIC net/beast_listener.cpp)
sai_include_view(sai_host_net PUBLIC host/net)
target_link_libraries(sai_host_net PUBLIC sai_shared Boost::boost Threads::Threads)
target_compile_options(sai_host_net PRIVATE ${SAI_ASIO_COMPILE_OPTIONS})  # Boost.Asio under TSan

# sai_foxglove: the Foxglove WebSocket server (issue 19 §2) on Boost.Beast (header-only).
add_library(sai_foxglove STATIC foxglove/foxglove_server.cpp foxglove/scene.cpp)
sai_include_view(sai_foxglove PUBLIC host/foxglove)
target_link_libraries(sai_foxglove PUBLIC sai_proto sai_shared
                                   PRIVATE sai_host_net Boost::boost nlohmann_json::nlohmann_json)
target_compile_options(sai_foxglove PRIVATE ${SAI_ASIO_COMPILE_OPTIONS})  # Boost.Asio under TSan

# sai_host_record: MCAP session recordings and replay (issue 19 §1; the format is shared/mcap).
add_library(sai_host_record STATIC record/recorder.cpp record/replay.cpp)
sai_include_view(sai_host_record PUBLIC host/record)
target_link_libraries(sai_host_record PUBLIC sai_mcap sai_foxglove sai_proto sai_shared Threads::Threads)

# sai_web: the browser operator console's HTTP + WebSocket endpoint (issue 19 §3, docs/web.md),
# Boost.Beast as sai_foxglove; the page itself is web/ (static files, npm packages).
add_library(sai_web STATIC web/web_server.cpp)
sai_include_view(sai_web PUBLIC host/web)
target_link_libraries(sai_web PUBLIC sai_proto sai_shared Threads::Threads
                              PRIVATE sai_host_net sai_foxglove sai_web_token Boost::boost
                                      nlohmann_json::nlohmann_json)
target_compile_options(sai_web PRIVATE ${SAI_ASIO_COMPILE_OPTIONS})  # Boost.Asio under TSan

# sai_host: the operator gateway (issue 4 §3); sai-host: the host server binary.
file(GLOB SAI_HOST_GATEWAY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gateway/*.cpp)
add_library(sai_host STATIC ${SAI_HOST_GATEWAY_SOURCES})
sai_include_view(sai_host PUBLIC host/gateway)
pkg_check_modules(SAI_HOST_ZMQ REQUIRED IMPORTED_TARGET libzmq)
target_link_libraries(sai_host PUBLIC sai_skill sai_netmon sai_pour_service sai_host_record sai_foxglove sai_web sai_proto sai_shared
                               PRIVATE sai_web_token PkgConfig::SAI_HOST_ZMQ)
add_executable(sai-host main.cpp)
target_link_libraries(sai-host PRIVATE sai_host sai_proto sai_shared CLI11::CLI11)
# --web-root's default in the build tree: the console in the source tree (after `npm ci` there).
target_compile_definitions(sai-host PRIVATE SAI_WEB_SOURCE_ROOT="${PROJECT_SOURCE_DIR}/web")
# `sai-host skills ...` runs sai-skills (host/skill/): built with it, not linked into it.
add_dependencies(sai-host sai-skills)
