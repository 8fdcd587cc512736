# Deployment tests (issue 18): the rt-check pre-flight, the installed layout, packages, units,
# deploy.sh. Label `deploy`; they need python3 (Debian's, as the project's scripts use).
find_program(SAI_DEPLOY_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SAI_DEPLOY_PYTHON)
  message(STATUS "tests/deploy: no /usr/bin/python3, deployment tests skipped")
  return()
endif()

add_test(NAME test_rt_check COMMAND ${SAI_DEPLOY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_rt_check.py)
set_tests_properties(test_rt_check PROPERTIES LABELS "deploy;unit" TIMEOUT 300)

# The installed layout: cmake --install into a DESTDIR, installed binaries run with the source and
# build trees out of sight. Needs every installed binary built (the whole build, as in CI).
add_test(NAME test_install
         COMMAND ${SAI_DEPLOY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_install.py
                 --build ${PROJECT_BINARY_DIR} --source ${PROJECT_SOURCE_DIR} --cmake ${CMAKE_COMMAND})
set_tests_properties(test_install PROPERTIES LABELS "deploy;integration" TIMEOUT 600)

# deploy.sh against a fake robot (ssh/scp replaced): dry run, the order of steps, no service
# enabled after a failed rt-check.
add_test(NAME test_deploy COMMAND ${SAI_DEPLOY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_deploy.py)
set_tests_properties(test_deploy PROPERTIES LABELS "deploy;unit" TIMEOUT 300)

# The Debian packages of sai-common and sai-rt, read back with dpkg-deb.
add_test(NAME test_package COMMAND ${SAI_DEPLOY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_package.py
                                   --build ${PROJECT_BINARY_DIR})
set_tests_properties(test_package PROPERTIES LABELS "deploy;integration" TIMEOUT 900)
