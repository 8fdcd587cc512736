# sai-sim: the liquid simulator's command line (docs/pouring.md).
add_executable(sai-sim main.cpp)
target_link_libraries(sai-sim PRIVATE sai_pour)
