#!/usr/bin/env bash
# Runs one libFuzzer harness (tests/fuzz/fuzz_NAME.cpp) for SECONDS, in build-fuzz/ (clang++-16).
#   scripts/fuzz.sh NAME [SECONDS]     default 60 s; `scripts/fuzz.sh list` lists the harnesses
# Starts from the committed seeds (tests/fuzz/corpus/NAME/) plus what earlier long runs found
# (build-fuzz/tests/fuzz/long/NAME/, never the source tree). A crash is written to
# build-fuzz/tests/fuzz/long/NAME-artifacts/: fix its cause, then commit the input under
# tests/fuzz/corpus/NAME/ as a regression input (ctest -L fuzz replays every corpus file).
# Extra arguments after SECONDS go to libFuzzer (e.g. -jobs=2, -max_len=4096).
set -euo pipefail
cd "$(dirname "$0")/.."
names=$(ls tests/fuzz/fuzz_*.cpp | sed 's|.*/fuzz_||; s|\.cpp$||')
if [ $# -lt 1 ] || [ "$1" = "list" ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
  echo "usage: scripts/fuzz.sh NAME [SECONDS] [LIBFUZZER ARGS...]; NAME is one of:"
  echo "$names" | sed 's/^/  /'
  [ $# -ge 1 ] && [ "$1" = "list" ] && exit 0
  exit 2
fi
name=$1
secs=${2:-60}
shift $(($# >= 2 ? 2 : 1))
if ! echo "$names" | grep -qx "$name"; then
  echo "fuzz.sh: no harness '$name' (tests/fuzz/fuzz_$name.cpp); one of: $(echo $names)" >&2
  exit 2
fi
case "$secs" in '' | *[!0-9]*) echo "fuzz.sh: SECONDS must be a whole number, got '$secs'" >&2; exit 2 ;; esac
bash scripts/setup.sh
cxx=$(command -v clang++-16) || { echo "fuzz.sh: clang++-16 not found (scripts/setup.sh installs clang-16)" >&2; exit 1; }
if [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ] && command -v ccache >/dev/null 2>&1; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache
fi
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSAI_WERROR=ON -DCMAKE_CXX_COMPILER="$cxx" \
  -DSAI_FUZZ=ON -DSAI_BUILD_TESTS=OFF -DSAI_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j "$(nproc)" --target "fuzz_$name"
work=build-fuzz/tests/fuzz/long/$name
mkdir -p "$work" "$work-artifacts"
exec "build-fuzz/tests/fuzz/fuzz_$name" -max_total_time="$secs" -timeout=25 -rss_limit_mb=2048 \
  -max_len=16384 -print_final_stats=1 -artifact_prefix="$work-artifacts/" "$@" \
  "$work" "tests/fuzz/corpus/$name"
