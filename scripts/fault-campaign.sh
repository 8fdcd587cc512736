#!/usr/bin/env bash
# The fault campaign's measured reaction times (docs/safety.md "Fault campaign").
#   scripts/fault-campaign.sh [REPEATS]    (default 5)
# Runs the fault-label test binaries REPEATS times each (gtest --gtest_repeat) and collects their
# FAULT_TIMING lines -- per case: reaction (injection -> the first state-stream sample showing
# the safety reaction) and stop (-> the first sample at rest: command 0, |dq| < 0.01 rad/s),
# both from sai-rt's servo stamps -- into a table of median and worst over the repeats, and
# whether anything moved after a reset. The tests assert behaviour; these figures are only
# measured (this VM stalls tens of ms at random, so read the worst column with that in mind).
set -euo pipefail
cd "$(dirname "$0")/.."
REPEATS=${1:-5}
BUILD_DIR=${SAI_BUILD_DIR:-build}
bash scripts/build.sh test_fault_hal test_fault_link test_netem >/dev/null
OUT=${OUT_DIR:-$(mktemp -d)}
mkdir -p "$OUT"
: > "$OUT/timing.txt"
for t in test_fault_hal test_fault_link test_netem; do
  echo "== $t x $REPEATS" >&2
  "$BUILD_DIR/tests/$t" --gtest_repeat="$REPEATS" --gtest_filter='*Fault*:*Link*' \
    > "$OUT/$t.log" 2>&1 || echo "   (failures: see $OUT/$t.log)" >&2
  grep -h '^FAULT_TIMING' "$OUT/$t.log" >> "$OUT/timing.txt" || true
done
python3 - "$OUT/timing.txt" <<'PY'
import re, statistics, sys
rows = {}
for line in open(sys.argv[1]):
    d = dict(re.findall(r"(\w+)=([^\s]+)", line))
    r = rows.setdefault(d["case"], {"reaction": [], "stop": [], "moved": 0})
    r["reaction"].append(float(d["reaction_ms"]))
    r["stop"].append(float(d["stop_ms"]))
    r["moved"] += int(d["moved_after_reset"])
print("| case | n | reaction median / worst (ms) | at rest median / worst (ms) | moved after reset |")
print("|---|---|---|---|---|")
for k, r in rows.items():
    print(f"| {k} | {len(r['reaction'])} | {statistics.median(r['reaction']):.1f} / {max(r['reaction']):.1f} "
          f"| {statistics.median(r['stop']):.1f} / {max(r['stop']):.1f} | {r['moved']} of {len(r['reaction'])} |")
PY
echo "logs: $OUT" >&2
