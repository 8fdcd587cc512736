# sai_host_pour: PourNet's runtime (issue 15 §4-5): the policy file (reader and writer), the Eigen
# forward pass, the pouring controllers (policy + classical baselines), Algorithm 4's action
# handler and the pour task's state machine (issue 16 §3). Depends on sai_shared and
# nlohmann-json only - never LibTorch or protobuf (sai-train and sai_pour link this library).
find_package(nlohmann_json 3 REQUIRED)
add_library(sai_host_pour STATIC action_handler.cpp controllers.cpp mlp_policy.cpp policy_file.cpp
                                 pour_config.cpp pour_task.cpp reach.cpp)
sai_include_view(sai_host_pour PUBLIC host/pour)
target_link_libraries(sai_host_pour PUBLIC sai_shared PRIVATE nlohmann_json::nlohmann_json)
# sai_pour_service: the pour task behind sai-host's gateway (PourRequest / PourCancel /
# PourStatus on the wire).
add_library(sai_pour_service STATIC pour_service.cpp)
target_link_libraries(sai_pour_service PUBLIC sai_host_pour sai_proto sai_shared)
