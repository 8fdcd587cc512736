#!/usr/bin/env bash
# Recordings of a real sai-host (sim sai-rt) checked by the official MCAP reader (issue 19 §1):
#  1. saictl record start|stop         -> a complete zstd file
#  2. sai-host SIGKILLed mid-recording -> a file cut short: readable up to its last complete chunk,
#                                         then `sai-record recover` -> a complete file, same messages;
#                                         the file also cut inside a record (head -c)
#  3. sai-host --record DIR --record-max-s 1 --record-compression lz4 -> rotated lz4 files
# Each file: `sai-record info --json`, then js/check_mcap.cjs (@mcap/core indexed + streaming
# readers, protobuf decoding with the file's schemas).
# usage: official_reader.sh BIN_DIR ROBOT_YAML JS_DIR     exit 0 pass, 1 fail, 77 skipped
set -uo pipefail
BIN=$1 ROBOT=$2 JS=$3
if ! command -v node >/dev/null 2>&1; then
  echo "SKIP: node is not installed (Debian: apt-get install nodejs npm; scripts/setup.sh does)"; exit 77
fi
if [ ! -d "$JS/node_modules/@mcap/core" ]; then
  echo "SKIP: the pinned npm packages are missing in $JS/node_modules (the record_npm_ci fixture runs npm ci there; it needs the npm registry once)"; exit 77
fi
T=$(mktemp -d /tmp/sai-mcap-XXXXXX); chmod 700 "$T"
PORT=$(( 21000 + ($$ % 4000) * 2 ))
EP=tcp://127.0.0.1:$PORT
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$T"; }
trap cleanup EXIT
die() { echo "FAIL: $*"; for f in "$T"/*.log; do echo "--- $f"; tail -20 "$f"; done; exit 1; }
ctl() { "$BIN/tools/saictl" --insecure --connect "$EP" "$@"; }
start_host() {
  "$BIN/host/sai-host" --robot "$ROBOT" --insecure --listen "$EP" --rt "ipc://$T/rt" "$@" >>"$T/host.log" 2>&1 &
  HOST=$!; pids+=("$HOST")
  for _ in $(seq 100); do ctl status >/dev/null 2>&1 && return 0; sleep 0.1; done
  die "sai-host did not answer on $EP"
}
check() {  # FILE [--truncated]
  local f=$1; shift
  "$BIN/tools/sai-record" info --json "$f" >"$f.json"; local rc=$?
  if [ "${1:-}" = "--truncated" ]; then [ $rc -eq 3 ] || die "sai-record info $f: exit $rc, want 3 (incomplete)"
  else [ $rc -eq 0 ] || die "sai-record info $f: exit $rc"; fi
  node "$JS/check_mcap.cjs" "$f" "$f.json" --robot jaco2 "$@" || die "official reader on $f"
}

"$BIN/rt/sai-rt" --robot "$ROBOT" --hal sim --duration 120 --host-endpoint "ipc://$T/rt" >"$T/rt.log" 2>&1 &
pids+=("$!")
start_host
JOG="0,0,0,0,0,0,0.05"

echo "== 1. saictl record start|stop"
ctl record start "$T/complete.mcap" || die "record start"
ctl jog "$JOG" --duration 1 >/dev/null || die "jog"
ctl record stop || die "record stop"
check "$T/complete.mcap"
"$BIN/tools/sai-record" info "$T/complete.mcap"

echo "== 2. sai-host SIGKILLed while recording"
ctl record start "$T/killed.mcap" || die "record start"
ctl jog "$JOG" --duration 3 >/dev/null &
for _ in $(seq 100); do
  n=$("$BIN/tools/sai-record" info --json "$T/killed.mcap" 2>/dev/null | sed -n 's/^  "chunks": \([0-9]*\).*/\1/p')
  [ "${n:-0}" -ge 3 ] && break; sleep 0.1
done
[ "${n:-0}" -ge 3 ] || die "the recording never had 3 chunks on disk"
kill -9 "$HOST"; wait "$HOST" 2>/dev/null
check "$T/killed.mcap" --truncated
"$BIN/tools/sai-record" info "$T/killed.mcap"
"$BIN/tools/sai-record" recover "$T/killed.mcap" -o "$T/recovered.mcap" || die "recover"
check "$T/recovered.mcap"
k=$(sed -n 's/^  "message_count": \([0-9]*\).*/\1/p' "$T/killed.mcap.json")
r=$(sed -n 's/^  "message_count": \([0-9]*\).*/\1/p' "$T/recovered.mcap.json")
[ "$k" = "$r" ] && [ "$k" -gt 0 ] || die "recovered $r messages, the killed file had $k readable"
echo "recovered all $k readable messages"
# The same file cut inside a record (a crash between two write calls): the official streaming
# reader must decode exactly what sai-record counts as readable.
size=$(stat -c %s "$T/killed.mcap"); cut_done=0
for pct in 35 45 55 65 75; do
  head -c $(( size * pct / 100 )) "$T/killed.mcap" >"$T/cut.mcap"
  "$BIN/tools/sai-record" info --json "$T/cut.mcap" >"$T/cut.mcap.json"
  rb=$(sed -n 's/^  "readable_bytes": \([0-9]*\).*/\1/p' "$T/cut.mcap.json")
  n=$(sed -n 's/^  "message_count": \([0-9]*\).*/\1/p' "$T/cut.mcap.json")
  if [ "${rb:-0}" -lt $(( size * pct / 100 )) ] && [ "${n:-0}" -gt 0 ]; then cut_done=1; break; fi
done
[ $cut_done = 1 ] || die "no cut of killed.mcap fell inside a record after a complete chunk"
check "$T/cut.mcap" --truncated
echo "cut at $pct% inside a record: $n messages readable, the official reader agrees"

echo "== 3. --record DIR with rotation, lz4"
mkdir -p "$T/rot"
start_host --record "$T/rot" --record-max-s 1 --record-compression lz4 --duration 4
ctl jog "$JOG" --duration 2.5 >/dev/null || die "jog"
wait "$HOST" || die "sai-host --record exited non-zero"
files=("$T"/rot/*.mcap)
[ ${#files[@]} -ge 2 ] || die "rotation: ${#files[@]} file(s) in 4 s with --record-max-s 1"
for f in "${files[@]}"; do
  check "$f"
  grep -q '"compression": "lz4"' "$f.json" || die "$f is not lz4"
done
echo "rotation: ${#files[@]} lz4 files"
echo "official reader: all recordings pass"
