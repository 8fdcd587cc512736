#!/usr/bin/env bash
# Configure and build into build/ (used by test.sh, demo.sh, latency.sh).
#   scripts/build.sh [TARGET...]    default: everything
# Env: SAI_BUILD_DIR (default build), SAI_BUILD_TYPE (default Release, the project default).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${SAI_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="${SAI_BUILD_TYPE:-Release}" -DSAI_WERROR=ON >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$BUILD_DIR" -j "$(nproc)" "${targets[@]}"
