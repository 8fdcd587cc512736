#!/usr/bin/env bash
# CI stage (scripts/test.sh --cross): cross-build sai-rt and its unit tests for arm64 and run them
# under qemu-aarch64 (scripts/cross-build.sh aarch64 --test: target sai_rt_unit_tests, ctest label
# `rt-unit`, tests/CMakeLists.txt). Prints the stage's time; docs/deployment.md has the measured
# cost (sysroot download, build CPU time, qemu test time).
#   scripts/ci-cross.sh
# Env: SAI_CROSS_TESTS narrows the tests run (a ctest -R regex within `rt-unit`).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
bash scripts/cross-build.sh aarch64 --test
echo "ci-cross: arm64 cross build + qemu unit tests in $((SECONDS - start)) s"
