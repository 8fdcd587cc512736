#!/usr/bin/env bash
# Cross-build sai-rt and its unit tests for an arm64 robot computer (docs/deployment.md):
#   scripts/cross-build.sh aarch64 [--test] [TARGET...]
#   1. installs the cross compiler and qemu-user (Debian: g++-aarch64-linux-gnu, qemu-user-static)
#   2. builds an arm64 sysroot from Debian 12's arm64 packages without touching the build
#      machine's dpkg: a private apt state resolves and downloads the -dev packages and their
#      dependencies, dpkg -x unpacks them (cached in $SAI_SYSROOT, default
#      ~/.cache/sai/sysroot-arm64; rebuilt when the package list changes)
#   3. configures build-aarch64 with toolchain/aarch64-linux-gnu.cmake and builds sai-rt and the
#      unit tests (or TARGET...)
#   --test: then runs the unit tests under qemu-aarch64 (ctest -L unit)
# Env: SAI_CROSS_BUILD_DIR (default build-aarch64), SAI_SYSROOT, SAI_CROSS_TESTS (ctest -R regex).
set -euo pipefail
cd "$(dirname "$0")/.."
ARCH=${1:-}
[ "$ARCH" = aarch64 ] || { echo "cross-build.sh: the first argument is the target: aarch64 (got '${ARCH}')" >&2; exit 2; }
shift
RUN_TESTS=0
TARGETS=()
for a in "$@"; do
  case "$a" in
    --test) RUN_TESTS=1 ;;
    -*) echo "cross-build.sh: unknown option '$a'" >&2; exit 2 ;;
    *) TARGETS+=("$a") ;;
  esac
done
SYSROOT=${SAI_SYSROOT:-$HOME/.cache/sai/sysroot-arm64}
BUILD_DIR=${SAI_CROSS_BUILD_DIR:-build-aarch64}
DEB_ARCH=arm64

# 1. Build machine tools.
need=()
for p in g++-aarch64-linux-gnu qemu-user-static dpkg-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "cross-build: installing ${need[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

# 2. The sysroot. What sai-rt and the unit tests link (tests link every project library).
SYSROOT_PACKAGES=(
  libc6-dev libstdc++-12-dev libeigen3-dev libyaml-cpp-dev liburdfdom-dev liborocos-kdl-dev
  libgtest-dev libgmock-dev libfcl-dev libccd-dev libnlopt-cxx-dev liboctomap-dev
  libzmq3-dev cppzmq-dev libprotobuf-dev libompl-dev
)
stamp="$SYSROOT/.sai-sysroot"
want="packages: ${SYSROOT_PACKAGES[*]}"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "cross-build: building the arm64 sysroot in $SYSROOT"
  work="$SYSROOT.apt"
  rm -rf "$SYSROOT" "$work"
  mkdir -p "$work"/{state/lists/partial,cache/archives/partial,etc/parts,etc/prefs} "$SYSROOT"
  : > "$work/status"
  # The build machine's Debian sources (deb.debian.org bookworm + security), for arm64.
  cat > "$work/etc/sources.list" <<SRC
deb [arch=$DEB_ARCH signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian bookworm main
deb [arch=$DEB_ARCH signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian bookworm-updates main
deb [arch=$DEB_ARCH signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian-security bookworm-security main
SRC
  APT=(apt-get -q -o "APT::Architecture=$DEB_ARCH" -o "APT::Architectures::=$DEB_ARCH"
       -o "Dir::State=$work/state" -o "Dir::State::status=$work/status"
       -o "Dir::Cache=$work/cache" -o "Dir::Etc::SourceList=$work/etc/sources.list"
       -o "Dir::Etc::SourceParts=$work/etc/parts" -o "Dir::Etc::Preferences=$work/etc/prefs/none"
       -o "Dir::Etc::PreferencesParts=$work/etc/prefs" -o "Debug::NoLocking=1"
       -o "APT::Install-Recommends=false" -o "APT::Sandbox::User=root")
  "${APT[@]}" update >/dev/null
  # Empty dpkg status: apt resolves the whole dependency closure and downloads it, installs nothing.
  "${APT[@]}" -y --download-only install "${SYSROOT_PACKAGES[@]}" >/dev/null
  n=0
  for deb in "$work"/cache/archives/*.deb; do
    dpkg -x "$deb" "$SYSROOT"
    n=$((n + 1))
  done
  # Absolute symlinks (libfoo.so -> /lib/aarch64-linux-gnu/libfoo.so.1) point into the sysroot.
  find "$SYSROOT" -type l | while read -r l; do
    t=$(readlink "$l")
    case "$t" in /*) ln -sfn "$SYSROOT$t" "$l" ;; esac
  done
  # Debian 12 is merged-/usr: /lib -> usr/lib.
  for d in lib bin sbin; do
    [ -e "$SYSROOT/$d" ] || ln -s "usr/$d" "$SYSROOT/$d"
  done
  rm -rf "$work"
  echo "$want" > "$stamp"
  echo "cross-build: sysroot ready ($n packages, $(du -sh "$SYSROOT" | cut -f1))"
fi

# 3. Configure and build.
export CMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER:-ccache}
cmake -S . -B "$BUILD_DIR" -DCMAKE_TOOLCHAIN_FILE="$PWD/toolchain/aarch64-linux-gnu.cmake" \
  -DSAI_SYSROOT="$SYSROOT" -DCMAKE_BUILD_TYPE="${SAI_BUILD_TYPE:-RelWithDebInfo}" -DSAI_WERROR=ON \
  -DSAI_BUILD_BENCH=OFF >/dev/null
if [ ${#TARGETS[@]} -eq 0 ]; then
  TARGETS=(sai-rt)
  # The unit tests of sai-rt (the rt/, hal/, shared/ tests ctest labels `unit`).
  while read -r t; do TARGETS+=("$t"); done < <(ctest --test-dir "$BUILD_DIR" -N -L unit ${SAI_CROSS_TESTS:+-R "$SAI_CROSS_TESTS"} \
    | sed -n 's/^ *Test *#[0-9]*: \(test_[a-z0-9_]*\)$/\1/p')
fi
targs=()
for t in "${TARGETS[@]}"; do targs+=(--target "$t"); done
cmake --build "$BUILD_DIR" -j "$(nproc)" "${targs[@]}"
if [ -f "$BUILD_DIR/rt/sai-rt" ]; then file "$BUILD_DIR/rt/sai-rt" | sed 's/, BuildID.*//'; fi

if [ "$RUN_TESTS" = 1 ]; then
  # ctest runs each test through CMAKE_CROSSCOMPILING_EMULATOR (qemu-aarch64-static -L sysroot).
  ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" -L unit \
    ${SAI_CROSS_TESTS:+-R "$SAI_CROSS_TESTS"} -E '^test_(rt_check|deploy)$'
fi
