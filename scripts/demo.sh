#!/usr/bin/env bash
# The main job: sai-rt on the simulated Jaco2 plays a scripted joint-velocity sequence for a few
# seconds, then prints the servo timing report and the final joint state.
# Options: ROBOT=config/robots/movo.yaml DURATION=10 scripts/demo.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh sai-rt >/dev/null
BUILD_DIR=${SAI_BUILD_DIR:-build}
exec "$BUILD_DIR/rt/sai-rt" --robot "${ROBOT:-config/robots/jaco2.yaml}" --hal sim \
  --duration "${DURATION:-5}" --script demo "$@"
