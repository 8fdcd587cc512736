# Install rules (issue 18 §2, docs/deployment.md), one component per Debian package:
#   common  configs every process reads (robots, scenes), the .proto contract, docs
#   rt      sai-rt (+ HAL backends' binaries), sai-rt-check, sai-rt.service, /etc/sai/sai-rt.env
#   host    sai-host, sai-skills, host and skill configs, sai-host.service, /etc/sai/sai-host.env
#   tools   saictl, sai-sim, sai-bench, liquids/containers, the Python client + generated module
# Layout: <prefix>/bin, <prefix>/share/sai (the config search path's packaged folder),
# <prefix>/share/doc/sai, <prefix>/lib/python3/dist-packages, <prefix>/lib/systemd/system,
# <sysconfdir>/sai (/etc/sai for the /usr prefix). Installed binaries never read the source tree.
include(GNUInstallDirs)

set(SAI_SHARE_DIR ${CMAKE_INSTALL_DATADIR}/sai)

# sai_packaged: everything the install rules below take from the build (the installed binaries
# and the generated Python module), so scripts/package.sh builds only that, not the tests.
add_custom_target(sai_packaged)
if(TARGET sai_proto_python)
  add_dependencies(sai_packaged sai_proto_python)
endif()
function(sai_install_programs component)
  foreach(exe ${ARGN})
    if(TARGET ${exe})
      install(TARGETS ${exe} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ${component})
      add_dependencies(sai_packaged ${exe})
    endif()
  endforeach()
endfunction()

# Binaries. A binary added later must be listed here (tests/deploy/test_install.py fails on an
# add_executable target under rt/, host/, hal/, sim/ or tools/ that is not installed).
sai_install_programs(rt sai-rt sai-canopen)
sai_install_programs(host sai-host sai-skills)
sai_install_programs(tools saictl sai-sim sai-bench sai-train sai-netem sai-record)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/rt-check.sh DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME sai-rt-check COMPONENT rt)

# Configs, by the process that reads them.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/robots ${PROJECT_SOURCE_DIR}/config/scenes
        DESTINATION ${SAI_SHARE_DIR} COMPONENT common)
foreach(dir hal)
  if(EXISTS ${PROJECT_SOURCE_DIR}/config/${dir})
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/${dir} DESTINATION ${SAI_SHARE_DIR} COMPONENT rt)
  endif()
endforeach()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/host ${PROJECT_SOURCE_DIR}/config/skills
        DESTINATION ${SAI_SHARE_DIR} COMPONENT host)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/liquids ${PROJECT_SOURCE_DIR}/config/containers
        DESTINATION ${SAI_SHARE_DIR} COMPONENT tools)
if(EXISTS ${PROJECT_SOURCE_DIR}/web)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/web/ DESTINATION ${SAI_SHARE_DIR}/web COMPONENT host
          PATTERN node_modules EXCLUDE PATTERN test EXCLUDE PATTERN tests EXCLUDE)
endif()

# The wire contract and the Python client (import sai_client; sai.v1.sai_pb2).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/proto/sai DESTINATION ${SAI_SHARE_DIR}/proto
        COMPONENT common FILES_MATCHING PATTERN "*.proto")
set(SAI_PYTHON_DIR lib/python3/dist-packages)
install(DIRECTORY ${SAI_PROTO_PY_DIR}/sai DESTINATION ${SAI_PYTHON_DIR} COMPONENT tools
        FILES_MATCHING PATTERN "*.py")
install(FILES ${PROJECT_SOURCE_DIR}/tools/python/sai_client.py DESTINATION ${SAI_PYTHON_DIR}
        COMPONENT tools)

# Docs.
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT common)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT common
        FILES_MATCHING PATTERN "*.md" PATTERN "*.png")

# The service user (systemd-sysusers; the packages' postinst runs it).
install(FILES ${CMAKE_CURRENT_LIST_DIR}/systemd/sai.sysusers DESTINATION lib/sysusers.d
        RENAME sai.conf COMPONENT common)

# /etc/sai samples (conffiles in the packages) and the systemd units, placed at install time so
# they follow the prefix actually installed to (cmake --install --prefix P, or /usr for the
# packages): <sysconfdir> is /etc for the /usr prefix, else P/etc; ExecStart= names P/bin.
set(SAI_INSTALL_PRELUDE "
  if(\"\${CMAKE_INSTALL_PREFIX}\" STREQUAL \"/usr\")
    set(SAI_SYSCONFDIR /etc)
  else()
    set(SAI_SYSCONFDIR \"\${CMAKE_INSTALL_PREFIX}/etc\")
  endif()
  set(SAI_BINDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}\")
  set(SAI_DOCDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}\")
  set(SAI_UNITDIR \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\")
")
foreach(spec "sai-rt;rt;sai-rt.env README" "sai-host;host;sai-host.env")
  list(GET spec 0 unit)
  list(GET spec 1 component)
  list(GET spec 2 etc_files)
  separate_arguments(etc_files)
  list(TRANSFORM etc_files PREPEND "${CMAKE_CURRENT_LIST_DIR}/etc/")
  string(REPLACE ";" "\" \"" etc_quoted "${etc_files}")
  install(CODE "${SAI_INSTALL_PRELUDE}
    file(INSTALL \"${etc_quoted}\" DESTINATION \"\${SAI_SYSCONFDIR}/sai\")
    configure_file(\"${CMAKE_CURRENT_LIST_DIR}/systemd/${unit}.service.in\"
                   \"\${SAI_UNITDIR}/${unit}.service\" @ONLY)
    message(STATUS \"Installing: \${SAI_UNITDIR}/${unit}.service\")
  " COMPONENT ${component})
endforeach()
install(CODE "${SAI_INSTALL_PRELUDE}
  file(MAKE_DIRECTORY \"\$ENV{DESTDIR}\${SAI_SYSCONFDIR}/sai/keys/clients\")
" COMPONENT host)
