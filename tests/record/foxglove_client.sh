#!/usr/bin/env bash
# sai-host's Foxglove WebSocket server (issue 19 §2) against the reference client: sai-rt (sim)
# + sai-host --foxglove-port 0 (a free port, read from its start-up line), then
# js/foxglove_check.cjs (@foxglove/ws-protocol FoxgloveClient: channels, schemas, decoded
# messages, /tf chain = the state's end-effector pose, capsules in /sai/scene, NMPC-MP's planned
# horizon on /sai/plan_horizon and as the "<arm>/plan" line strip: sai-rt gets a --goal).
# usage: foxglove_client.sh BIN_DIR ROBOT_YAML JS_DIR     exit 0 pass, 1 fail, 77 skipped
set -uo pipefail
BIN=$1 ROBOT=$2 JS=$3
if ! command -v node >/dev/null 2>&1; then
  echo "SKIP: node is not installed (Debian: apt-get install nodejs npm; scripts/setup.sh does)"; exit 77
fi
if [ ! -d "$JS/node_modules/@foxglove/ws-protocol" ]; then
  echo "SKIP: the pinned npm packages are missing in $JS/node_modules (the record_npm_ci fixture runs npm ci there; it needs the npm registry once)"; exit 77
fi
T=$(mktemp -d /tmp/sai-foxglove-XXXXXX); chmod 700 "$T"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$T"; }
trap cleanup EXIT
die() { echo "FAIL: $*"; for f in "$T"/*.log; do echo "--- $f"; tail -20 "$f"; done; exit 1; }
"$BIN/rt/sai-rt" --robot "$ROBOT" --hal sim --duration 60 --host-endpoint "ipc://$T/rt" \
  --planner nmpc --goal "${GOAL:-0.3,0.3,0.6}" >"$T/rt.log" 2>&1 &
pids+=("$!")
"$BIN/host/sai-host" --robot "$ROBOT" --insecure --listen "ipc://$T/op" --rt "ipc://$T/rt" \
  --duration 50 --foxglove-port 0 >"$T/host.log" 2>&1 &
pids+=("$!")
url=""
for _ in $(seq 100); do
  url=$(sed -n 's/.*Foxglove WebSocket \(ws:\/\/[0-9.]*:[0-9]*\).*/\1/p' "$T/host.log")
  [ -n "$url" ] && break; sleep 0.1
done
[ -n "$url" ] || die "sai-host did not report its Foxglove WebSocket address"
robot=$(sed -n 's/^name: *\([A-Za-z0-9_-]*\).*/\1/p' "$ROBOT" | head -1)
capsules=$(grep -c "radius:" "$ROBOT")
echo "client -> $url (robot $robot, $capsules capsules)"
node "$JS/foxglove_check.cjs" "$url" "$robot" arm "$capsules" 7 30 || die "Foxglove client check"
echo "Foxglove client: all checks pass"
