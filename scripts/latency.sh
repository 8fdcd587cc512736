#!/usr/bin/env bash
# Servo wake-up latency of sai-rt beside cyclictest, in the same session on the same machine.
#   scripts/latency.sh [SECONDS]    (default 60; needs root or CAP_SYS_NICE for SCHED_FIFO)
# Runs sai-rt --hal sim at 1 kHz with SCHED_FIFO 90, then
#   cyclictest -m -p 90 -i 1000 -l <SECONDS*1000> -q -h 20000
# and prints p50/p99/p99.9/max of both and the ratio of the p99s (goal <= 1.2).
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
ROBOT=${ROBOT:-config/robots/jaco2.yaml}
CPU_ARGS=()
[ -n "${CPU:-}" ] && CPU_ARGS=(--cpu "$CPU")
bash scripts/build.sh sai-rt >/dev/null
BUILD_DIR=${SAI_BUILD_DIR:-build}
OUT=${OUT_DIR:-$(mktemp -d)}
mkdir -p "$OUT"

echo "== sai-rt --hal sim, 1 kHz, ${SECS} s, SCHED_FIFO 90"
"$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --rate 1000 --duration "$SECS" \
  --priority 90 "${CPU_ARGS[@]}" --json > "$OUT/sai-rt.json"
python3 - "$OUT/sai-rt.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
w, e = r["wakeup_latency"], r["exec_time"]
print(f"sai-rt wake-up  p50 {w['p50_us']:.1f}  p99 {w['p99_us']:.1f}  p99.9 {w['p999_us']:.1f}  max {w['max_us']:.1f} us  (n={w['count']}, fifo={r['fifo']}, mlock={r['memory_locked']}, overruns={r['overruns']})")
print(f"sai-rt exec     p50 {e['p50_us']:.1f}  p99 {e['p99_us']:.1f}  p99.9 {e['p999_us']:.1f}  max {e['max_us']:.1f} us")
PY

echo "== cyclictest -m -p 90 -i 1000 -l $((SECS * 1000)) -q -h 20000"
AFF=()
[ -n "${CPU:-}" ] && AFF=(-a "$CPU")
cyclictest -m -p 90 -i 1000 -l $((SECS * 1000)) -q -h 20000 "${AFF[@]}" > "$OUT/cyclictest.txt"
python3 - "$OUT/cyclictest.txt" "$OUT/sai-rt.json" <<'PY'
import json, sys
hist = {}
maxv = None
for line in open(sys.argv[1]):
    if line.startswith("#"):
        if "Max Latencies" in line:
            maxv = int(line.split(":")[1].split()[0])
        continue
    parts = line.split()
    if len(parts) >= 2 and parts[0].isdigit():
        c = int(parts[1])
        if c: hist[int(parts[0])] = c
n = sum(hist.values())
def pct(p):
    rank = max(1, -(-p * n // 100))
    acc = 0
    for us in sorted(hist):
        acc += hist[us]
        if acc >= rank: return us
    return maxv
c50, c99, c999 = pct(50), pct(99), pct(99.9)
print(f"cyclictest      p50 {c50}  p99 {c99}  p99.9 {c999}  max {maxv} us  (n={n})")
r = json.load(open(sys.argv[2]))
ours = r["wakeup_latency"]["p99_us"]
print(f"ratio p99 sai-rt / cyclictest = {ours:.1f} / {c99} = {ours / max(c99, 1):.2f}  (goal <= 1.2)")
PY
echo "(raw output in $OUT)"
