#!/usr/bin/env bash
# The web operator console in headless Chromium (issue 19 §3): sai-rt (sim twin) + sai-host
# --keys --web-port 0 serving the build tree's copy of web/, then console_check.mjs (puppeteer-
# core) drives an observer page and an operator page (token from `saictl web-token`) and checks
# sai-rt's state through `saictl status --json` (an observer key over ZMQ) beside the pages.
# usage: web_console.sh BIN_DIR ROBOT_YAML WEB_DIR SHOTS_DIR   exit 0 pass, 1 fail, 77 skipped
set -uo pipefail
BIN=$1 ROBOT=$2 WEB=$3 SHOTS=$4
if [ "${SAI_SKIP_WEB:-0}" = 1 ]; then echo "SKIP: SAI_SKIP_WEB=1"; exit 77; fi
CHROMIUM=${SAI_CHROMIUM:-$(command -v chromium || command -v chromium-browser || true)}
if [ -z "$CHROMIUM" ]; then
  echo "FAIL: chromium is not installed: run scripts/setup.sh (Debian: apt-get install chromium), or set SAI_CHROMIUM; SAI_SKIP_WEB=1 skips this test"; exit 1
fi
if ! command -v node >/dev/null 2>&1; then
  echo "FAIL: node is not installed: run scripts/setup.sh (Debian: apt-get install nodejs npm)"; exit 1
fi
for m in puppeteer-core three uplot; do
  if [ ! -d "$WEB/node_modules/$m" ]; then
    echo "FAIL: $WEB/node_modules/$m is missing: the web_npm_ci fixture installs it (ctest -R web_npm_ci, or cd $WEB && npm ci)"; exit 1
  fi
done
T=$(mktemp -d /tmp/sai-web-XXXXXX); chmod 700 "$T"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$T"; }
trap cleanup EXIT
die() { echo "FAIL: $*"; for f in "$T"/*.log; do echo "--- $f"; tail -30 "$f"; done; exit 1; }
K=$T/keys
"$BIN/tools/saictl" keygen "$K/server" >/dev/null || die "saictl keygen server"
"$BIN/tools/saictl" keygen "$K/clients/observers/watcher" >/dev/null || die "saictl keygen watcher"
# The gateway's settings, with a lease that survives the page being starved of CPU for a few
# seconds (this VM: ~8 engineers' builds on 2 cores); every other setting as shipped.
sed 's/^lease_timeout_s:.*/lease_timeout_s: 5.0/' "$(dirname "$ROBOT")/../host/gateway.yaml" >"$T/gateway.yaml"
grep -q '^lease_timeout_s: 5.0' "$T/gateway.yaml" || die "config/host/gateway.yaml has no lease_timeout_s line"
"$BIN/rt/sai-rt" --robot "$ROBOT" --hal sim --duration 300 --host-endpoint "ipc://$T/rt" >"$T/rt.log" 2>&1 &
pids+=("$!")
"$BIN/host/sai-host" --robot "$ROBOT" --keys "$K" --config "$T/gateway.yaml" --listen "ipc://$T/op" --rt "ipc://$T/rt" \
  --duration 290 --web-port 0 --web-root "$WEB" >"$T/host.log" 2>&1 &
pids+=("$!")
url=""
for _ in $(seq 200); do
  url=$(sed -n 's/.*web console \(http:\/\/[0-9.]*:[0-9]*\/\).*/\1/p' "$T/host.log")
  [ -n "$url" ] && break; sleep 0.1
done
[ -n "$url" ] || die "sai-host did not report its web console address"
token=$("$BIN/tools/saictl" web-token --keys "$K" --ttl 600) || die "saictl web-token"
mkdir -p "$SHOTS" && rm -f "$SHOTS"/*.png  # this run's screenshots only
status_cmd=$(printf '["%s","--server-key","%s","--key","%s","--connect","%s","status","--json"]' \
  "$BIN/tools/saictl" "$K/server.pub" "$K/clients/observers/watcher.key" "ipc://$T/op")
echo "console $url (chromium $CHROMIUM), screenshots in $SHOTS"
NODE_PATH="$WEB/node_modules" node "$(dirname "$0")/console_check.mjs" --url "$url" --token "$token" \
  --chromium "$CHROMIUM" --shots "$SHOTS" --status "$status_cmd" --modules "$WEB/node_modules" \
  || die "browser checks"
echo "web console: all checks pass"
