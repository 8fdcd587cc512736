#!/usr/bin/env bash
# The 3-D feeding-like task of dissertation §5.4.4 on the simulated Movo (issue 5 §3,
# docs/skills.md "3D feeding task"): a scripted operator (sai-skills feeding-operator: minimum-jerk
# reaches bowl -> lift via-point -> one of three cups, with per-reach jitter and smooth noise)
# teleoperates the right arm through saictl (sai-rt sim HAL + sai-host with CURVE keys) while
# sai-host records the telemetry in MCAP (`saictl record start/stop`); `sai-skills import-record`
# turns each recording into a demonstration (end-effector positions, cm, dt 0.01 s), one CSV per
# cup; then `sai-skills train`
# and `sai-skills eval` (train on all but the last demonstration of each cup, evaluate on the last;
# LOO=1 adds leave-one-out over all folds).
#
# Options (environment): OUT=DIR (default /tmp/sai-feeding), PER_DESTINATION=5, SEED=1,
# DESTINATIONS=cup_a,cup_b (default all), PLANNER=rmrc|nmpc (default rmrc: NMPC-MP with Table 4.2
# weights lags a 2 s reach by more than a second), SETTLE=1.5, TRAIN=0 (record only), LOO=1,
# RECORD=0 (re-train and re-evaluate the demonstrations already in OUT/demos),
# SHORT="--dropout 0.3 --max-dropout 0.5" (eval dropouts; see below), TRANSLATE=15 (cm, the
# eval's +-translation: Table 5.1's 3-D rows use 15 cm),
# CONFIG=config/skills/feeding3d.yaml, GATEWAY_CONFIG=FILE (sai-host --config), SAI_BUILD_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${SAI_BUILD_DIR:-build}
if [[ -z "${SAI_BUILD_DIR:-}" ]]; then
  bash scripts/build.sh sai-rt sai-host saictl sai-skills >/dev/null
fi
for b in rt/sai-rt host/sai-host tools/saictl host/skill/sai-skills; do
  [[ -x "$BUILD_DIR/$b" ]] || { echo "feeding-demos: $BUILD_DIR/$b missing; build it" >&2; exit 2; }
done
OUT=${OUT:-/tmp/sai-feeding}
PER_DESTINATION=${PER_DESTINATION:-5}
SEED=${SEED:-1}
PLANNER=${PLANNER:-rmrc}
SETTLE=${SETTLE:-1.5}
CONFIG=${CONFIG:-config/skills/feeding3d.yaml}
ROBOT=config/robots/movo.yaml
ARM=right
SKILLS="$BUILD_DIR/host/skill/sai-skills"
source scripts/lib/processes.sh sai-feeding-run

if [[ "${RECORD:-1}" != 0 ]]; then
  rm -rf "$OUT/operator" "$OUT/rec" "$OUT/demos" "$OUT/models"
  mkdir -p "$OUT/rec" "$OUT/demos"
  echo "== scripted operator: $PER_DESTINATION reaches per destination, seed $SEED"
  OP_ARGS=(--out "$OUT/operator" --per-destination "$PER_DESTINATION" --seed "$SEED")
  [[ -n "${DESTINATIONS:-}" ]] && OP_ARGS+=(--destinations "$DESTINATIONS")
  "$SKILLS" feeding-operator "${OP_ARGS[@]}"

  SAICTL="$BUILD_DIR/tools/saictl --connect ipc://$RUN/op --server-key $RUN/keys/server.pub --key $RUN/keys/clients/operators/feeding.key"
  "$BUILD_DIR/tools/saictl" keygen "$RUN/keys/server" >/dev/null
  "$BUILD_DIR/tools/saictl" keygen "$RUN/keys/clients/operators/feeding" >/dev/null
  "$BUILD_DIR/rt/sai-rt" --robot "$ROBOT" --hal sim --duration 0 --planner "$PLANNER" \
    --host-endpoint "ipc://$RUN/rt" >"$RUN/rt.log" 2>&1 &
  PIDS+=($!)
  HOST_ARGS=(serve --robot "$ROBOT" --keys "$RUN/keys" --listen "ipc://$RUN/op" --rt "ipc://$RUN/rt")
  [[ -n "${GATEWAY_CONFIG:-}" ]] && HOST_ARGS+=(--config "$GATEWAY_CONFIG")
  "$BUILD_DIR/host/sai-host" "${HOST_ARGS[@]}" >"$RUN/host.log" 2>&1 &
  PIDS+=($!)
  up=0
  for _ in $(seq 50); do
    if $SAICTL status >/dev/null 2>&1; then up=1; break; fi
    sleep 0.2
  done
  if [[ $up != 1 ]]; then
    echo "feeding-demos: sai-host did not answer; logs:" >&2
    cat "$RUN/rt.log" "$RUN/host.log" >&2
    exit 1
  fi
  echo "== sai-rt ($ROBOT, sim HAL, planner $PLANNER) + sai-host (CURVE) up"

  for csv in "$OUT"/operator/*.csv; do
    name=$(basename "$csv" .csv)
    start=$(sed -n 2p "$csv" | cut -d, -f2-4)
    ok=0
    for attempt in 1 2 3; do
      # Bring the arm to this reach's start (the bowl), then record while saictl streams the reach
      # (saictl holds the first sample for 2 s, plays, then holds the last for SETTLE s).
      $SAICTL goal "$start" --arm "$ARM" --wait 3 >/dev/null || true
      rm -f "$OUT/rec/$name.mcap"
      $SAICTL record start "$OUT/rec/$name.mcap" >"$RUN/record.log" 2>&1 || {
        cat "$RUN/record.log" >&2; exit 1; }
      printf "%-10s " "$name"
      $SAICTL stream "$csv" --arm "$ARM" --settle "$SETTLE" --json || true
      $SAICTL record stop >>"$RUN/record.log" 2>&1 || true
      # A reach the arm did not complete (a hold: a VM stall expired the lease or the host link)
      # is recorded again.
      if msg=$("$SKILLS" import-record --arm "$ARM" --out "$RUN/check.csv" "$OUT/rec/$name.mcap" 2>&1); then
        ok=1
        break
      fi
      echo "  attempt $attempt rejected: $msg"
    done
    if [[ $ok != 1 ]]; then
      echo "feeding-demos: $name failed 3 times; logs in $RUN" >&2
      trap - EXIT
      exit 1
    fi
  done
  stop_all

  echo "== import: one demonstration per recording (end effector, cm, dt 0.01 s)"
  for dest in $(ls "$OUT"/operator/*.csv | sed 's#.*/##; s#_[0-9]*\.csv$##' | sort -u); do
    "$SKILLS" import-record --arm "$ARM" --out "$OUT/demos/$dest.csv" $(ls "$OUT"/rec/"${dest}"_*.mcap | sort -V)
  done
