# sai-sim: the liquid simulator's command line (docs/pouring.md).
add_executable(sai-sim main.cpp)
target_link_libraries(sai-sim PRIVATE sai_pour sai_liquid sai_sim sai_shared CLI11::CLI11
                                      nlohmann_json::nlohmann_json)
