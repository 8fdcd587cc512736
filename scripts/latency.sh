#!/usr/bin/env bash
# Latency and jitter suite (issue 18 §4, docs/deployment.md "Latency"): in one run on this machine,
# idle and then under each stress-ng load, for --duration seconds each:
#   1. sai-rt --hal sim at 1 kHz (SCHED_FIFO 90) reaching a Cartesian goal through NMPC-MP: servo
#      wake-up latency, servo execution time, planner step time (sai-rt --histograms);
#   2. sai-rt behind sai-host, `saictl bench` streaming jog samples at 1 kHz: end-to-end latency
#      operator sample -> servo command applied (sai-rt's comms thread, 1 us bins; saictl's own
#      figure beside it);
#   3. cyclictest -m -p 90 -i 1000 (the kernel's scheduling latency for any SCHED_FIFO 90 thread
#      woken every 1 ms, the same conditions as the servo thread).
# Then scripts/plot/latency.py writes OUT/latency.json and OUT/latency-*.png and prints the table
# with each p99 over cyclictest's p99 in the same condition, and loaded over idle.
#
#   scripts/latency.sh [--duration S] [--load LIST] [--out DIR] [--robot FILE] [--goal X,Y,Z]
#                      [--cpu N] [--no-build]
#
#   --duration S  seconds of each measurement (default 20; 3 measurements per condition)
#   --load LIST   loaded conditions after the idle one, comma-separated: cpu (stress-ng --cpu N),
#                 io (--io + --hdd on OUT's file system), net (--sock: loopback TCP); none = idle
#                 only (default cpu)
#   --out DIR     raw files, latency.json, PNGs (default build/latency-<UTC time>)
#   --robot FILE  robot model file or name (default config/robots/jaco2.yaml)
#   --goal X,Y,Z  the goal of measurement 1 (default 0.3,0.3,0.6, inside jaco2's workspace)
#   --cpu N       pin sai-rt's servo thread and cyclictest to CPU N (default: not pinned)
#   --no-build    use the binaries in $SAI_BUILD_DIR (default build) as they are
# Needs root or CAP_SYS_NICE + CAP_IPC_LOCK (SCHED_FIFO, mlockall), cyclictest (rt-tests) and
# stress-ng. Exit status: 0 with the figures written, 1 when a phase failed, 2 on bad usage.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() { sed -n '14,25p' "$0" | sed 's/^# \{0,1\}//'; }
die_usage() { echo "latency.sh: $1" >&2; usage >&2; exit 2; }

SECS=20 LOADS=cpu OUT="" ROBOT=config/robots/jaco2.yaml GOAL=0.3,0.3,0.6 CPU="" BUILD=1
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) [ $# -ge 2 ] || die_usage "--duration needs seconds"; SECS=$2; shift 2 ;;
    --load) [ $# -ge 2 ] || die_usage "--load needs cpu, io, net (comma-separated) or none"
            LOADS=$2; shift 2 ;;
    --out) [ $# -ge 2 ] || die_usage "--out needs a folder"; OUT=$2; shift 2 ;;
    --robot) [ $# -ge 2 ] || die_usage "--robot needs a file"; ROBOT=$2; shift 2 ;;
    --goal) [ $# -ge 2 ] || die_usage "--goal needs X,Y,Z"; GOAL=$2; shift 2 ;;
    --cpu) [ $# -ge 2 ] || die_usage "--cpu needs a CPU number"; CPU=$2; shift 2 ;;
    --no-build) BUILD=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown argument '$1'" ;;
  esac
done
[[ "$SECS" =~ ^[0-9]+$ ]] && [ "$SECS" -ge 1 ] && [ "$SECS" -le 3600 ] ||
  die_usage "--duration: '$SECS' is not a whole number of seconds in 1..3600"