else
  ls "$OUT"/demos/*.csv >/dev/null 2>&1 ||
    { echo "feeding-demos: RECORD=0 needs the recordings of an earlier run in $OUT/demos" >&2; exit 2; }
  rm -rf "$OUT/models"
  echo "== RECORD=0: re-using the demonstrations in $OUT/demos"
fi
[[ "${TRAIN:-1}" == 0 ]] && exit 0

N=$PER_DESTINATION
# The reaches are ~45 Delta_d points (~1.5 s of 33 ms ticks in the eval): the default 1 s dropout
# at 40 % (and random ones up to 5 s) outlast most of them, so the hand-back is never reached
# and mode none never jumps. SHORT gives dropouts that end before the reach does.
SHORT="${SHORT:---dropout 0.3 --max-dropout 0.5} --translate ${TRANSLATE:-15}"
echo "== train on first:-1 (all but the last demonstration of each cup), K from $CONFIG"
"$SKILLS" train --demos "$OUT/demos" --out "$OUT/models" --select first:-1 --config "$CONFIG"
echo "== eval on last:1 (the held-out demonstration of each cup), dropouts $SHORT"
"$SKILLS" eval --models "$OUT/models" --demos "$OUT/demos" --select last:1 --config "$CONFIG" $SHORT
echo "== the same with the 2-D protocol's dropouts (1 s at 40 %, random 0.1-5 s)"
"$SKILLS" eval --models "$OUT/models" --demos "$OUT/demos" --select last:1 --config "$CONFIG" \
  --translate "${TRANSLATE:-15}"
echo "== eval with the skills' own reproductions as the operator (identical skill), dropouts $SHORT"
"$SKILLS" eval --models "$OUT/models" --operator reproduction --config "$CONFIG" $SHORT

if [[ "${LOO:-0}" == 1 ]]; then
  echo "== leave-one-out over $N folds"
  for ((f = 0; f < N; ++f)); do
    rm -rf "$OUT/loo/$f"
    mkdir -p "$OUT/loo/$f/train" "$OUT/loo/$f/test"
    for c in "$OUT"/demos/*.csv; do
      b=$(basename "$c")
      awk -F, -v f="$f" 'NR == 1 || $1 != f' "$c" >"$OUT/loo/$f/train/$b"
      awk -F, -v f="$f" 'NR == 1 || $1 == f' "$c" >"$OUT/loo/$f/test/$b"
    done
    "$SKILLS" train --demos "$OUT/loo/$f/train" --out "$OUT/loo/$f/models" --config "$CONFIG" >/dev/null
    "$SKILLS" eval --models "$OUT/loo/$f/models" --demos "$OUT/loo/$f/test" --config "$CONFIG" \
      $SHORT --json >"$OUT/loo/$f/eval-short.json"
    "$SKILLS" eval --models "$OUT/loo/$f/models" --demos "$OUT/loo/$f/test" --config "$CONFIG" \
      --translate "${TRANSLATE:-15}" --json >"$OUT/loo/$f/eval.json"
  done
  if command -v python3 >/dev/null; then
    for which in eval-short eval; do
      python3 - "$OUT" "$N" "$which" <<'EOF'
import json, sys, collections
out, n, which = sys.argv[1], int(sys.argv[2]), sys.argv[3]
acc, cnt, rows = 0.0, 0, collections.defaultdict(list)
for f in range(n):
    j = json.load(open(f"{out}/loo/{f}/{which}.json"))
    acc += j["recognition"]["accuracy"] * j["recognition"]["n"]
    cnt += j["recognition"]["n"]
    for r in j["rows"]:
        rows[(r["transform"], r["mode"])].append(r)
print(f"leave-one-out ({which}): recognition accuracy at 40 % {100 * acc / cnt:.1f} % of {cnt}")
print(f"{'transform':15s} {'mode':10s} {'n':>4s} {'max_disp':>9s} {'rmse':>9s}")
for (t, m), rs in rows.items():
    w = sum(r["n"] for r in rs)
    d = sum(r["max_displacement_cm"] * r["n"] for r in rs) / w
    e = sum(r["rmse_cm"] * r["n"] for r in rs) / w
    print(f"{t:15s} {m:10s} {w:4d} {d:9.3f} {e:9.3f}")
EOF
    done
  fi
fi
