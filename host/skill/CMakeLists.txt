# sai_skill: Skill-CPD shared autonomy (DESIGN.md §5, issue 5): HSMM recognition, LQT, CPD,
# Skill-CPD registration, arbitration, and netmon (deadline detector). Depends on sai_shared only
# (Eigen, yaml-cpp): never ZeroMQ or protobuf, so sai-host's gateway can wrap it.
file(GLOB SAI_SKILL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${PROJECT_SOURCE_DIR}/host/netmon/*.cpp)
list(FILTER SAI_SKILL_SOURCES EXCLUDE REGEX ".*/skills_main\\.cpp$")
add_library(sai_skill STATIC ${SAI_SKILL_SOURCES})
target_include_directories(sai_skill PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_skill PUBLIC sai_shared)

add_executable(sai-skills skills_main.cpp)
target_link_libraries(sai-skills PRIVATE sai_skill)
