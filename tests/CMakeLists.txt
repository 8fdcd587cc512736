find_package(GTest REQUIRED)
find_package(orocos_kdl REQUIRED)

# Every tests/unit/test_*.cpp is one gtest executable labelled `unit` (mock HAL, fast);
# every tests/integration/test_*.cpp one labelled `integration` (real processes / sim).
# Every project library that exists is linked into every test.
set(SAI_TEST_LIBS)
foreach(lib sai_client sai_host sai_skill sai_host_pour sai_pour sai_liquid sai_nmpc sai_rt sai_sim sai_hal sai_proto sai_shared)
  if(TARGET ${lib})
    list(APPEND SAI_TEST_LIBS ${lib})
  endif()
endforeach()

function(sai_add_gtest_dir dir label)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.cpp)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/support/alloc_counter.cpp)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${orocos_kdl_INCLUDE_DIRS})
    target_link_libraries(${name} PRIVATE ${SAI_TEST_LIBS} ${orocos_kdl_LIBRARIES}
                                          GTest::gtest GTest::gtest_main Threads::Threads)
    target_compile_definitions(${name} PRIVATE SAI_BINARY_DIR="${PROJECT_BINARY_DIR}"
                                               SAI_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
    if(label STREQUAL "integration")
      # Integration tests start the real binaries.
      foreach(exe sai-rt sai-host saictl sai-sim sai-bench)
        if(TARGET ${exe})
          add_dependencies(${name} ${exe})
        endif()
      endforeach()
    endif()
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES LABELS ${label} TIMEOUT 600)
  endforeach()
endfunction()

sai_add_gtest_dir(unit unit)
sai_add_gtest_dir(integration integration)
