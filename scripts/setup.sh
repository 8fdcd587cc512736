#!/usr/bin/env bash
# Installs the Debian 12 packages sai needs to build and test. Idempotent: installs only what is
# missing and runs `apt-get update` only then.
#   scripts/setup.sh [--cross] [--chroot]
#     --cross   also the arm64 cross build's tools (scripts/cross-build.sh, test.sh --cross)
#     --chroot  also the chroot install test's tools (scripts/chroot-install-test.sh)
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev libyaml-cpp-dev liburdfdom-dev liborocos-kdl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libfcl-dev libccd-dev libnlopt-cxx-dev libompl-dev liboctomap-dev
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler python3 python3-zmq python3-protobuf
  rt-tests
  ccache
  # scripts/lint.sh (ctest check_format): Debian 12's clang-format 14 is the tree's formatter.
  clang-format
  # The fuzz harnesses (tests/fuzz, scripts/test.sh --fuzz, scripts/fuzz.sh): clang 16 with
  # libFuzzer and its sanitizer runtimes, OpenMP for clang (sai_liquid).
  clang-16 libclang-rt-16-dev libomp-16-dev
  # Command lines and JSON output of every binary (CLI11, nlohmann-json).
  libcli11-dev nlohmann-json3-dev
  # PourNet training (sim/train: LibTorch on OpenBLAS, scale-out with OpenMPI); never linked by
  # sai-rt or sai-host.
  libtorch-dev libopenblas0-pthread libopenmpi-dev openmpi-bin
  # Recording (MCAP chunks: zstd, lz4), the Foxglove WebSocket server (Boost.Beast), PNG output,
  # plots, and load for the latency suite.
  libzstd-dev liblz4-dev libboost-dev libpng-dev python3-matplotlib stress-ng
  # The recording checks with the official MCAP reader (tests/record: npm ci of pinned packages);
  # npm itself is added below only when missing (NodeSource's nodejs bundles it).
  nodejs
  # The web operator console (web/, host/web, tests/web): operator tokens (libsodium HMAC) and the
  # browser test's headless Chromium (driven by puppeteer-core from web/package-lock.json).
  libsodium-dev chromium
)

# Optional groups, installed only by the stages that need them.
for a in "$@"; do
  case "$a" in
    # The arm64 cross build: Debian's cross gcc 12, qemu-user for the unit tests, dpkg-dev
    # (dpkg-deb) for the sysroot.
    --cross) PACKAGES+=(g++-aarch64-linux-gnu qemu-user-static dpkg-dev) ;;
    # The .deb install test in a fresh Debian 12 chroot (mmdebstrap), packages built by cpack
    # (dpkg-dev, fakeroot), unit files checked with systemd-analyze (systemd).
    --chroot) PACKAGES+=(mmdebstrap dpkg-dev fakeroot systemd) ;;
    *) echo "setup: unknown option '$a' (--cross, --chroot)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ! command -v npm >/dev/null 2>&1; then missing+=(npm); fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "setup: missing packages (${missing[*]}) and not root; install them as root" >&2
    exit 1
  fi
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
