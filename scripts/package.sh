#!/usr/bin/env bash
# Debian packages of sai (packaging/cpack.cmake): sai-common, sai-rt, sai-host, sai-tools.
#   scripts/package.sh [--arch amd64|arm64] [--out DIR]
#   amd64 (native): builds what is packaged (target sai_packaged: the installed binaries, not the
#                   tests) in $SAI_BUILD_DIR (default build) and packages all four; dependencies
#                   from dpkg-shlibdeps.
#   arm64 (cross):  scripts/cross-build.sh aarch64 sai-rt sai-canopen (sysroot + the rt
#                   binaries), then sai-common and sai-rt only (what runs on the robot
#                   computer), dependencies listed in cpack.cmake.
# Prints the packages written (default DIR: dist/).
set -euo pipefail
cd "$(dirname "$0")/.."
ARCH=$(dpkg --print-architecture)
OUT=dist
while [ $# -gt 0 ]; do
  case "$1" in
    --arch) ARCH=${2:?--arch needs amd64 or arm64}; shift 2 ;;
    --out) OUT=${2:?--out needs a folder}; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "package.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for tool in dpkg-deb fakeroot; do
  command -v "$tool" >/dev/null || { echo "package.sh: $tool missing: apt-get install dpkg-dev fakeroot" >&2; exit 1; }
done
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
native=$(dpkg --print-architecture)
if [ "$ARCH" = "$native" ]; then
  BUILD_DIR=${SAI_BUILD_DIR:-build}
  bash scripts/build.sh sai_packaged
  cmake -S . -B "$BUILD_DIR" -DSAI_DEB_SHLIBDEPS=ON -DSAI_DEB_COMPONENTS="common;rt;host;tools" >/dev/null
elif [ "$ARCH" = arm64 ]; then
  BUILD_DIR=${SAI_CROSS_BUILD_DIR:-build-aarch64}
  bash scripts/cross-build.sh aarch64 sai-rt sai-canopen
  cmake -S . -B "$BUILD_DIR" -DSAI_DEB_SHLIBDEPS=OFF -DSAI_DEB_ARCH=arm64 -DSAI_DEB_COMPONENTS="common;rt" >/dev/null
else
  echo "package.sh: --arch '$ARCH': use $native (native) or arm64 (cross)" >&2
  exit 2
fi
rm -rf "$BUILD_DIR/_CPack_Packages"
(cd "$BUILD_DIR" && cpack -G DEB -B "$OUT" >/dev/null)
rm -rf "$OUT/_CPack_Packages"
ls -1 "$OUT"/sai-*"_$(grep -m1 'project(sai VERSION' CMakeLists.txt | sed 's/.*VERSION \([0-9.]*\).*/\1/')_"*.deb
