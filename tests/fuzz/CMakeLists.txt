# libFuzzer harnesses (SAI_FUZZ=ON: a separate tree configured with clang++-16, see the top-level
# CMakeLists.txt and scripts/test.sh --fuzz). One fuzz_<name>.cpp per harness; its seed corpus
# (small, committed; every crash found is added here as a regression input) is corpus/<name>/.
# Label `fuzz`: each runs SAI_FUZZ_RUNS inputs (fixed seed; at most 120 s as a safety bound on a
# slow machine) starting from its corpus, which includes every regression input; new inputs
# go to the build tree, never into the source tree. `scripts/fuzz.sh NAME SECONDS` runs one longer.
set(SAI_FUZZ_RUNS 5000 CACHE STRING "inputs per harness in the `fuzz` ctest label")
add_custom_target(sai_fuzz_targets)

function(sai_add_fuzzer name)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # fuzz_util.hpp
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE SAI_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
  add_dependencies(sai_fuzz_targets fuzz_${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${name})
  add_test(NAME fuzz_${name}
           COMMAND sh -c "mkdir -p '${work}/corpus' '${work}/artifacts' && exec \"$0\" \"$@\""
                   $<TARGET_FILE:fuzz_${name}> -runs=${SAI_FUZZ_RUNS} -seed=1 -max_len=16384
                   -timeout=25 -rss_limit_mb=2048 -max_total_time=120
                   -artifact_prefix=${work}/artifacts/ ${work}/corpus
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 400)
endfunction()

sai_add_fuzzer(proto_decode sai_proto)
sai_add_fuzzer(gateway_request sai_host)
sai_add_fuzzer(robot_yaml sai_shared)
sai_add_fuzzer(scene_yaml sai_rt)
sai_add_fuzzer(skill_yaml sai_skill)
sai_add_fuzzer(hsmm_model sai_skill)
sai_add_fuzzer(liquid_yaml sai_liquid)
sai_add_fuzzer(container_yaml sai_liquid)
sai_add_fuzzer(gateway_yaml sai_host)
sai_add_fuzzer(mcap_reader sai_mcap)
