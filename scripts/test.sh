#!/usr/bin/env bash
# The README's test command (also .ci/run): setup -> configure -> build -> ctest; on request the
# sanitizer and fuzz stages, each in its own build tree that builds only what its tests need.
#
#   scripts/test.sh [STAGES] [CTEST ARGS...]
#     (no stage flag)   the default suite: build/ with GCC, every ctest (or the ctest arguments
#                       given, e.g. `-L unit` or `-R servo`)
#     --ci              the default suite, then --asan --tsan --fuzz --release (.ci/run runs the
#                       default suite, --fuzz, --asan and --tsan; --cross and --release are not in
#                       CI's budget yet: README "CI")
#     --asan            build-asan/: the `unit` tests under ASan + UBSan (target sai_unit_tests;
#                       the python `deploy` tests, which run no sai code, are left out)
#     --tsan            build-tsan/: the `tsan` tests under TSan (RT primitives, servo, planner
#                       thread, comms thread, bridge; target sai_tsan_tests)
#     --fuzz            build-fuzz/ (clang++-16): each libFuzzer harness for SAI_FUZZ_RUNS inputs
#     --release         build-release/: CMAKE_BUILD_TYPE=Release with -Werror (every binary and
#                       test, no benches), then the `unit` tests
#     --cross           build-aarch64/: sai-rt and its unit tests (ctest label `rt-unit`) cross-built
#                       for arm64 and run under qemu-aarch64 (scripts/ci-cross.sh; the sysroot is
#                       downloaded once and cached in ~/.cache/sai). Not part of --ci.
#     --only            run only the stages named, not the default suite
# Ctest arguments apply to the default suite. Each stage's time is printed at the end, followed by
# every stage's ctest summary line; the exit status is non-zero when any stage failed.
# The asan, tsan and release stages print their build's wall and CPU time (test.sh: DIR build ...),
# asan and tsan also their tests' (test.sh: DIR tests ...). Measured in s25 on the 2-core dev VM
# under a load average of 8-15 (so walls are far above a fresh machine's; CPU is what to plan
# with): asan build 1206 CPU s (some ccache hits), 63 tests; tsan build 468 CPU s (some ccache
# hits), 8 tests in 55 s wall / 37 CPU s.
# Env: SAI_BUILD_DIR (default build), SAI_FUZZ_RUNS (default 5000 inputs per harness). The
# sanitizer stages set SAI_TEST_TIME_SCALE (tests/support/wait.hpp: every wait bound in the tests
# is multiplied by it) to 3 (ASan) and 10 (TSan), overridable with SAI_ASAN_TIME_SCALE /
# SAI_TSAN_TIME_SCALE. The asan stage also sets SAI_TEST_REDUCED=1 (tests/support/workload.hpp:
# the few cases built around a big input run a smaller one through the same code there).
set -uo pipefail
cd "$(dirname "$0")/.."

stages=()
only=0
ctest_args=()
for a in "$@"; do
  case "$a" in
    --ci) stages+=(asan tsan fuzz release) ;;
    --asan) stages+=(asan) ;;
    --tsan) stages+=(tsan) ;;
    --fuzz) stages+=(fuzz) ;;
    --release) stages+=(release) ;;
    --cross) stages+=(cross) ;;
    --only) only=1 ;;
    *) ctest_args+=("$a") ;;
  esac
