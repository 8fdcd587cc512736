# host/: sai-host and its components. Components with their own CMakeLists (skill/ -> sai_skill,
# pour/ -> sai_host_pour, ...) are added here.
foreach(dir skill pour)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
