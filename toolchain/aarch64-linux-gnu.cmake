# Cross toolchain for an arm64 (aarch64) robot computer running Debian 12 (docs/deployment.md):
# Debian's g++-aarch64-linux-gnu, an arm64 sysroot made by scripts/cross-build.sh from Debian's
# arm64 packages (never installed on the build machine), and the build machine's protoc (the
# same protobuf version as the sysroot's libprotobuf-dev: both Debian 12).
#   cmake -S . -B build-aarch64 -DCMAKE_TOOLCHAIN_FILE=toolchain/aarch64-linux-gnu.cmake \
#         -DSAI_SYSROOT=$HOME/.cache/sai/sysroot-arm64
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(SAI_TRIPLET aarch64-linux-gnu)

if(NOT SAI_SYSROOT)
  if(DEFINED ENV{SAI_SYSROOT})
    set(SAI_SYSROOT $ENV{SAI_SYSROOT})
  else()
    set(SAI_SYSROOT $ENV{HOME}/.cache/sai/sysroot-arm64)
  endif()
endif()
if(NOT EXISTS ${SAI_SYSROOT}/usr/include/${SAI_TRIPLET})
  message(FATAL_ERROR "arm64 sysroot ${SAI_SYSROOT} is missing or incomplete: run "
                      "scripts/cross-build.sh aarch64 (it builds it), or pass -DSAI_SYSROOT=DIR")
endif()
# Passed on to try_compile projects.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES SAI_SYSROOT)

set(CMAKE_C_COMPILER ${SAI_TRIPLET}-gcc-12)
set(CMAKE_CXX_COMPILER ${SAI_TRIPLET}-g++-12)
set(CMAKE_SYSROOT ${SAI_SYSROOT})
set(CMAKE_FIND_ROOT_PATH ${SAI_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # protoc, python3: the build machine's
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_LIBRARY_ARCHITECTURE ${SAI_TRIPLET})

# pkg-config (urdfdom, ccd, libzmq) from the sysroot only.
set(ENV{PKG_CONFIG_DIR} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${SAI_SYSROOT})
set(ENV{PKG_CONFIG_LIBDIR}
    "${SAI_SYSROOT}/usr/lib/${SAI_TRIPLET}/pkgconfig:${SAI_SYSROOT}/usr/lib/pkgconfig:${SAI_SYSROOT}/usr/share/pkgconfig")

# Unit tests run under qemu-user (ctest uses this for add_test commands of built executables).
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static;-L;${SAI_SYSROOT})
set(SAI_DEB_ARCH arm64)
