# Recording (issue 19 §1): sai-host's MCAP recordings checked by the official reader (npm
# @mcap/core + @mcap/support + @mcap/nodejs), and its Foxglove WebSocket server (§2) by the
# reference client (@foxglove/ws-protocol + ws); versions pinned in js/package-lock.json. The
# record_npm_ci fixture installs exactly those versions into the build tree with `npm ci` (node
# and npm from scripts/setup.sh; the npm registry, or npm's cache, is needed once); without node
# or the packages the check exits 77 and ctest shows it as skipped, never as passed.
set(SAI_RECORD_JS_DIR ${CMAKE_CURRENT_BINARY_DIR}/js)
foreach(f package.json package-lock.json check_mcap.cjs foxglove_check.cjs)
  configure_file(js/${f} ${SAI_RECORD_JS_DIR}/${f} COPYONLY)
endforeach()
find_program(SAI_NPM npm)
if(SAI_NPM)
  add_test(NAME record_npm_ci
           COMMAND sh -c "cd '${SAI_RECORD_JS_DIR}' && '${SAI_NPM}' ci --ignore-scripts --no-audit --no-fund || { echo 'record_npm_ci: npm ci failed (no registry?): the record checks will be skipped'; exit 0; }")
  set_tests_properties(record_npm_ci PROPERTIES FIXTURES_SETUP record_js LABELS record TIMEOUT 300)
endif()
if(TARGET sai-rt AND TARGET sai-host AND TARGET saictl AND TARGET sai-record)
  add_test(NAME test_mcap_official_reader
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/official_reader.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/config/robots/jaco2.yaml ${SAI_RECORD_JS_DIR})
  set_tests_properties(test_mcap_official_reader PROPERTIES LABELS record TIMEOUT 180
                       FIXTURES_REQUIRED record_js SKIP_RETURN_CODE ${SAI_TEST_SKIP_CODE})
endif()
if(TARGET sai-rt AND TARGET sai-host)
  add_test(NAME test_foxglove_client
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/foxglove_client.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/config/robots/jaco2.yaml ${SAI_RECORD_JS_DIR})
  set_tests_properties(test_foxglove_client PROPERTIES LABELS record TIMEOUT 120
                       FIXTURES_REQUIRED record_js SKIP_RETURN_CODE ${SAI_TEST_SKIP_CODE})
endif()
