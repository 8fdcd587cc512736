#!/usr/bin/env bash
# The pour demo (issue 16 §4): the whole stack on the twin - sai-rt (simulated Jaco2 holding a
# cup of liquid, --hal sim --liquid), sai-host and saictl - pours TARGETS g (default 100) with the
# PD baseline and with the PourNet policy (the shipped config/policies/pournet.policy, or
# POLICY=FILE), and prints the results side by side (measured, error, spilled on the twin, time).
# The F/T sensor is calibrated first (sai-rt --calibrate-ft on the twin). Every pour gets a fresh
# sai-rt and sai-host (a full cup). Options (environment):
#   LIQUIDS="water" TARGETS="100" CONTROLLERS="pd policy" REPEATS=1 POLICY=FILE FILL=250
#   MODEL=rom|pbf (default rom: the reduced-order liquid keeps real time on any machine; pbf:
#   RRS-PL particles, slower than real time on a small machine) PLANNER=rmrc|nmpc (default rmrc:
#   NMPC-MP tracks the tilt far too slowly for a pour, docs/pouring.md "Results")
#   OUT=FILE.jsonl: also write every result as one JSON line (with liquid, target, repeat)
#   NO_BUILD=1: use the binaries in the build folder as they are (no scripts/build.sh first)
#   TRACE=DIR: also write each pour's state stream (saictl pour --trace) as
#   DIR/<liquid>-<target>-<controller>-<repeat>.csv
set -euo pipefail
cd "$(dirname "$0")/.."
[[ -n "${NO_BUILD:-}" ]] || bash scripts/build.sh sai-rt sai-host saictl >/dev/null
BUILD_DIR=${SAI_BUILD_DIR:-build}
ROBOT=config/robots/jaco2.yaml
LIQUIDS=${LIQUIDS:-${LIQUID:-water}}
TARGETS=${TARGETS:-${TARGET:-100}}
MODEL=${MODEL:-rom}
FILL=${FILL:-250}
PLANNER=${PLANNER:-rmrc}
POLICY=${POLICY:-}
REPEATS=${REPEATS:-1}
CONTROLLERS=${CONTROLLERS:-"pd policy"}
if [[ -z "$POLICY" && ! -f config/policies/pournet.policy ]]; then
  CONTROLLERS=${CONTROLLERS//policy/}
  echo "== no policy file given or shipped: PD only"
fi
source scripts/lib/processes.sh sai-pour-demo
SAICTL="$BUILD_DIR/tools/saictl --insecure --connect ipc://$RUN/op"
RESULTS="$RUN/results.jsonl"
: >"$RESULTS"

echo "== calibrating the wrist F/T sensor on the twin (sai-rt --calibrate-ft)"
"$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --calibrate-ft "$RUN/ft.yaml" \
  >"$RUN/calibrate.log" 2>&1 || { cat "$RUN/calibrate.log"; exit 1; }

for liquid in $LIQUIDS; do
  for target in $TARGETS; do
    for ctl in $CONTROLLERS; do
      for rep in $(seq "$REPEATS"); do
        "$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --liquid "$liquid" \
          --liquid-model "$MODEL" --fill-g "$FILL" --ft-calibration "$RUN/ft.yaml" \
          --planner "$PLANNER" --duration 0 --host-timeout 2000 --seed "$rep" \
          --host-endpoint "ipc://$RUN/rt" >"$RUN/rt.log" 2>&1 &
        PIDS+=($!)
        "$BUILD_DIR/host/sai-host" serve --robot "$ROBOT" --insecure --listen "ipc://$RUN/op" \
          --rt "ipc://$RUN/rt" >"$RUN/host.log" 2>&1 &
        PIDS+=($!)
        # Up when sai-host answers and relays sai-rt's arm state (a loaded machine takes seconds).
        for _ in $(seq 100); do
          if $SAICTL status --json 2>/dev/null | python3 -c '
import json, sys
sys.exit(0 if json.load(sys.stdin)["state"]["arms"] else 1)' 2>/dev/null; then break; fi
          sleep 0.2
        done
        sleep 2  # the held mass settles (the weight filter, the cup at rest)
        echo "== $liquid $target g, $ctl, repeat $rep ($MODEL twin, planner $PLANNER)"
        args=(pour --liquid "$liquid" --target "$target" --controller "$ctl" --json)
        [[ "$ctl" == policy && -n "$POLICY" ]] && args+=(--policy "$POLICY")
        if [[ -n "${TRACE:-}" ]]; then
          mkdir -p "$TRACE"
          args+=(--trace "$TRACE/$liquid-$target-$ctl-$rep.csv")
        fi
        out=$($SAICTL "${args[@]}" 2>&1 | tail -n 1) || true
        echo "$out"
        if [[ "$out" == \{* ]]; then
          echo "$out" | python3 -c '
import json, sys
r = json.loads(sys.stdin.read()); r.update(liquid=sys.argv[1], target=float(sys.argv[2]),
    repeat=int(sys.argv[3]), model=sys.argv[4])
print(json.dumps(r))' "$liquid" "$target" "$rep" "$MODEL" >>"$RESULTS"
        fi
        stop_all
      done
    done
  done
done
[[ -n "${OUT:-}" ]] && cp "$RESULTS" "$OUT"

echo
echo "== pours on the $MODEL twin (loaded machine: times are wall-clock)"
echo "   error = the twin's grams in the bowl - target (wrist = the wrist estimate - target);"
echo "   median and worst (largest |.|) over the pours that ended done"
python3 - "$RESULTS" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
cells = {}
for r in rows:
    cells.setdefault((r["liquid"], r["target"], r["controller"]), []).append(r)
def med(v): return statistics.median(v) if v else float("nan")
def worst(v): return max(v, key=abs) if v else float("nan")
print("%-6s %6s %-7s %2s %4s | %16s | %14s | %12s | %12s | %5s" % ("liquid", "target", "ctl", "n",
      "done", "error med/worst", "wrist med/wst", "spill med/max", "pour s med/max", "rtf"))
for (liquid, target, ctl), rs in sorted(cells.items()):
    done = [r for r in rs if r["final_phase"] == "done"]
    err = [r["poured_truth_g"] - r["target_g"] for r in done if r["poured_truth_g"] is not None]
    wrist = [r["error_g"] for r in done]
    sp = [r["spilled_g"] for r in done if r["spilled_g"] is not None]
    pt = [r["pour_s"] for r in done]
    rtf = [r["liquid_realtime_factor"] for r in rs if r.get("liquid_realtime_factor") is not None]
    print("%-6s %4.0f g %-7s %2d %4d | %+7.1f %+7.1f g | %+6.1f %+6.1f | %5.1f %5.1f g | %5.1f %5.1f | %5.2f" % (
        liquid, target, ctl, len(rs), len(done), med(err), worst(err), med(wrist), worst(wrist),
        med(sp), max(sp) if sp else float("nan"), med(pt), max(pt) if pt else float("nan"),
        med(rtf)))
PY
