#!/usr/bin/env bash
# One plot of each kind from real runs (scripts/plot/README.md), written under OUT:
#   nmpc:    sai-rt (sim Jaco2, NMPC-MP) behind sai-host recording MCAP; an operator (Python
#            client) takes the lease, sends a box between the hand and its goal (the
#            static-obstacle scene's box and goal offset, Table 4.5 task iii), then the goal;
#            sai_plot.py nmpc on the recording (Fig. 4.9);
#   skill:   sai-skills train on letters2d (../shared/data), eval --trajectories, sai_plot.py skill
#            (Fig. 5.5);
#   pour:    sai-sim pour --out for two liquids with the scripted tilt (the only pour controller
#            of sai-sim), sai_plot.py pour;
#   latency: scripts/latency.sh --duration 1 (needs SCHED_FIFO; skipped with a note otherwise).
# usage: scripts/plot/examples.sh [BUILD_DIR [OUT]]    (default build, build/plots)
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=$(cd "${1:-build}" && pwd)
OUT=${2:-$BIN/plots}
PY=${SAI_PYTHON:-/usr/bin/python3}
DATA=${SAI_DATA_DIR:-$(pwd)/../shared/data}
PLOT="$PY scripts/plot/sai_plot.py"
mkdir -p "$OUT"
T=$(mktemp -d /tmp/sai-plots-XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null; rm -rf "$T"; }
trap cleanup EXIT

echo "== nmpc: recording a reach around a box"
rec="$OUT/nmpc-reach.mcap"
rm -f "$rec"
"$BIN/rt/sai-rt" --robot config/robots/jaco2.yaml --hal sim --planner nmpc --duration 40 \
  --host-endpoint "ipc://$T/rt" >"$T/rt.log" 2>&1 &
pids+=("$!")
"$BIN/host/sai-host" --robot config/robots/jaco2.yaml --insecure --listen "ipc://$T/op" \
  --rt "ipc://$T/rt" --duration 35 >"$T/host.log" 2>&1 &
pids+=("$!")
PYTHONPATH="$BIN/proto/python:tools/python" "$PY" - "ipc://$T/op" "$rec" <<'EOF'
import sys, time
import sai_client
from sai.v1 import sai_pb2 as pb
ep, rec = sys.argv[1:3]
for _ in range(100):
    try:
        c = sai_client.SaiClient(ep, name="plots", timeout_ms=2000)
        break
    except Exception:
        time.sleep(0.2)
st = c.robot_state(5000)
arm = st.arms[0]
p, q = arm.ee_pose.position, arm.ee_pose.orientation
f = pb.Frame(); f.record_control.action = pb.RecordControl.START; f.record_control.path = rec
r = c.request(f); assert r.WhichOneof("body") == "record_status", r
assert c.lease().WhichOneof("body") == "lease_reply"
f = pb.Frame(); f.obstacles.SetInParent()
o = f.obstacles.obstacles.add(); o.id = 1; o.shape = pb.Obstacle.BOX
o.pose.position.x, o.pose.position.y, o.pose.position.z = 0.56, -0.22, 0.57
o.pose.orientation.w = 1.0
o.size.x, o.size.y, o.size.z = 0.20, 0.04, 0.20
r = c.request(f); assert r.WhichOneof("body") == "ok", r
time.sleep(0.5)
f = pb.Frame(); f.goal.arm = arm.arm
f.goal.pose.position.x, f.goal.pose.position.y, f.goal.pose.position.z = p.x, p.y - 0.45, p.z - 0.05
f.goal.pose.orientation.CopyFrom(q)
r = c.request(f); assert r.WhichOneof("body") == "ok", r
end = time.monotonic() + 12
while time.monotonic() < end:  # keep the lease (gateway.yaml lease_timeout_s 1 s)
    time.sleep(0.25)
    c.lease(pb.LeaseRequest.RENEW)
f = pb.Frame(); f.record_control.action = pb.RecordControl.STOP
print(c.request(f).record_status)
EOF
"$BIN/tools/sai-record" info "$rec" | tee "$OUT/nmpc-reach.info.txt"
$PLOT nmpc "$rec" --out "$OUT/nmpc.png"

echo "== skill: letters2d C, S, A: train on all but the last 2 demos, eval the last, with trajectories"
mkdir -p "$T/letters"
for l in C S A; do ln -s "$DATA/letters2d/csv/$l.csv" "$T/letters/$l.csv"; done
"$BIN/host/skill/sai-skills" train --demos "$T/letters" --out "$T/models" --select first:-2 \
  >"$T/train.log"
"$BIN/host/skill/sai-skills" eval --models "$T/models" --demos "$T/letters" --select last:1 \
  --random 0 --trajectories "$OUT/skill-trajectories.json" >"$OUT/skill-eval.txt"
$PLOT skill "$OUT/skill-trajectories.json" --skill C --out "$OUT/skill.png"

echo "== pour: sai-sim pour, scripted tilt, water and honey"
for l in water honey; do
  "$BIN/sim/app/sai-sim" pour --liquid "$l" --out "$OUT/pour-$l.csv" | tee "$OUT/pour-$l.txt"
done
$PLOT pour "$OUT/pour-water.csv:scripted tilt, water" "$OUT/pour-honey.csv:scripted tilt, honey" \
  --out "$OUT/pour.png"

echo "== latency: scripts/latency.sh --duration 1"
if scripts/latency.sh --duration 1 --out "$OUT/latency" >"$OUT/latency.log" 2>&1; then
  $PLOT latency "$OUT/latency" >/dev/null
  ls "$OUT"/latency/latency-*.png
else
  echo "latency.sh did not run here (see $OUT/latency.log)"
fi
ls -l "$OUT"/*.png
