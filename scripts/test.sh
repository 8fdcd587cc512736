#!/usr/bin/env bash
# The README's test command (also .ci/run): setup -> configure -> build -> ctest.
# Extra arguments go to ctest, e.g. `scripts/test.sh -L unit` or `-R servo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
BUILD_DIR=${SAI_BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" "$@"
# arm64 cross build + sai-rt unit tests under qemu (issue 18), opt-in: SAI_CI_CROSS=1.
if [ "${SAI_CI_CROSS:-0}" = 1 ]; then bash scripts/ci-cross.sh; fi
