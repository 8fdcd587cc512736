#!/usr/bin/env bash
# The .deb install test in a fresh Debian 12 chroot (issue 18 §2; docs/deployment.md "Packages"),
# run by hand (not in CI: it downloads a base system and the packages' dependencies).
#   scripts/chroot-install-test.sh [--packages DIR] [--seconds N] [--refresh] [--keep]
#   1. a fresh Debian 12 (bookworm, amd64) made by mmdebstrap --variant=apt from the mirror in
#      /etc/apt/sources.list, cached as a tarball (~/.cache/sai/chroot/bookworm-amd64.tar;
#      --refresh remakes it), unpacked into a new folder for every run
#   2. the packages of scripts/package.sh (sai-common, sai-rt, sai-host, sai-tools; built first
#      unless --packages DIR names them) installed by apt inside the chroot, which resolves their
#      declared dependencies from the mirror
#   3. the installed layout and the service user checked, the units checked by
#      systemd-analyze verify inside the chroot
#   4. sai-rt and sai-host started the way the units' ExecStart= lines do (systemd does not run in
#      a chroot): the unit's EnvironmentFile= read, ${VAR} / $VAR expanded as systemd does, as the
#      unit's User= with its AmbientCapabilities=, LimitRTPRIO=, LimitMEMLOCK=, CPUAffinity=,
#      RuntimeDirectory= and StateDirectory=, in a private network namespace (sai-host's
#      tcp://0.0.0.0:7500 stays off this machine's network); CURVE keys made with saictl keygen.
#      Both run --seconds N (default 5), then get the units' KillSignal= (SIGTERM); pass when both
#      were still running, exchanged frames over the sai-rt link and exited 0.
# Prints a pass/fail line per check and exits 1 when one failed. Needs root (chroot, mounts).
# --keep leaves the chroot folder (its path is printed) for a look; it is removed otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
PACKAGES_DIR=""
SECONDS_RUN=5
REFRESH=0
KEEP=0
while [ $# -gt 0 ]; do
  case "$1" in
    --packages) PACKAGES_DIR=${2:?--packages needs a folder}; shift 2 ;;
    --seconds) SECONDS_RUN=${2:?--seconds needs a number}; shift 2 ;;
    --refresh) REFRESH=1; shift ;;
    --keep) KEEP=1; shift ;;
    -h|--help) sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "chroot-install-test.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$SECONDS_RUN" in
  '' | *[!0-9]* | 0) echo "chroot-install-test.sh: --seconds must be a whole number >= 1 (got '$SECONDS_RUN')" >&2; exit 2 ;;
esac
[ "$(id -u)" -eq 0 ] || { echo "chroot-install-test.sh: needs root (chroot, mount)" >&2; exit 1; }
t0=$SECONDS

results=()
failed=0
# check NAME STATUS DETAIL: one line of the report.
check() {
  results+=("$(printf '  %-4s  %-18s %s' "$2" "$1" "$3")")
  [ "$2" = pass ] || failed=1
  printf 'chroot-install-test: %s %s: %s\n' "$2" "$1" "$3"
}
report() {
  echo
  echo "==== chroot install test (Debian 12 $(dpkg --print-architecture), $((SECONDS - t0)) s) ===="
  printf '%s\n' "${results[@]}"
  local n_fail=0 n_pass=0
  for r in "${results[@]}"; do
    case "$r" in "  pass"*) n_pass=$((n_pass + 1)) ;; *) n_fail=$((n_fail + 1)) ;; esac
  done
  echo "$n_pass passed, $n_fail failed"
}

# 1. Tools and packages.
bash scripts/setup.sh --chroot
if [ -z "$PACKAGES_DIR" ]; then
  PACKAGES_DIR=dist
  bash scripts/package.sh --arch amd64 --out "$PACKAGES_DIR" >/dev/null
