#!/usr/bin/env bash
# scripts/check-layers.sh on small made-up trees: a clean tree passes; each kind of forbidden
# include (a back-arrow, sai-rt including sim/, a HAL backend header in rt/, tests including
# bench/, host including hal/, a ../ include) fails, naming the file, the line and the rule.
set -uo pipefail
script="$(cd "$(dirname "$0")/../.." && pwd)/scripts/check-layers.sh"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0

tree() {  # a fresh clean tree in $tmp/t
  rm -rf "$tmp/t"
  mkdir -p "$tmp/t"/{shared/math,hal/mock,rt/servo,host,sim/arm,tools,tests/unit,bench}
  echo '#include <vector>' >"$tmp/t/shared/math/q.hpp"
  echo '#include "shared/math/q.hpp"' >"$tmp/t/hal/arm.hpp"
  printf '#include "hal/arm.hpp"\n#include "shared/math/q.hpp"\n' >"$tmp/t/rt/servo/loop.cpp"
  echo '#include "hal/arm.hpp"' >"$tmp/t/sim/arm/sim_arm.hpp"
  echo '#include "hal/arm.hpp"' >"$tmp/t/tools/sai_canopen.cpp"  # the reviewed exception
  printf '#include "rt/servo/loop.cpp"\n#include "support/x.hpp"\n' >"$tmp/t/tests/unit/t.cpp"
  echo '#include "tests/unit/t.cpp"' >"$tmp/t/bench/b.cpp"
}

expect() {  # expect RC PATTERN DESCRIPTION
  local out rc
  out="$(bash "$script" "$tmp/t" 2>&1)"
  rc=$?
  if [ "$rc" -ne "$1" ] || ! grep -qF -- "$2" <<<"$out"; then
    echo "FAIL: $3: rc $rc (want $1), output:"
    echo "$out"
    failures=$((failures + 1))
  else
    echo "ok: $3"
  fi
}

tree
expect 0 "check-layers: ok" "clean tree"

tree
printf '#include <cmath>\n#include "rt/servo/loop.cpp"\n' >"$tmp/t/shared/math/bad.hpp"
expect 1 'shared/math/bad.hpp:2 includes "rt/servo/loop.cpp": shared/ may include only shared' "shared -> rt back-arrow"

tree
echo '#include "sim/arm/sim_arm.hpp"' >"$tmp/t/rt/main.cpp"
expect 1 'rt/main.cpp:1 includes "sim/arm/sim_arm.hpp"' "sai-rt including sim/"

tree
echo '#include "hal/mock/mock_arm.hpp"' >"$tmp/t/rt/servo/x.cpp"
expect 1 'rt/ takes HAL backends from the registry' "rt including a HAL backend header"

tree
echo '#include "bench/cpd_problems.hpp"' >"$tmp/t/tests/unit/t2.cpp"
expect 1 'tests/unit/t2.cpp:1 includes "bench/cpd_problems.hpp"' "tests including bench/"

tree
echo '  #  include "hal/arm.hpp"' >"$tmp/t/host/gw.cpp"
expect 1 'host/gw.cpp:1 includes "hal/arm.hpp": host/ may include only host,proto,shared' "host including hal/ (indented include)"

tree
echo '#include "hal/arm.hpp"' >"$tmp/t/tools/saictl.cpp"
expect 1 'tools/saictl.cpp:1 includes "hal/arm.hpp"' "tools/ including hal/ outside the exception"

tree
echo '#include "../../rt/servo/loop.cpp"' >"$tmp/t/shared/math/rel.hpp"
expect 1 'shared/math/rel.hpp:1 includes "../../rt/servo/loop.cpp": no ../ includes' "a ../ include past the include views"

if [ "$failures" -gt 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all checks passed"
