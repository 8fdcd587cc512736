# sim/train (issue 15): PourNet's learning stack and the sai-train binary - the only target that
# links LibTorch (Debian libtorch-dev, CPU; OpenBLAS from libopenblas0-pthread, one thread).
#   sai_train_core  config, curriculum + domain-randomised ROM environments, GAE, ROM
#                   calibration, evaluation (no LibTorch: the tests link it freely)
#   sai_train       PPO + ICM trainer (LibTorch)
#   sai-train       the command line (CLI11), with OpenMPI scale-out
find_package(NLopt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_library(sai_train_core STATIC train_config.cpp pour_vector_env.cpp calibrate.cpp evaluate.cpp)
sai_include_view(sai_train_core PUBLIC sim/train)
target_link_libraries(sai_train_core PUBLIC sai_pour sai_host_pour sai_shared
                                     PRIVATE NLopt::nlopt nlohmann_json::nlohmann_json)

find_package(Torch QUIET)
find_package(MPI COMPONENTS CXX QUIET)
if(NOT Torch_FOUND OR NOT MPI_CXX_FOUND)
  message(WARNING "sai-train not built: needs LibTorch (libtorch-dev) and OpenMPI "
                  "(libopenmpi-dev); scripts/setup.sh installs them")
  return()
endif()
# Torch's imported targets are directory-scoped: make them visible to tests/train.
foreach(t torch torch_cpu torch_library c10 caffe2::mkl caffe2::protobuf protobuf::libprotobuf)
  if(TARGET ${t})
    get_target_property(imported ${t} IMPORTED)
    if(imported)
      set_target_properties(${t} PROPERTIES IMPORTED_GLOBAL TRUE)
    endif()
  endif()
endforeach()
add_library(sai_train STATIC ppo.cpp train_loop.cpp)
# LibTorch's headers are not warning-clean under -Wpedantic: include them as system headers.
target_include_directories(sai_train SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
target_link_libraries(sai_train PUBLIC sai_train_core ${TORCH_LIBRARIES})
add_executable(sai-train main.cpp)
target_link_libraries(sai-train PRIVATE sai_train CLI11::CLI11 MPI::MPI_CXX nlohmann_json::nlohmann_json)
