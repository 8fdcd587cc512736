# sai_skill: Skill-CPD shared autonomy (DESIGN.md §5, issue 5): HSMM recognition, LQT, CPD,
# Skill-CPD registration, arbitration (netmon, the deadline detector, is sai_netmon in host/). Depends on sai_shared only
# (Eigen, yaml-cpp): never ZeroMQ or protobuf, so sai-host's gateway can wrap it.
file(GLOB SAI_SKILL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SAI_SKILL_SOURCES EXCLUDE REGEX ".*/skills_main\\.cpp$")
add_library(sai_skill STATIC ${SAI_SKILL_SOURCES})
target_include_directories(sai_skill PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_skill PUBLIC sai_shared PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(sai-skills skills_main.cpp)
target_link_libraries(sai-skills PRIVATE sai_skill)
