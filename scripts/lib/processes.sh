# Sourced by scripts that run sai-rt / sai-host in the background: a run folder $RUN (removed on
# exit), the background PIDs in PIDS (append with PIDS+=($!)), and stop_all, which sends SIGTERM
# to each and waits (also on exit; Ctrl-C exits 130 through it).
# Usage: source scripts/lib/processes.sh PREFIX   (RUN=/tmp/PREFIX.XXXXXX)
RUN=$(mktemp -d "/tmp/${1:-sai}.XXXXXX")
PIDS=()
stop_all() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  PIDS=()
}
trap 'stop_all; rm -rf "$RUN"' EXIT
trap 'exit 130' INT TERM