done
if [ "$only" -eq 1 ] && [ ${#stages[@]} -eq 0 ]; then
  echo "test.sh: --only needs a stage (--asan, --tsan, --fuzz, --release, --cross or --ci)" >&2
  exit 2
fi

bash scripts/setup.sh || exit 1
if [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ] && command -v ccache >/dev/null 2>&1; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache
fi
JOBS=$(nproc)
LOGS=$(mktemp -d /tmp/sai-test.XXXXXX)
names=()
times=()
results=()
summaries=()
failed=0

# run_stage NAME COMMAND...: runs and times it, output through tee to $LOGS/NAME.log.
run_stage() {
  local name=$1
  shift
  echo "==== test.sh: stage $name ===="
  local t0=$SECONDS
  "$@" 2>&1 | tee "$LOGS/$name.log"
  local rc=${PIPESTATUS[0]}
  names+=("$name")
  times+=($((SECONDS - t0)))
  results+=("$([ "$rc" -eq 0 ] && echo ok || echo "FAILED (exit $rc)")")
  summaries+=("$(grep -E 'tests passed|No tests were found' "$LOGS/$name.log" | tail -1)")
  [ "$rc" -eq 0 ] || failed=1
}

# configure_tree DIR CMAKE-ARGS...: configures a stage's tree (quietly). -O1 -g1: the usual
# sanitizer trade-off (fast enough to run, line tables for the reports) and a faster build.
configure_tree() {
  local dir=$1
  shift
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
    -DSAI_WERROR=ON "$@" >/dev/null
}

# build_tree DIR TARGETS...: builds a stage's targets and prints the build's wall and CPU time
# (user + sys of every compiler and linker; what a fresh machine pays when ccache is cold).
build_tree() {
  local dir=$1
  shift
  local t=()
  if [ -x /usr/bin/time ]; then t=(/usr/bin/time -f "test.sh: $dir build %e s wall, %U+%S s cpu"); fi
  "${t[@]}" cmake --build "$dir" -j "$JOBS" --target "$@"
}

# run_ctest DIR CTEST-ARGS...: a stage's ctest run (through the command in CTEST_PREFIX, if any),
# followed by its wall and CPU time (user + sys of the tests and the processes they start).
CTEST_PREFIX=()
run_ctest() {
  local dir=$1
  shift
  local t=()
  if [ -x /usr/bin/time ]; then t=(/usr/bin/time -f "test.sh: $dir tests %e s wall, %U+%S s cpu"); fi
  "${t[@]}" "${CTEST_PREFIX[@]}" ctest --test-dir "$dir" --output-on-failure -j "$JOBS" "$@"
}

default_suite() {
  local dir=${SAI_BUILD_DIR:-build}
  bash scripts/build.sh || return 1
  ctest --test-dir "$dir" --output-on-failure -j "$JOBS" "${ctest_args[@]}"
}

asan_suite() {
  configure_tree build-asan -DSAI_SANITIZE=address,undefined -DSAI_BUILD_BENCH=OFF || return 1
  build_tree build-asan sai_unit_tests || return 1
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 SAI_TEST_TIME_SCALE=${SAI_ASAN_TIME_SCALE:-3} \
    SAI_TEST_REDUCED=${SAI_TEST_REDUCED:-1} run_ctest build-asan -L unit -LE deploy
}

tsan_suite() {
  configure_tree build-tsan -DSAI_SANITIZE=thread -DSAI_BUILD_BENCH=OFF || return 1
  build_tree build-tsan sai_tsan_tests || return 1
  # TSan needs the lower address space layout; newer kernels randomise more bits than gcc 12's
  # TSan maps (FATAL: unexpected memory mapping): run without ASLR where setarch can.
  if setarch "$(uname -m)" -R true 2>/dev/null; then CTEST_PREFIX=(setarch "$(uname -m)" -R); fi
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/tsan.supp" \
    SAI_TEST_TIME_SCALE=${SAI_TSAN_TIME_SCALE:-10} run_ctest build-tsan -L tsan
  local rc=$?
  CTEST_PREFIX=()
  return $rc
}

fuzz_suite() {
  local cxx
  cxx=$(command -v clang++-16) || {
    echo "test.sh: clang++-16 not found (Debian: clang-16 libclang-rt-16-dev; scripts/setup.sh)" >&2
    return 1
  }
  configure_tree build-fuzz -DCMAKE_CXX_COMPILER="$cxx" -DSAI_FUZZ=ON -DSAI_BUILD_TESTS=OFF \
    -DSAI_BUILD_BENCH=OFF -DSAI_FUZZ_RUNS="${SAI_FUZZ_RUNS:-5000}" || return 1
  cmake --build build-fuzz -j "$JOBS" --target sai_fuzz_targets || return 1
  ctest --test-dir build-fuzz --output-on-failure -j "$JOBS" -L fuzz
}

# Release (-O3): a user's `cmake -DCMAKE_BUILD_TYPE=Release` must build with -Werror too (gcc 12
# warns differently at -O3, e.g. its false -Wrestrict in std::string's operator+).
release_suite() {
  cmake -S . -B build-release -DCMAKE_BUILD_TYPE=Release -DSAI_WERROR=ON -DSAI_BUILD_BENCH=OFF \
    >/dev/null || return 1
  build_tree build-release all || return 1
  ctest --test-dir build-release --output-on-failure -j "$JOBS" -L unit
}

# arm64 cross build + sai-rt's unit tests under qemu (issue 18 §1): build-aarch64/, target
# sai_rt_unit_tests, ctest -L rt-unit.
cross_suite() {
  bash scripts/ci-cross.sh
}

[ "$only" -eq 1 ] || run_stage default default_suite
for s in "${stages[@]}"; do run_stage "$s" "${s}_suite"; done

echo
echo "==== test.sh: stage times ===="
total=0
for i in "${!names[@]}"; do
  printf '  %-8s %5d s  (%d min %02d s)  %s\n' "${names[$i]}" "${times[$i]}" $((times[i] / 60)) \
    $((times[i] % 60)) "${results[$i]}"
  total=$((total + times[i]))
done
printf '  %-8s %5d s  (%d min %02d s)\n' total "$total" $((total / 60)) $((total % 60))
echo "==== test.sh: ctest summaries ===="
for i in "${!names[@]}"; do
  printf '  %-8s %s\n' "${names[$i]}" "${summaries[$i]:-(no ctest summary: see above)}"
done
rm -rf "$LOGS"
exit "$failed"
