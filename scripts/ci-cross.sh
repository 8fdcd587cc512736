#!/usr/bin/env bash
# CI stage (scripts/test.sh --cross): cross-build sai-rt and its unit tests for arm64 and run them
# under qemu-aarch64 (scripts/cross-build.sh aarch64 --test: target sai_rt_unit_tests, ctest label
# `rt-unit`, tests/CMakeLists.txt). Prints the stage's time; docs/deployment.md has the measured
# cost (sysroot download, build CPU time, qemu test time).
#   scripts/ci-cross.sh
# The test tree is RelWithDebInfo with "-O1 -g0" (SAI_CROSS_OPT_FLAGS): it exists to run the unit
# tests on the other architecture, and -O1 is what the sanitizer stages test at too; -g0 drops
# the debug info nobody reads in CI (a crash is debugged in a tree built for it). The build types'
# own flags are checked by `SAI_BUILD_TYPE=Debug|Release|RelWithDebInfo scripts/cross-build.sh`.
# qemu-user runs the tests' compute 40-65x slower than the same code natively (test_nmpc_loop,
# test_liquid_twin), so every wait bound in the tests is scaled by SAI_TEST_TIME_SCALE
# (tests/support/wait.hpp), default here 20 (SAI_QEMU_TIME_SCALE overrides it).
# Env: SAI_CROSS_TESTS narrows the tests run (a ctest -R regex within `rt-unit`).
#   --build      only the sysroot and the build (scripts/test.sh builds it while other tests run)
#   --test-only  only the qemu test run of a tree built before
set -euo pipefail
cd "$(dirname "$0")/.."
mode=--test
case "${1:-}" in
  "") ;;
  --build) mode="" ;;
  --test-only) mode=--test-only ;;
  *) echo "ci-cross: unknown option '$1' (--build, --test-only)" >&2; exit 2 ;;
esac
start=$SECONDS
SAI_TEST_TIME_SCALE=${SAI_QEMU_TIME_SCALE:-20} SAI_TEST_REDUCED=${SAI_TEST_REDUCED:-1} SAI_CROSS_OPT_FLAGS=${SAI_CROSS_OPT_FLAGS:-"-O1 -g0"} \
  bash scripts/cross-build.sh aarch64 $mode
echo "ci-cross: arm64 cross ${mode:---build} in $((SECONDS - start)) s"
