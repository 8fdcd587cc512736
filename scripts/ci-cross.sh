#!/usr/bin/env bash
# CI stage: cross-build sai-rt and its unit tests for arm64 and run them under qemu-aarch64
# (scripts/cross-build.sh; docs/deployment.md). Called by scripts/test.sh when SAI_CI_CROSS=1
# (CI sets it in .ci/run once the budget allows; see docs/deployment.md for the measured time).
#   scripts/ci-cross.sh
# Env: SAI_CROSS_TESTS overrides the ctest -R regex of the sai-rt unit tests run.
set -euo pipefail
cd "$(dirname "$0")/.."
# sai-rt's own unit tests: RT primitives, clocks, servo loop and thread, F/T, kinematics and
# robot models, planners, the sim HAL, the wire codec.
export SAI_CROSS_TESTS=${SAI_CROSS_TESTS:-'^test_(spsc_queue|triple_buffer|latency_histogram|clock|rt_setup|servo_loop|servo_thread|command_script|ft|butterworth|quaternion|kinematics|robot_model|planner|nmpc|scene|sim_arm|proto_codec|search_path)$'}
start=$(date +%s)
bash scripts/cross-build.sh aarch64 --test
echo "ci-cross: arm64 cross build + qemu unit tests in $(( $(date +%s) - start )) s"
