# sai_host_pour: PourNet's runtime (issue 15 §4-5): the policy file (reader and writer), the Eigen
# forward pass and the pouring controllers (policy + classical baselines). Depends on sai_shared
# and nlohmann-json only - never LibTorch (sai-train links this library to evaluate and export).
find_package(nlohmann_json 3 REQUIRED)
file(GLOB SAI_HOST_POUR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sai_host_pour STATIC ${SAI_HOST_POUR_SOURCES})
target_include_directories(sai_host_pour PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sai_host_pour PUBLIC sai_shared nlohmann_json::nlohmann_json)
