# Toolchain for an x86-64 robot computer (docs/deployment.md): Debian 12's native gcc 12 with
# the deployment's settings made explicit, so a build for the robot does not depend on what the
# build machine's defaults happen to be. On an amd64 Debian 12 build machine the result runs on
# the robot as is; packages: scripts/package.sh --arch amd64.
#   cmake -S . -B build-x86_64 -DCMAKE_TOOLCHAIN_FILE=toolchain/x86_64-linux-gnu.cmake
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(SAI_TRIPLET x86_64-linux-gnu)
find_program(SAI_X86_64_CXX NAMES ${SAI_TRIPLET}-g++-12 g++-12 REQUIRED)
find_program(SAI_X86_64_CC NAMES ${SAI_TRIPLET}-gcc-12 gcc-12 REQUIRED)
set(CMAKE_C_COMPILER ${SAI_X86_64_CC})
set(CMAKE_CXX_COMPILER ${SAI_X86_64_CXX})
set(CMAKE_LIBRARY_ARCHITECTURE ${SAI_TRIPLET})
# Baseline x86-64 (any robot PC); pass -DCMAKE_CXX_FLAGS=-march=native when building on the robot.
set(CMAKE_CXX_FLAGS_INIT "-march=x86-64 -mtune=generic")
set(SAI_DEB_ARCH amd64)
