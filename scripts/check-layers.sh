#!/usr/bin/env bash
# The folder dependency rules of DESIGN.md §2 (docs/architecture.md), checked on the includes:
# every `#include "DIR/..."` of a project folder DIR in a source under FOLDER must name a folder
# FOLDER may depend on. Prints each violation as FILE:LINE and the rule; exits 1 when there is one.
#
#   scripts/check-layers.sh [ROOT]     (ROOT: the tree to check, default this checkout)
#
#   folder   may include (besides itself)      further rules
#   shared   -
#   hal      shared
#   proto    shared                              (generated sai/v1/*.pb.h are not a folder)
#   sim      shared, hal                         exceptions: sim/train, sim/pour/pour_env -> host/pour
#   rt       shared, hal, proto                  no HAL backend headers (hal/mock/, hal/socketcan/):
#                                                backends come from the registry (hal/registry.hpp)
#   host     shared, proto
#   tools    shared, proto                       exception: tools/sai_canopen.cpp -> hal (below)
#   tests    every folder but bench              (shared fixtures live in tests/support/)
#   bench    every folder
#   any      no `#include "../..."`: a path relative to the including file would reach past the
#            include views of cmake/include_view.cmake, which the build enforces these rules with
set -uo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
cd "$root" || { echo "check-layers: cannot enter '$root'" >&2; exit 2; }

folders="shared hal proto sim rt host tools tests bench"
allowed() {  # allowed FOLDER -> the folders it may include, itself included
  case "$1" in
    shared) echo "shared" ;;
    hal) echo "hal shared" ;;
    proto) echo "proto shared" ;;
    sim) echo "sim hal shared" ;;
    rt) echo "rt hal proto shared" ;;
    host) echo "host proto shared" ;;
    tools) echo "tools proto shared" ;;
    tests) echo "tests shared hal proto sim rt host tools" ;;
    bench) echo "bench shared hal proto sim rt host tools tests" ;;
  esac
}
# FILE TARGET-FOLDER: a reviewed exception, with its reason.
exceptions=(
  "tools/sai_canopen.cpp hal"  # the CANopen bring-up tool drives the HAL's bus code (transport, SDO, emulator) directly
  # The PourNet trainer (sai-train, a tool, never linked by sai-rt or sai-host) writes the policy
  # file sai-host runs and evaluates the same controllers: one definition, in host/pour/.
  "sim/train/ppo.hpp host"
  "sim/train/evaluate.hpp host"
  # The policy's history features (host/pour/mlp_policy.hpp: PolicyFeatures), computed alike
  # in training and in sai-host.
  "sim/train/train_config.cpp host"
  "sim/train/pour_vector_env.hpp host"
  # Algorithm 4's action handler: one definition for the learning environment and sai-host's
  # pour task, in host/pour/action_handler.hpp.
  "sim/pour/pour_env.cpp host"
)
is_exception() {
  local e
  for e in "${exceptions[@]}"; do [ "$e" = "$1 $2" ] && return 0; done
  return 1
}

violations=0
for folder in $folders; do
  [ -d "$folder" ] || continue
  ok=" $(allowed "$folder") "
  while IFS= read -r -d '' file; do
    while IFS=: read -r line target; do
      if [[ "$target" == ../* || "$target" == */../* ]]; then
        echo "check-layers: $file:$line includes \"$target\": no ../ includes; include by the repository path (\"folder/...\"), which the include views check (docs/architecture.md)"
        violations=$((violations + 1))
        continue
      fi
      top="${target%%/*}"
      case " $folders " in *" $top "*) ;; *) continue ;; esac  # not a project folder
      if [[ "$ok" != *" $top "* ]] && ! is_exception "$file" "$top"; then
        echo "check-layers: $file:$line includes \"$target\": $folder/ may include only $(allowed "$folder" | tr ' ' ',') (DESIGN.md §2)"
        violations=$((violations + 1))
      fi
      if [ "$folder" = rt ] && [[ "$target" == hal/mock/* || "$target" == hal/socketcan/* ]]; then
        echo "check-layers: $file:$line includes \"$target\": rt/ takes HAL backends from the registry (hal/registry.hpp), never a backend's headers (DESIGN.md §3)"
        violations=$((violations + 1))
      fi
    done < <(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"[^"]+"' "$file" |
             sed -E 's/^([0-9]+):[^"]*"([^"]+)".*/\1:\2/')
  done < <(find "$folder" -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.cc' \) -print0)
done
if [ "$violations" -gt 0 ]; then
  echo "check-layers: $violations violation(s) of the folder rules" >&2
  exit 1
fi
echo "check-layers: ok"
