# Compile probes of the layering (issue 14 §1, cmake/include_view.cmake): the build, not only
# scripts/check-layers.sh, keeps a folder from including what it may not depend on.
#
#   sai_layer_probe(<target> ALLOWED <header> FORBIDDEN <header>...)
#
# Each probe is a one-line source `#include "<header>"` compiled with <target>'s own include
# directories and the usage requirements of the project libraries <target> links (an OBJECT
# library outside `all`).
# test_layer_probes builds them one by one: the ALLOWED probe must compile (the view works), every
# FORBIDDEN probe must fail with "<header>: No such file or directory" (the header exists in the
# source tree, so only the include path hides it). Were a repository-root include path, or a
# PUBLIC dependency that leaks a layer, ever added back, a forbidden probe would compile and the
# test fail.
set(SAI_PROBE_SRC_DIR ${CMAKE_CURRENT_BINARY_DIR}/probes)
set(SAI_PROBE_ARGS)
function(sai_layer_probe target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "ALLOWED" "FORBIDDEN")
  if(NOT TARGET ${target} OR NOT arg_ALLOWED OR NOT arg_FORBIDDEN OR arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "sai_layer_probe(${target}): needs an existing target, ALLOWED <header> "
                        "and FORBIDDEN <header>...")
  endif()
  set(i 0)
  foreach(header ${arg_ALLOWED} ${arg_FORBIDDEN})
    if(NOT EXISTS ${PROJECT_SOURCE_DIR}/${header})
      message(FATAL_ERROR "sai_layer_probe(${target}): ${header} is not in the source tree, so a "
                          "failure to include it would prove nothing")
    endif()
    if(i EQUAL 0)
      set(kind allowed)
    else()
      set(kind forbidden${i})
    endif()
    set(probe sai_probe_${target}_${kind})
    file(CONFIGURE OUTPUT ${SAI_PROBE_SRC_DIR}/${probe}.cpp CONTENT "#include \"${header}\"\n")
    add_library(${probe} OBJECT EXCLUDE_FROM_ALL ${SAI_PROBE_SRC_DIR}/${probe}.cpp)
    target_include_directories(${probe} PRIVATE $<TARGET_PROPERTY:${target},INCLUDE_DIRECTORIES>)
    target_compile_definitions(${probe} PRIVATE $<TARGET_PROPERTY:${target},COMPILE_DEFINITIONS>)
    # The project libraries it links (third-party imported targets are folder-scoped, and their
    # headers are no layer).
    target_link_libraries(${probe} PRIVATE
                          "$<FILTER:$<TARGET_PROPERTY:${target},LINK_LIBRARIES>,INCLUDE,^sai_>")
    list(APPEND SAI_PROBE_ARGS ${kind}:${probe}:${header})
    math(EXPR i "${i} + 1")
  endforeach()
  set(SAI_PROBE_ARGS ${SAI_PROBE_ARGS} PARENT_SCOPE)
endfunction()

# The rules of DESIGN.md §2, one probe per layer (and sai-rt, which links the sim backend only).
sai_layer_probe(sai_shared ALLOWED shared/error.hpp FORBIDDEN rt/servo/servo_loop.hpp hal/types.hpp
                shared/mcap/mcap_format.hpp)
sai_layer_probe(sai_hal ALLOWED shared/error.hpp FORBIDDEN rt/servo/servo_loop.hpp sim/arm/sim_arm.hpp)
sai_layer_probe(sai_proto ALLOWED shared/error.hpp FORBIDDEN rt/servo/servo_loop.hpp
                host/gateway/gateway.hpp)
sai_layer_probe(sai_sim ALLOWED hal/types.hpp FORBIDDEN rt/servo/servo_loop.hpp
                host/gateway/gateway.hpp)
sai_layer_probe(sai_rt ALLOWED hal/types.hpp FORBIDDEN host/gateway/gateway.hpp
                sim/arm/sim_arm.hpp tools/client/trajectory.hpp)
sai_layer_probe(sai-rt ALLOWED proto/limits.hpp FORBIDDEN sim/backend/liquid_twin.hpp
                sim/arm/sim_arm.hpp)
sai_layer_probe(sai_skill ALLOWED shared/error.hpp FORBIDDEN proto/limits.hpp hal/types.hpp
                host/gateway/gateway.hpp)
sai_layer_probe(sai_host ALLOWED proto/limits.hpp FORBIDDEN hal/types.hpp rt/servo/servo_loop.hpp)
sai_layer_probe(sai_client ALLOWED proto/limits.hpp FORBIDDEN hal/types.hpp
                host/gateway/gateway.hpp)
# A test sees what it links and tests/support, never bench/.
sai_layer_probe(test_nmpc ALLOWED tests/support/finite_difference.hpp FORBIDDEN
                bench/plan/rrt_baseline.hpp host/gateway/gateway.hpp)

add_test(NAME test_layer_probes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layer_probes.sh ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR}
                 ${SAI_PROBE_ARGS})
# It runs the build tool in this build tree: never beside another test that does.
set_tests_properties(test_layer_probes PROPERTIES LABELS lint TIMEOUT 600 RESOURCE_LOCK build_tree)
