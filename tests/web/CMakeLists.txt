# The web operator console (issue 19 §3, docs/web.md) in a real browser: headless Chromium
# (Debian `chromium`) driven by puppeteer-core, both pinned by web/package-lock.json. The
# web_npm_ci fixture copies the console into the build tree and runs `npm ci` there (the npm
# registry, or npm's cache, is needed once); test_web_console serves that copy from sai-host.
# Missing chromium, node or packages FAIL with what to run; only SAI_SKIP_WEB=1 skips (exit 77).
set(SAI_WEB_COPY ${CMAKE_CURRENT_BINARY_DIR}/console)
foreach(f index.html app.js style.css package.json package-lock.json)
  configure_file(${PROJECT_SOURCE_DIR}/web/${f} ${SAI_WEB_COPY}/${f} COPYONLY)
endforeach()
add_test(NAME web_npm_ci COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/npm_ci.sh ${SAI_WEB_COPY})
set_tests_properties(web_npm_ci PROPERTIES FIXTURES_SETUP web_js LABELS web TIMEOUT 300)
if(TARGET sai-rt AND TARGET sai-host AND TARGET saictl)
  add_test(NAME test_web_console
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/web_console.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/config/robots/jaco2.yaml ${SAI_WEB_COPY}
                   ${CMAKE_CURRENT_BINARY_DIR}/screenshots)
  # RUN_SERIAL: headless Chromium and the whole stack starve each other when ctest -j runs other
  # integration tests beside it (the page then misses its lease renewals and jog cadence).
  set_tests_properties(test_web_console PROPERTIES LABELS "web;integration" TIMEOUT 240 RUN_SERIAL TRUE
                       FIXTURES_REQUIRED web_js SKIP_RETURN_CODE ${SAI_TEST_SKIP_CODE})
endif()
