#!/usr/bin/env bash
# The main job (issue 4 §5): sai-rt on the simulated robot, sai-host (CURVE authentication with
# throw-away keys), and saictl streaming a handwritten letter from ../shared/data/letters2d onto a
# vertical plane in front of the end effector; prints the tracking error and the end-to-end
# latency (operator sample -> servo command applied), then stops everything cleanly.
# The planner is NMPC-MP when this sai-rt has it (--planner nmpc), else resolved-rate (rmrc).
# Options: ROBOT=config/robots/movo.yaml LETTER=S DEMO=2 PLANE=yz SCALE=0.01 scripts/demo.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh sai-rt sai-host saictl >/dev/null
BUILD_DIR=${SAI_BUILD_DIR:-build}
ROBOT=${ROBOT:-config/robots/jaco2.yaml}
source scripts/lib/processes.sh sai-demo

PLANNER=rmrc
if "$BUILD_DIR/rt/sai-rt" --help | grep -q nmpc; then PLANNER=nmpc; fi
SAICTL="$BUILD_DIR/tools/saictl --connect ipc://$RUN/op --server-key $RUN/keys/server.pub --key $RUN/keys/clients/operators/demo.key"

"$BUILD_DIR/tools/saictl" keygen "$RUN/keys/server" >/dev/null
"$BUILD_DIR/tools/saictl" keygen "$RUN/keys/clients/operators/demo" >/dev/null
"$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --duration 0 --planner "$PLANNER" \
  --host-endpoint "ipc://$RUN/rt" >"$RUN/rt.log" 2>&1 &
PIDS+=($!)
"$BUILD_DIR/host/sai-host" serve --robot "$ROBOT" --keys "$RUN/keys" --listen "ipc://$RUN/op" \
  --rt "ipc://$RUN/rt" >"$RUN/host.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do
  if $SAICTL status >/dev/null 2>&1; then break; fi
  sleep 0.2
done
echo "== sai-rt ($ROBOT, sim HAL, planner $PLANNER) + sai-host (CURVE) up"
$SAICTL status
echo "== saictl stream letter ${LETTER:-A} (demo ${DEMO:-0}) on plane ${PLANE:-yz}"
$SAICTL stream "${LETTER:-A}" --demo "${DEMO:-0}" --plane "${PLANE:-yz}" --scale "${SCALE:-0.01}" --settle 1.5
echo "== end-to-end latency: jog samples at 1 kHz for 3 s"
$SAICTL bench --rate 1000 --duration 3
echo "== stopping"
stop_all
echo "== sai-rt report"
tail -n 12 "$RUN/rt.log"