[ -z "$CPU" ] || [[ "$CPU" =~ ^[0-9]+$ ]] || die_usage "--cpu: '$CPU' is not a CPU number"
# A path must exist; a bare name (jaco2) is resolved by sai-rt and sai-host (config search path).
if [[ "$ROBOT" == */* || "$ROBOT" == *.yaml ]] && [ ! -f "$ROBOT" ]; then
  die_usage "--robot: $ROBOT does not exist"
fi
CONDS=(idle)
if [ "$LOADS" != none ]; then
  IFS=',' read -r -a parts <<<"$LOADS"
  for l in "${parts[@]}"; do
    case "$l" in
      cpu|io|net) [[ " ${CONDS[*]} " == *" $l "* ]] || CONDS+=("$l") ;;
      *) die_usage "--load: unknown load '$l' (cpu, io, net or none)" ;;
    esac
  done
fi
for tool in cyclictest stress-ng; do
  command -v "$tool" >/dev/null ||
    { echo "latency.sh: $tool not found; run scripts/setup.sh (packages rt-tests, stress-ng)" >&2; exit 1; }
done
PY=${SAI_PYTHON:-/usr/bin/python3}  # Debian's python3, which has python3-matplotlib

BUILD_DIR=${SAI_BUILD_DIR:-build}
[ "$BUILD" = 1 ] && bash scripts/build.sh sai-rt sai-host saictl >/dev/null
for b in rt/sai-rt host/sai-host tools/saictl; do
  [ -x "$BUILD_DIR/$b" ] || { echo "latency.sh: $BUILD_DIR/$b is not built" >&2; exit 1; }
done
OUT=${OUT:-$BUILD_DIR/latency-$(date -u +%Y%m%dT%H%M%SZ)}
mkdir -p "$OUT"
source scripts/lib/processes.sh sai-latency

AFF=() CPU_ARGS=()
[ -n "$CPU" ] && AFF=(-a "$CPU") && CPU_ARGS=(--cpu "$CPU")
NCPU=$(nproc)
SAICTL=("$BUILD_DIR/tools/saictl" --connect "ipc://$RUN/op" --insecure)

start_load() {  # condition -> stress-ng in the background (PIDS), its command in LOAD_CMD
  case "$1" in
    idle) LOAD_CMD=""; return 0 ;;
    cpu) LOAD_CMD="stress-ng --cpu $NCPU --cpu-method all" ;;
    io) LOAD_CMD="stress-ng --io $NCPU --hdd 1 --hdd-bytes 64M --temp-path $OUT/$1" ;;
    net) LOAD_CMD="stress-ng --sock $NCPU --sock-domain ipv4" ;;
  esac
  # shellcheck disable=SC2086
  $LOAD_CMD --timeout $((SECS * 3 + 60))s >"$OUT/$1/stress-ng.log" 2>&1 &
  PIDS+=($!)
  sleep 1  # the load has started on every CPU
}

wait_host() {  # until sai-host answers and relays sai-rt's state (under load: up to 60 s)
  for _ in $(seq 200); do
    if "${SAICTL[@]}" status 2>/dev/null | grep -q "rt link: ok"; then return 0; fi
    sleep 0.3
  done
  echo "latency.sh: sai-host on ipc://$RUN/op did not report a live sai-rt link within 60 s" \
       "(logs in $OUT/$1)" >&2
  return 1
}

for c in "${CONDS[@]}"; do
  d="$OUT/$c"
  mkdir -p "$d"
  loadavg=$(cut -d' ' -f1-3 /proc/loadavg)
  start_load "$c"
  echo "== $c${LOAD_CMD:+ ($LOAD_CMD)}: sai-rt servo + NMPC-MP planner, ${SECS} s"
  "$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --rate 1000 --priority 90 "${CPU_ARGS[@]}" \
    --duration "$SECS" --goal "$GOAL" --json --histograms "$d/servo.json" >"$d/servo-report.json" \
    2>"$d/servo.log" || { echo "latency.sh: sai-rt failed ($d/servo.log)" >&2; exit 1; }

  echo "== $c: end to end through sai-host (saictl bench, jog samples at 1 kHz), ${SECS} s"
  "$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --rate 1000 --priority 90 "${CPU_ARGS[@]}" \
    --duration 0 --host-endpoint "ipc://$RUN/rt" --json --histograms "$d/e2e.json" \
    >"$d/e2e-report.json" 2>"$d/e2e-rt.log" &
  rt_pid=$!
  "$BUILD_DIR/host/sai-host" serve --robot "$ROBOT" --insecure --listen "ipc://$RUN/op" \
    --rt "ipc://$RUN/rt" >"$d/host.log" 2>&1 &
  host_pid=$!
  PIDS+=("$rt_pid" "$host_pid")
  wait_host "$c"
  "${SAICTL[@]}" bench --rate 1000 --duration "$SECS" --json >"$d/bench.json" 2>"$d/bench.log" ||
    { echo "latency.sh: saictl bench failed ($d/bench.log)" >&2; exit 1; }
  kill -TERM "$host_pid" "$rt_pid"
  wait "$host_pid" || true
  wait "$rt_pid" || { echo "latency.sh: sai-rt behind sai-host failed ($d/e2e-rt.log)" >&2; exit 1; }

  echo "== $c: cyclictest -m -p 90 -i 1000 -l $((SECS * 1000)) -q -h 20000 ${AFF[*]}"
  cyclictest -m -p 90 -i 1000 -l $((SECS * 1000)) -q -h 20000 "${AFF[@]}" >"$d/cyclictest.txt" \
    2>"$d/cyclictest.log" || { echo "latency.sh: cyclictest failed ($d/cyclictest.log)" >&2; exit 1; }
  stop_all  # the load, if any
  "$PY" - "$d/condition.json" "$c" "$LOAD_CMD" "$SECS" "$loadavg" <<'PY'
import json, os, platform, sys
path, cond, load, secs, loadavg = sys.argv[1:]
doc = {"condition": cond, "load": load or None, "duration_s": int(secs),
       "loadavg_before": loadavg,
       "machine": {"host": platform.node(), "kernel": platform.release(),
                   "kernel_version": platform.version(), "cpus": os.cpu_count(),
                   "preempt_rt": os.path.exists("/sys/kernel/realtime")}}
tmp = path + ".tmp"
with open(tmp, "w") as f:
    json.dump(doc, f)
os.replace(tmp, path)
PY
done

"$PY" scripts/plot/latency.py "$OUT"
