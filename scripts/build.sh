#!/usr/bin/env bash
# Configure and build into build/ (used by test.sh, demo.sh, latency.sh). Extra arguments go to
# the CMake configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${SAI_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=${SAI_BUILD_TYPE:-RelWithDebInfo} -DSAI_WERROR=ON "$@" >/dev/null
cmake --build "$BUILD_DIR" -j "$(nproc)"
