# sai_skill: what serving Skill-CPD needs (DESIGN.md §5, issue 5): HSMM recognition and model
# files, LQT, CPD, Skill-CPD registration, arbitration, configs, demonstration files (netmon, the
# deadline detector, is sai_netmon in host/). Depends on sai_shared only (Eigen, yaml-cpp): never
# ZeroMQ or protobuf, so sai-host's gateway can wrap it.
set(SAI_SKILL_TOOL_SOURCES skills_cli.cpp skill_eval.cpp feeding_operator.cpp record_import.cpp)
file(GLOB SAI_SKILL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SAI_SKILL_SOURCES EXCLUDE REGEX ".*/skills_main\\.cpp$")
foreach(tool ${SAI_SKILL_TOOL_SOURCES})
  list(REMOVE_ITEM SAI_SKILL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${tool})
endforeach()
add_library(sai_skill STATIC ${SAI_SKILL_SOURCES})
sai_include_view(sai_skill PUBLIC host/skill)
target_link_libraries(sai_skill PUBLIC sai_shared)

# sai_skill_tools: the sub-commands of sai-skills (`sai-host skills` runs it): training and
# evaluation (skills_cli, skill_eval), the scripted feeding operator and the importer of
# sai-host's MCAP recordings (shared/mcap's reader, protobuf: sai_mcap, sai_proto). sai-host does
# not link it.
add_library(sai_skill_tools STATIC ${SAI_SKILL_TOOL_SOURCES})
target_link_libraries(sai_skill_tools PUBLIC sai_skill PRIVATE sai_proto sai_mcap CLI11::CLI11
                                                      nlohmann_json::nlohmann_json)

add_executable(sai-skills skills_main.cpp)
target_link_libraries(sai-skills PRIVATE sai_skill_tools)
