# sai_proto: the wire protocol (proto/sai/v1/*.proto -> C++ by protoc at build time, Python for
# tools/python too) plus hand-written helpers (codec: size cap, parse, version, finite checks;
# endpoints). Generated code is compiled without -Werror and included as SYSTEM.
find_package(Protobuf REQUIRED)
find_program(SAI_PROTOC protoc REQUIRED)

file(GLOB SAI_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sai/v1/*.proto)
set(SAI_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(SAI_PROTO_PY_DIR ${CMAKE_CURRENT_BINARY_DIR}/python CACHE INTERNAL "generated Python code")
file(MAKE_DIRECTORY ${SAI_PROTO_GEN_DIR} ${SAI_PROTO_PY_DIR})
set(SAI_PROTO_SRCS)
set(SAI_PROTO_PY)
foreach(p ${SAI_PROTO_FILES})
  get_filename_component(stem ${p} NAME_WE)
  set(cc ${SAI_PROTO_GEN_DIR}/sai/v1/${stem}.pb.cc)
  set(hh ${SAI_PROTO_GEN_DIR}/sai/v1/${stem}.pb.h)
  set(py ${SAI_PROTO_PY_DIR}/sai/v1/${stem}_pb2.py)
  add_custom_command(
    OUTPUT ${cc} ${hh} ${py}
    COMMAND ${SAI_PROTOC} -I ${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${SAI_PROTO_GEN_DIR}
            --python_out=${SAI_PROTO_PY_DIR} ${p}
    DEPENDS ${p}
    COMMENT "protoc ${stem}.proto"
    VERBATIM)
  list(APPEND SAI_PROTO_SRCS ${cc})
  list(APPEND SAI_PROTO_PY ${py})
endforeach()
# The Foxglove schemas sai publishes (foxglove/*.proto, issue 19 §2): C++ only.
file(GLOB SAI_FOXGLOVE_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/*.proto)
set(SAI_FOXGLOVE_SRCS)
set(SAI_FOXGLOVE_HDRS)
foreach(p ${SAI_FOXGLOVE_PROTO_FILES})
  get_filename_component(stem ${p} NAME_WE)
  list(APPEND SAI_FOXGLOVE_SRCS ${SAI_PROTO_GEN_DIR}/foxglove/${stem}.pb.cc)
  list(APPEND SAI_FOXGLOVE_HDRS ${SAI_PROTO_GEN_DIR}/foxglove/${stem}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${SAI_FOXGLOVE_SRCS} ${SAI_FOXGLOVE_HDRS}
  COMMAND ${SAI_PROTOC} -I ${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${SAI_PROTO_GEN_DIR} ${SAI_FOXGLOVE_PROTO_FILES}
  DEPENDS ${SAI_FOXGLOVE_PROTO_FILES}
  COMMENT "protoc foxglove/*.proto"
  VERBATIM)
list(APPEND SAI_PROTO_SRCS ${SAI_FOXGLOVE_SRCS})
set_source_files_properties(${SAI_PROTO_SRCS} PROPERTIES COMPILE_OPTIONS
                                                     "-Wno-error;-w;${SAI_GENERATED_SANITIZE_OPTIONS}")

pkg_check_modules(SAI_PROTO_ZMQ REQUIRED IMPORTED_TARGET libzmq)
add_library(sai_proto STATIC ${SAI_PROTO_SRCS} codec.cpp command_checks.cpp endpoint.cpp curve_keys.cpp)
target_include_directories(sai_proto SYSTEM PUBLIC ${SAI_PROTO_GEN_DIR} ${Protobuf_INCLUDE_DIRS})
sai_include_view(sai_proto PUBLIC proto)
target_link_libraries(sai_proto PUBLIC protobuf::libprotobuf sai_shared PRIVATE PkgConfig::SAI_PROTO_ZMQ)
add_custom_target(sai_proto_python ALL DEPENDS ${SAI_PROTO_PY})
# sai_web_token: the web console's operator tokens (issue 19 §3), HMAC-SHA-256 from libsodium;
# used by sai-host (host/web) and saictl web-token.
pkg_check_modules(SAI_SODIUM REQUIRED IMPORTED_TARGET libsodium)
add_library(sai_web_token STATIC web_token.cpp)
sai_include_view(sai_web_token PUBLIC proto/web_token.hpp)
target_link_libraries(sai_web_token PUBLIC sai_shared PRIVATE PkgConfig::SAI_SODIUM)