fi
shopt -s nullglob
debs=("$PACKAGES_DIR"/sai-*_amd64.deb "$PACKAGES_DIR"/sai-*_all.deb)
shopt -u nullglob
for name in sai-common sai-rt sai-host sai-tools; do
  compgen -G "$PACKAGES_DIR/${name}_*.deb" >/dev/null ||
    { echo "chroot-install-test.sh: $PACKAGES_DIR has no ${name}_*.deb (scripts/package.sh makes them)" >&2; exit 1; }
done

# 2. The base system, cached.
CACHE=${SAI_CHROOT_CACHE:-$HOME/.cache/sai/chroot}
TARBALL=$CACHE/bookworm-amd64.tar
MIRROR=$(sed -n 's/^URIs: *\(http[^ ]*debian\)$/\1/p; s/^deb \(\[[^]]*\] \)\{0,1\}\(http[^ ]*debian\) bookworm .*/\2/p' \
  /etc/apt/sources.list /etc/apt/sources.list.d/*.sources /etc/apt/sources.list.d/*.list 2>/dev/null | head -1 || true)
MIRROR=${MIRROR:-http://deb.debian.org/debian}
SECURITY=${MIRROR%/debian}/debian-security
if [ "$REFRESH" = 1 ] || [ ! -s "$TARBALL" ]; then
  mkdir -p "$CACHE"
  t_base=$SECONDS
  echo "chroot-install-test: making the Debian 12 base ($MIRROR) into $TARBALL"
  mmdebstrap --quiet --variant=apt --architectures=amd64 bookworm "$TARBALL.tmp" \
    "deb $MIRROR bookworm main" "deb $MIRROR bookworm-updates main" \
    "deb $SECURITY bookworm-security main"
  mv "$TARBALL.tmp" "$TARBALL"
  echo "chroot-install-test: base made in $((SECONDS - t_base)) s ($(du -h "$TARBALL" | cut -f1))"
fi

ROOT=$(mktemp -d /var/tmp/sai-chroot.XXXXXX)
mounts=()
cleanup() {
  local i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do umount -l "${mounts[$i]}" 2>/dev/null || true; done
  if [ "$KEEP" = 1 ]; then echo "chroot-install-test: chroot kept in $ROOT"; else rm -rf "$ROOT"; fi
}
trap cleanup EXIT
tar -xf "$TARBALL" -C "$ROOT"
for m in proc sys dev dev/pts; do
  mkdir -p "$ROOT/$m"
  mount --bind "/$m" "$ROOT/$m"
  mounts+=("$ROOT/$m")
done
for m in run tmp dev/shm; do
  mkdir -p "$ROOT/$m"
  mount -t tmpfs -o mode=1777 tmpfs "$ROOT/$m"
  mounts+=("$ROOT/$m")
done
# apt's downloads kept between runs (the chroot itself is new every time).
mkdir -p "$CACHE/archives/partial" "$ROOT/var/cache/apt/archives"
mount --bind "$CACHE/archives" "$ROOT/var/cache/apt/archives"
mounts+=("$ROOT/var/cache/apt/archives")
cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
# The chroot's apt sources: Debian 12 with its updates and security fixes, whatever the cached
# base was made with.
rm -f "$ROOT"/etc/apt/sources.list.d/*
printf 'deb %s bookworm main\ndeb %s bookworm-updates main\ndeb %s bookworm-security main\n' \
  "$MIRROR" "$MIRROR" "$SECURITY" >"$ROOT/etc/apt/sources.list"
in_root() { chroot "$ROOT" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 "$@"; }
check base pass "Debian $(cat "$ROOT/etc/debian_version") from $(basename "$TARBALL") in $ROOT"

# 3. Install with apt (the declared dependencies from the mirror).
mkdir -p "$ROOT/tmp/sai-debs"
cp "${debs[@]}" "$ROOT/tmp/sai-debs/"
names=$(cd "$ROOT/tmp/sai-debs" && ls)
t_inst=$SECONDS
if in_root apt-get -qq update >"$ROOT/tmp/apt.log" 2>&1 &&
  in_root env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
    $(for d in $names; do echo "/tmp/sai-debs/$d"; done) >>"$ROOT/tmp/apt.log" 2>&1; then
  n_deps=$(grep -c '^Setting up' "$ROOT/tmp/apt.log" || true)
  check apt-install pass "$(echo $names | tr ' ' ',') with their dependencies ($n_deps packages set up) in $((SECONDS - t_inst)) s"
else
  tail -20 "$ROOT/tmp/apt.log" >&2
  check apt-install fail "apt-get install of $(echo $names | tr ' ' ',') failed (log above)"
  report
  exit 1
fi

# The installed layout.
missing=()
for f in /usr/bin/sai-rt /usr/bin/sai-host /usr/bin/saictl /usr/bin/sai-rt-check \
  /usr/share/sai/robots/jaco2.yaml /usr/share/sai/host/gateway.yaml \
  /etc/sai/sai-rt.env /etc/sai/sai-host.env /usr/lib/systemd/system/sai-rt.service \
  /usr/lib/systemd/system/sai-host.service /usr/lib/sysusers.d/sai.conf; do
  [ -e "$ROOT$f" ] || missing+=("$f")
done
if [ ${#missing[@]} -eq 0 ]; then
  check layout pass "binaries in /usr/bin, configs in /usr/share/sai, /etc/sai/*.env, units in /usr/lib/systemd/system"
else
  check layout fail "missing: ${missing[*]}"
fi
if user=$(in_root getent passwd sai); then
  check service-user pass "$user (sai-common's postinst, systemd-sysusers)"
else
  check service-user fail "no user sai after installing sai-common"
fi
keys_mode=$(in_root stat -c '%U:%G %a' /etc/sai/keys 2>/dev/null || echo missing)
[ "$keys_mode" = "root:sai 750" ] && check keys-folder pass "/etc/sai/keys root:sai 0750" ||
  check keys-folder fail "/etc/sai/keys is '$keys_mode', want root:sai 750 (sai-host's postinst)"

# 4. The units.
UNITDIR=/usr/lib/systemd/system
if in_root sh -c 'command -v systemd-analyze' >/dev/null; then
  if out=$(in_root systemd-analyze verify --man=no "$UNITDIR/sai-rt.service" "$UNITDIR/sai-host.service" 2>&1) &&
    [ -z "$out" ]; then
    check units-verify pass "systemd-analyze verify sai-rt.service sai-host.service: no findings"
  else
    check units-verify fail "systemd-analyze verify: $(echo "$out" | tr '\n' ' ')"
  fi
else
  check units-verify fail "no systemd-analyze in the chroot (sai-common depends on systemd)"
fi

# unit_key UNIT KEY: the value(s) of KEY= in the installed unit, continuation lines joined.
unit_key() {
  sed -e ':a' -e '/\\$/N; s/\\\n */ /; ta' "$ROOT$UNITDIR/$1" | sed -n "s/^$2=//p"
}
# exec_start UNIT: the unit's ExecStart= as the words systemd passes to execve: EnvironmentFile=
# read, ${VAR} replaced as one word, $VAR split at whitespace into words (systemd.service(5)).
exec_start() {
  local unit=$1 envs=() line f
  while read -r f; do envs+=("$ROOT$f"); done < <(unit_key "$unit" EnvironmentFile)
  while read -r line; do envs+=("ENV:$line"); done < <(unit_key "$unit" Environment)
  python3 - "$(unit_key "$unit" ExecStart)" "${envs[@]}" <<'PY'
import re, shlex, sys
cmd, env = sys.argv[1], {}
for src in sys.argv[2:]:
    lines = [src[4:]] if src.startswith("ENV:") else open(src).read().splitlines()
    for l in lines:
        l = l.strip()
        if l and not l.startswith("#") and "=" in l:
            k, v = l.split("=", 1)
            env[k.strip()] = v.strip().strip('"')
words = []
for w in shlex.split(cmd):
    m = re.fullmatch(r"\$([A-Za-z_][A-Za-z0-9_]*)", w)
    if m:
        words += env.get(m.group(1), "").split()
    else:
        words.append(re.sub(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}", lambda g: env.get(g.group(1), ""), w))
print("\0".join(words), end="")
PY
}
# caps_of UNIT: AmbientCapabilities= as setpriv's list (+sys_nice,+ipc_lock,...).
caps_of() {
  unit_key "$1" AmbientCapabilities | tr ' ' '\n' | sed -n 's/^CAP_\(.*\)/+\L\1/p' | paste -sd,
}

# The service directories systemd would make (RuntimeDirectory=sai 0700, StateDirectory=).
in_root sh -c 'install -d -o sai -g sai -m 0700 /run/sai && install -d -o sai -g sai -m 0755 /var/lib/sai-rt /var/lib/sai-host'
# sai-host's CURVE keys (docs/deployment.md "Keys"): the server's secret for the service user.
in_root sh -c 'saictl keygen /etc/sai/keys/server >/dev/null && mkdir -p /etc/sai/keys/clients/operators &&
  saictl keygen /etc/sai/keys/clients/operators/chroot-test >/dev/null &&
  chown sai:sai /etc/sai/keys/server.key'

# start UNIT LOG: runs the unit's ExecStart= in the chroot in the background, as its User= with
# its capabilities, limits and CPUAffinity=; the pid is in START_PID.
start() {
  local unit=$1 log=$2 user affinity rtprio memlock caps
  local -a argv
  mapfile -d '' -t argv < <(exec_start "$unit")
  user=$(unit_key "$unit" User)
  affinity=$(unit_key "$unit" CPUAffinity | tr ' ' ',')
  rtprio=$(unit_key "$unit" LimitRTPRIO)
  memlock=$(unit_key "$unit" LimitMEMLOCK)
  caps=$(caps_of "$unit")
  local -a pre=(chroot "$ROOT" /usr/bin/env -i PATH=/usr/sbin:/usr/bin LANG=C.UTF-8 HOME=/var/lib/sai-rt)
  # LimitRTPRIO=/LimitMEMLOCK= raise hard limits: that needs CAP_SYS_RESOURCE, which a container
  # may lack; then they are left out and said so (CAP_SYS_NICE / CAP_IPC_LOCK, which the unit
  # grants, make SCHED_FIFO and mlockall work whatever the limits).
  local -a lim=()
  [ -n "$rtprio" ] && lim+=(--rtprio="$rtprio")
  [ -n "$memlock" ] && lim+=(--memlock="${memlock/infinity/unlimited}")
  if [ ${#lim[@]} -gt 0 ] && ! prlimit "${lim[@]}" -- true 2>/dev/null; then
    echo "chroot-install-test: $unit: ${lim[*]} not applied (this machine's root may not raise hard limits: no CAP_SYS_RESOURCE)" | tee -a "$NOTES" >&2
    lim=()
  fi
  local -a priv=(setpriv --reuid="$user" --regid="$user" --init-groups --inh-caps=-all)
  [ -n "$caps" ] && priv=(setpriv --reuid="$user" --regid="$user" --init-groups
    --inh-caps="$caps" --ambient-caps="$caps" --bounding-set=-all,"$caps")
  local -a aff=()
  [ -n "$affinity" ] && aff=(taskset -c "$affinity")
  echo "chroot-install-test: $unit: ${aff[*]} ${priv[*]} ${argv[*]}" >&2
  if [ ${#lim[@]} -gt 0 ]; then
    "${aff[@]}" prlimit "${lim[@]}" -- "${pre[@]}" "${priv[@]}" "${argv[@]}" >"$log" 2>&1 &
  else
    "${aff[@]}" "${pre[@]}" "${priv[@]}" "${argv[@]}" >"$log" 2>&1 &
  fi
  START_PID=$!
}

# The packaged SAI_RT_MODE=enforce refuses a kernel without PREEMPT_RT (exit 3). On such a kernel
# the run below uses best-effort, set in /etc/sai/sai-rt.env as an administrator would.
if [ "$(cat /sys/kernel/realtime 2>/dev/null || echo 0)" != 1 ]; then
  sed -i 's/^SAI_RT_MODE=.*/SAI_RT_MODE=best-effort/' "$ROOT/etc/sai/sai-rt.env"
  echo "chroot-install-test: this kernel is not PREEMPT_RT: SAI_RT_MODE=best-effort set in /etc/sai/sai-rt.env (the packaged enforce exits 3 here)" >>"$ROOT/tmp/notes.txt"
fi

# 5. Run both the way the units do, for SECONDS_RUN seconds, in a private network namespace
# (unshare --net, loopback up); prints "RT_ALIVE RT_EXIT HOST_ALIVE HOST_EXIT".
run_services() {
  local rt_log="$ROOT/tmp/sai-rt.log" host_log="$ROOT/tmp/sai-host.log" rt_pid host_pid i
  start sai-rt.service "$rt_log"
  rt_pid=$START_PID
  # sai-host's Requires=/After=sai-rt: start it once sai-rt's endpoint exists.
  for i in $(seq 1 100); do
    compgen -G "$ROOT/run/sai/rt*" >/dev/null && break
    kill -0 "$rt_pid" 2>/dev/null || break
    sleep 0.1
  done
  start sai-host.service "$host_log"
  host_pid=$START_PID
  sleep "$SECONDS_RUN"
  local rt_alive=0 host_alive=0
  kill -0 "$rt_pid" 2>/dev/null && rt_alive=1
  kill -0 "$host_pid" 2>/dev/null && host_alive=1
  # Stop order: sai-host, then sai-rt (KillSignal=SIGTERM; TimeoutStopSec=10).
  kill -TERM "$host_pid" 2>/dev/null || true
  local host_rc=0 rt_rc=0
  wait "$host_pid" || host_rc=$?
  kill -TERM "$rt_pid" 2>/dev/null || true
  for i in $(seq 1 100); do kill -0 "$rt_pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$rt_pid" 2>/dev/null && { kill -KILL "$rt_pid"; rt_rc=137; }
  wait "$rt_pid" || rt_rc=$?
  echo "$rt_alive $rt_rc $host_alive $host_rc"
}
export -f start exec_start unit_key caps_of run_services
NOTES="$ROOT/tmp/notes.txt"
touch "$NOTES"
export ROOT UNITDIR SECONDS_RUN NOTES
status=$(unshare --net bash -c 'ip link set lo up && run_services')
read -r rt_alive rt_rc host_alive host_rc <<<"$status"
rt_tail=$(tail -3 "$ROOT/tmp/sai-rt.log" | tr '\n' ' ')
host_tail=$(tail -3 "$ROOT/tmp/sai-host.log" | tr '\n' ' ')
if [ "$rt_alive" = 1 ] && [ "$rt_rc" = 0 ]; then
  check sai-rt-service pass "ran ${SECONDS_RUN} s as the unit's ExecStart= (user sai, its capabilities), exit 0 on SIGTERM"
else
  check sai-rt-service fail "running after ${SECONDS_RUN} s: $rt_alive, exit $rt_rc: $rt_tail"
fi
if [ "$host_alive" = 1 ] && [ "$host_rc" = 0 ]; then
  check sai-host-service pass "ran ${SECONDS_RUN} s as the unit's ExecStart= (user sai, CURVE keys), exit 0 on SIGTERM"
else
  check sai-host-service fail "running after ${SECONDS_RUN} s: $host_alive, exit $host_rc: $host_tail"
fi
if frames=$(grep -o '[0-9]* frames to sai-rt, [0-9]* from sai-rt' "$ROOT/tmp/sai-host.log" | tail -1) &&
  [[ "$frames" =~ ^([1-9][0-9]*)\ frames\ to\ sai-rt,\ ([1-9][0-9]*)\ from ]]; then
  check rt-link pass "sai-host <-> sai-rt over ipc:///run/sai/rt: $frames"
else
  check rt-link fail "no frames both ways on the sai-rt link (sai-host: $host_tail)"
fi

report
if [ -s "$NOTES" ]; then
  echo "notes:"
  sed 's/^chroot-install-test: /  /' "$NOTES"
fi
exit "$failed"
