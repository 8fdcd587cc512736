# Include views: the build enforces the folder rules of DESIGN.md §2 (docs/architecture.md).
#
#   sai_include_view(<target> <PUBLIC|PRIVATE|INTERFACE> <path>... [EXCLUDE <path>...])
#
# There is no repository-root include directory. Each library instead gets a generated include
# root, <build>/include-views/<target>/, that holds symbolic links to only the folders (or files)
# it owns, under their repository paths: sai_rt's root holds rt -> <source>/rt, sai_host_pour's
# holds host/pour -> <source>/host/pour. So `#include "shared/math/quaternion.hpp"` keeps working,
# but a target sees only its own folders and those of the libraries it links (their PUBLIC roots
# reach it through target_link_libraries). An include of a folder it may not depend on does not
# compile: "rt/..." from sai_shared is "No such file or directory" (tests/lint/ proves it).
#
# EXCLUDE leaves out paths inside <path> that belong to another library (shared/mcap is sai_mcap's,
# not sai_shared's): <path> is then a real directory with one link per remaining entry, listed
# again whenever an entry is added or removed (CONFIGURE_DEPENDS).
function(sai_include_view target scope)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "EXCLUDE")
  if(NOT scope MATCHES "^(PUBLIC|PRIVATE|INTERFACE)$")
    message(FATAL_ERROR "sai_include_view(${target}): scope must be PUBLIC, PRIVATE or INTERFACE, got '${scope}'")
  endif()
  if(NOT arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "sai_include_view(${target}): no path given")
  endif()
  set(root ${PROJECT_BINARY_DIR}/include-views/${target})
  foreach(path ${arg_UNPARSED_ARGUMENTS})
    set(src ${PROJECT_SOURCE_DIR}/${path})
    if(NOT EXISTS ${src})
      message(FATAL_ERROR "sai_include_view(${target}): ${src} does not exist")
    endif()
    set(excluded)
    foreach(ex ${arg_EXCLUDE})
      if(ex MATCHES "^${path}/[^/]+$")
        list(APPEND excluded ${PROJECT_SOURCE_DIR}/${ex})
      endif()
    endforeach()
    get_filename_component(parent ${root}/${path} DIRECTORY)
    file(MAKE_DIRECTORY ${parent})
    if(excluded)
      if(IS_SYMLINK ${root}/${path})  # was a single link in an earlier configure
        file(REMOVE ${root}/${path})
      endif()
      file(MAKE_DIRECTORY ${root}/${path})
      file(GLOB entries CONFIGURE_DEPENDS LIST_DIRECTORIES true ${src}/*)
      foreach(entry ${entries})
        get_filename_component(name ${entry} NAME)
        if(NOT entry IN_LIST excluded AND NOT name STREQUAL "CMakeLists.txt")
          file(CREATE_LINK ${entry} ${root}/${path}/${name} SYMBOLIC)
        endif()
      endforeach()
    else()
      if(IS_DIRECTORY ${root}/${path} AND NOT IS_SYMLINK ${root}/${path})
        message(FATAL_ERROR "sai_include_view(${target}): ${root}/${path} is a directory from an "
                            "earlier configure (an EXCLUDE was dropped): delete ${root} and configure again")
      endif()
      file(CREATE_LINK ${src} ${root}/${path} SYMBOLIC)
    endif()
  endforeach()
  target_include_directories(${target} ${scope} $<BUILD_INTERFACE:${root}>)
endfunction()
