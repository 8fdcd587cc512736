# Debian packages (issue 18 §2), one per install component (packaging/install.cmake):
#   sai-common  robot models, scenes, the .proto contract, docs, the service user (sysusers)
#   sai-rt      sai-rt, sai-rt-check, sai-rt.service, /etc/sai/sai-rt.env
#   sai-host    sai-host, sai-skills, host/skill configs, sai-host.service, /etc/sai/sai-host.env
#   sai-tools   saictl, sai-sim, sai-bench, the Python client and generated module
# Built by scripts/package.sh. Shared-library dependencies come from dpkg-shlibdeps for native
# builds; cross builds (no arm64 dpkg database to ask) use SAI_DEB_DEPENDS_* below, the same
# Debian 12 package names.
option(SAI_DEB_SHLIBDEPS "Compute package dependencies with dpkg-shlibdeps" ON)
set(SAI_DEB_COMPONENTS "common;rt;host;tools" CACHE STRING "Components packaged by cpack")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME sai)
set(CPACK_PACKAGE_VENDOR "sai")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "sai maintainers <sai@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time assistive teleoperation for robot arms")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# DESTDIR staging: CMAKE_INSTALL_PREFIX is /usr while the install scripts run, so the units and
# /etc/sai land where a package puts them.
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL ${SAI_DEB_COMPONENTS})
set(CPACK_COMPONENTS_GROUPING IGNORE)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ${SAI_DEB_SHLIBDEPS})
if(NOT CPACK_DEBIAN_PACKAGE_ARCHITECTURE)
  if(CMAKE_CROSSCOMPILING AND SAI_DEB_ARCH)
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${SAI_DEB_ARCH})
  else()
    execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE CPACK_DEBIAN_PACKAGE_ARCHITECTURE
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
endif()

set(_v "${PROJECT_VERSION}")
set(CPACK_DEBIAN_COMMON_PACKAGE_NAME sai-common)
set(CPACK_DEBIAN_COMMON_PACKAGE_ARCHITECTURE all)
set(CPACK_DEBIAN_COMMON_PACKAGE_DEPENDS "systemd")
set(CPACK_COMPONENT_COMMON_DESCRIPTION "sai: robot models, scenes, protocol, docs, service user")
set(CPACK_DEBIAN_RT_PACKAGE_NAME sai-rt)
set(CPACK_COMPONENT_RT_DESCRIPTION "sai-rt: the real-time process that owns the robot (servo, NMPC-MP)")
set(CPACK_DEBIAN_RT_PACKAGE_RECOMMENDS "rt-tests, linux-cpupower")
set(CPACK_DEBIAN_HOST_PACKAGE_NAME sai-host)
set(CPACK_COMPONENT_HOST_DESCRIPTION "sai-host: operator gateway and Skill-CPD shared autonomy")
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME sai-tools)
set(CPACK_COMPONENT_TOOLS_DESCRIPTION "sai tools: saictl, sai-sim, sai-bench, sai-record, the Python client")

# Shared libraries (Debian 12 names) when dpkg-shlibdeps cannot be asked (cross builds).
set(SAI_DEB_DEPENDS_RT "libc6, libgcc-s1, libstdc++6, libprotobuf32, libfcl0.7, liboctomap1.9, libnlopt0, libzmq5, libyaml-cpp0.7, liburdfdom-model3.0")
set(SAI_DEB_DEPENDS_HOST "libc6, libgcc-s1, libstdc++6, libprotobuf32, libzmq5, libyaml-cpp0.7, liburdfdom-model3.0, libzstd1, liblz4-1, zlib1g")
set(SAI_DEB_DEPENDS_TOOLS "libc6, libgcc-s1, libstdc++6, libprotobuf32, libzmq5, libyaml-cpp0.7, liburdfdom-model3.0, libfcl0.7, liboctomap1.9, libnlopt0, libompl16, libgomp1, libzstd1, liblz4-1, zlib1g, libpng16-16")
foreach(c RT HOST TOOLS)
  set(deps "sai-common (= ${_v})")
  if(c STREQUAL "TOOLS")
    string(APPEND deps ", python3, python3-zmq, python3-protobuf")
  endif()
  if(NOT SAI_DEB_SHLIBDEPS)
    string(APPEND deps ", ${SAI_DEB_DEPENDS_${c}}")
  endif()
  # With shlibdeps on, cpack appends the libraries' packages to these.
  set(CPACK_DEBIAN_${c}_PACKAGE_DEPENDS "${deps}")
endforeach()

# Maintainer scripts: the service user, daemon-reload; services are enabled by deploy.sh after
# rt-check, never by installing. conffiles: /etc/sai settings survive upgrades.
set(_deb ${CMAKE_CURRENT_LIST_DIR}/debian)
set(_gen ${PROJECT_BINARY_DIR}/packaging/debian)
file(MAKE_DIRECTORY ${_gen}/common ${_gen}/rt ${_gen}/host)
file(WRITE ${_gen}/rt/conffiles "/etc/sai/sai-rt.env\n/etc/sai/README\n")
file(WRITE ${_gen}/host/conffiles "/etc/sai/sai-host.env\n")
foreach(c common rt host)
  foreach(s postinst prerm postrm)
    if(EXISTS ${_deb}/${c}.${s})
      configure_file(${_deb}/${c}.${s} ${_gen}/${c}/${s} COPYONLY FILE_PERMISSIONS
                     OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    endif()
  endforeach()
endforeach()
set(CPACK_DEBIAN_COMMON_PACKAGE_CONTROL_EXTRA ${_gen}/common/postinst)
set(CPACK_DEBIAN_RT_PACKAGE_CONTROL_EXTRA ${_gen}/rt/conffiles ${_gen}/rt/postinst ${_gen}/rt/prerm)
set(CPACK_DEBIAN_HOST_PACKAGE_CONTROL_EXTRA ${_gen}/host/conffiles ${_gen}/host/postinst ${_gen}/host/prerm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

# package.sh builds first; cpack must not rebuild everything one job at a time ("preinstall").
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)
include(CPack)
