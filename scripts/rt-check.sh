#!/usr/bin/env bash
# Pre-flight for sai-rt on the robot computer (DESIGN.md §3, docs/deployment.md): can this machine
# run the servo loop with real-time guarantees? Reads only; changes nothing.
#
#   scripts/rt-check.sh [--cpu N] [--user U] [--can IF] [--bitrate B] [--json]
#
#   --cpu N       the core sai-rt's servo/planner threads are pinned to (default: SAI_RT_CPU of
#                 /etc/sai/sai-rt.env, else the last CPU of sai-rt.service's CPUAffinity=, else
#                 the first isolated CPU, else the last CPU)
#   --user U      the service user whose limits count (default: User= of sai-rt.service, else the
#                 current user)
#   --can IF      CAN interface the canopen HAL uses (default $SAI_CAN_IF from /etc/sai/sai-rt.env);
#                 none: the check passes as "not used"
#   --bitrate B   expected CAN bitrate in bit/s (default $SAI_CAN_BITRATE, else 1000000)
#   --json        print {"host", "kernel", "cpu", "checks": [{name, status, detail, fix}]}
#
# Prints one line per check (pass | warn | fail) and the fix for each that is not a pass.
# Exit status: 0 when nothing failed (warnings allowed), 1 when a check failed, 2 on bad usage.
#
# For tests, the machine it looks at can be swapped (all default to the real paths):
#   SAI_RTCHECK_SYS (/sys)  SAI_RTCHECK_PROC (/proc)  SAI_RTCHECK_UNIT (the installed sai-rt.service)
#   SAI_RTCHECK_ENV (/etc/sai/sai-rt.env)  SAI_RTCHECK_IP (the `ip` command)
set -u

SYS=${SAI_RTCHECK_SYS:-/sys}
PROC=${SAI_RTCHECK_PROC:-/proc}
ENV_FILE=${SAI_RTCHECK_ENV:-/etc/sai/sai-rt.env}
IP_CMD=${SAI_RTCHECK_IP:-ip}
UNIT=${SAI_RTCHECK_UNIT:-}
if [ -z "$UNIT" ]; then
  for u in /etc/systemd/system/sai-rt.service /lib/systemd/system/sai-rt.service \
           /usr/lib/systemd/system/sai-rt.service; do
    if [ -f "$u" ]; then UNIT=$u; break; fi
  done
fi

usage() { sed -n '5,17p' "$0" | sed 's/^# \{0,1\}//'; }
die_usage() { echo "rt-check: $1" >&2; echo "usage: rt-check.sh [--cpu N] [--user U] [--can IF] [--bitrate B] [--json]" >&2; exit 2; }

CPU="" USER_NAME="" CAN_IF="" BITRATE="" JSON=0
while [ $# -gt 0 ]; do
  case "$1" in
    --cpu) [ $# -ge 2 ] || die_usage "--cpu needs a CPU number"; CPU=$2; shift 2 ;;
    --user) [ $# -ge 2 ] || die_usage "--user needs a user name"; USER_NAME=$2; shift 2 ;;
    --can) [ $# -ge 2 ] || die_usage "--can needs an interface name (e.g. can0)"; CAN_IF=$2; shift 2 ;;
    --bitrate) [ $# -ge 2 ] || die_usage "--bitrate needs a value in bit/s"; BITRATE=$2; shift 2 ;;
    --json) JSON=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown argument '$1'" ;;
  esac
done
if [ -n "$CPU" ] && ! [[ "$CPU" =~ ^[0-9]+$ ]]; then die_usage "--cpu: '$CPU' is not a CPU number"; fi
if [ -n "$BITRATE" ] && ! [[ "$BITRATE" =~ ^[0-9]+$ ]]; then die_usage "--bitrate: '$BITRATE' is not a number of bit/s"; fi

# Values from the installed service (the source of truth on a deployed machine).
unit_value() {  # KEY -> last value of KEY= in the unit (drop-ins under UNIT.d/ win)
  local files=() v=""
  [ -n "$UNIT" ] && [ -f "$UNIT" ] && files+=("$UNIT")
  [ -n "$UNIT" ] && for d in "$UNIT.d"/*.conf; do [ -f "$d" ] && files+=("$d"); done
  [ ${#files[@]} -eq 0 ] && return 0
  v=$(grep -h "^[[:space:]]*$1=" "${files[@]}" 2>/dev/null | tail -n 1 | sed "s/^[[:space:]]*$1=//")
  printf '%s' "$v"
}
env_value() {  # KEY -> value from the service's environment file
  [ -f "$ENV_FILE" ] || return 0
  grep -h "^[[:space:]]*$1=" "$ENV_FILE" | tail -n 1 | sed "s/^[[:space:]]*$1=//; s/^\"//; s/\"$//"
}

# CPU list helpers: "0-2,5" -> "0 1 2 5".
expand_list() {
  local out=() part a b
  local IFS=','
  for part in $1; do
    part=${part//[[:space:]]/}
    [ -z "$part" ] && continue
    if [[ "$part" == *-* ]]; then
      a=${part%-*}; b=${part#*-}
      for ((i = a; i <= b; i++)); do out+=("$i"); done
    else
      out+=("$part")
    fi
  done
  [ ${#out[@]} -gt 0 ] && printf '%s ' "${out[@]}"
  echo
}
in_list() {  # N LIST
  local x
  for x in $(expand_list "$2"); do [ "$x" = "$1" ] && return 0; done
  return 1
}
read_file() { local l=""; [ -r "$1" ] && IFS= read -r l < "$1" 2>/dev/null; printf '%s' "$l"; }

ISOLATED=$(read_file "$SYS/devices/system/cpu/isolated")
NCPU=$(ls -d "$SYS"/devices/system/cpu/cpu[0-9]* 2>/dev/null | wc -l)
[ -z "$CPU" ] && CPU=${SAI_RT_CPU:-$(env_value SAI_RT_CPU)}
if [ -z "$CPU" ]; then  # the unit's CPUAffinity= is housekeeping core(s) + the servo core, last
  aff=$(unit_value CPUAffinity)
  if [ -n "$aff" ]; then CPU=$(expand_list "${aff// /,}" | awk '{print $NF}'); fi
fi
if [ -z "$CPU" ] && [ -n "$ISOLATED" ]; then CPU=$(expand_list "$ISOLATED" | awk '{print $1}'); fi
if [ -z "$CPU" ]; then CPU=$((NCPU > 0 ? NCPU - 1 : 0)); fi
[ -z "$USER_NAME" ] && USER_NAME=$(unit_value User)
[ -z "$CAN_IF" ] && CAN_IF=${SAI_CAN_IF:-$(env_value SAI_CAN_IF)}
[ -z "$BITRATE" ] && BITRATE=${SAI_CAN_BITRATE:-$(env_value SAI_CAN_BITRATE)}
[ -z "$BITRATE" ] && BITRATE=1000000
KVER=$(read_file "$PROC/sys/kernel/osrelease")
[ -z "$KVER" ] && KVER=$(uname -r)
ARCH=$(dpkg --print-architecture 2>/dev/null || uname -m)
CMDLINE=$(read_file "$PROC/cmdline")

NAMES=() STATUSES=() DETAILS=() FIXES=()
add() { NAMES+=("$1"); STATUSES+=("$2"); DETAILS+=("$3"); FIXES+=("${4:-}"); }
cmdline_arg() {  # KEY -> value of KEY= on the kernel command line (empty if absent)
  local w
  for w in $CMDLINE; do
    case "$w" in "$1="*) printf '%s' "${w#"$1="}" ;; esac
  done
}
BOOT_FIX="add 'isolcpus=$CPU nohz_full=$CPU rcu_nocbs=$CPU irqaffinity=<other CPUs>' to GRUB_CMDLINE_LINUX in /etc/default/grub, run update-grub and reboot; keep sai-rt.service's CPUAffinity=$CPU"

# 1. PREEMPT_RT kernel.
rt_flag=$(read_file "$SYS/kernel/realtime")
kversion=$(read_file "$PROC/sys/kernel/version")
if [ "$rt_flag" = "1" ] || [[ "$kversion" == *PREEMPT_RT* ]]; then
  add preempt_rt pass "kernel $KVER is PREEMPT_RT ($kversion)"
else
  add preempt_rt fail "kernel $KVER is not PREEMPT_RT (${SYS}/kernel/realtime: ${rt_flag:-absent}; version: ${kversion:-unknown})" \
    "apt-get install linux-image-rt-$ARCH, reboot into it (uname -v then shows PREEMPT_RT); without it sai-rt runs best-effort only"
fi

# 2-4. Isolation of the servo core.
if [ "$CPU" -ge "$NCPU" ] && [ "$NCPU" -gt 0 ]; then
  add isolcpus fail "CPU $CPU does not exist (this machine has $NCPU: 0-$((NCPU - 1)))" \
    "pick an existing core with --cpu N and set CPUAffinity=N in sai-rt.service (systemctl edit sai-rt)"
elif in_list "$CPU" "$ISOLATED"; then
  add isolcpus pass "CPU $CPU is isolated (isolated: $ISOLATED)"
else
  add isolcpus warn "CPU $CPU is not isolated (isolated: ${ISOLATED:-none}); the scheduler puts other tasks on it" "$BOOT_FIX"
fi
NOHZ=$(read_file "$SYS/devices/system/cpu/nohz_full")
if in_list "$CPU" "$NOHZ"; then
  add nohz_full pass "CPU $CPU runs tickless (nohz_full: $NOHZ)"
else
  add nohz_full warn "CPU $CPU is not in nohz_full (${NOHZ:-none}): the scheduler tick interrupts the servo loop" "$BOOT_FIX"
fi
RCU=$(cmdline_arg rcu_nocbs)
if [ -n "$RCU" ] && in_list "$CPU" "$RCU"; then
  add rcu_nocbs pass "RCU callbacks offloaded from CPU $CPU (rcu_nocbs=$RCU)"
else
  add rcu_nocbs warn "CPU $CPU is not in rcu_nocbs (${RCU:-not on the kernel command line}): RCU callbacks run on it" "$BOOT_FIX"
fi

# 5. CPU frequency governor of the servo core.
GOV_FILE="$SYS/devices/system/cpu/cpu$CPU/cpufreq/scaling_governor"
if [ -f "$GOV_FILE" ]; then
  gov=$(read_file "$GOV_FILE")
  if [ "$gov" = "performance" ]; then
    add cpu_governor pass "CPU $CPU governor: performance"
  else
    add cpu_governor warn "CPU $CPU governor is '$gov': frequency changes add wake-up latency" \
      "cpupower frequency-set -c $CPU -g performance (package linux-cpupower), or cpufreq.default_governor=performance on the kernel command line"
  fi
else
  add cpu_governor pass "no cpufreq driver for CPU $CPU: the kernel does not scale its frequency (check the BIOS for C-states and turbo)"
fi

# 6. SMT sibling of the servo core: offline or isolated too.
SMT=$(read_file "$SYS/devices/system/cpu/smt/control")
SIBS=$(read_file "$SYS/devices/system/cpu/cpu$CPU/topology/thread_siblings_list")
busy=()
for s in $(expand_list "$SIBS"); do
  [ "$s" = "$CPU" ] && continue
  online=$(read_file "$SYS/devices/system/cpu/cpu$s/online")
  [ "$online" = "0" ] && continue
  in_list "$s" "$ISOLATED" && continue
  busy+=("$s")
done
if [ ${#busy[@]} -eq 0 ]; then
  add smt_sibling pass "CPU $CPU has no busy SMT sibling (siblings: ${SIBS:-none}; smt: ${SMT:-unknown})"
else
  add smt_sibling warn "CPU $CPU shares its core with CPU ${busy[*]}, which is online and not isolated: its load slows the servo loop" \
    "isolate the sibling too (isolcpus=$CPU,${busy[*]// /,}), take it offline (echo 0 > /sys/devices/system/cpu/cpu${busy[0]}/online) or boot with nosmt"
fi

# 7. IRQ affinity away from the servo core.
irqs=()
for f in "$PROC"/irq/[0-9]*/smp_affinity_list; do
  [ -f "$f" ] || continue
  n=$(basename "$(dirname "$f")")
  [ "$n" = "0" ] || [ "$n" = "2" ] && continue  # timer and cascade: not movable
  aff=$(read_file "$f")
  in_list "$CPU" "$aff" && irqs+=("$n")
done
DEFAULT_AFF=$(read_file "$PROC/irq/default_smp_affinity")
if [ ${#irqs[@]} -eq 0 ]; then
  add irq_affinity pass "no device IRQ may run on CPU $CPU (default mask ${DEFAULT_AFF:-unknown})"
else
  shown=${irqs[*]:0:12}
  [ ${#irqs[@]} -gt 12 ] && shown="$shown ..."
  add irq_affinity warn "${#irqs[@]} IRQs may run on CPU $CPU (${shown// /, })" \
    "boot with irqaffinity=<other CPUs>, or for each IRQ: echo <other CPUs> > /proc/irq/N/smp_affinity_list; stop irqbalance or set IRQBALANCE_BANNED_CPULIST=$CPU in /etc/default/irqbalance"
fi

# 8. RT throttling.
rtr=$(read_file "$PROC/sys/kernel/sched_rt_runtime_us")
rtp=$(read_file "$PROC/sys/kernel/sched_rt_period_us")
if [ "$rtr" = "-1" ]; then
  add sched_rt_runtime pass "RT throttling off (sched_rt_runtime_us = -1)"
elif [ -n "$rtr" ]; then
  add sched_rt_runtime warn "RT throttling on: SCHED_FIFO tasks get ${rtr} us of every ${rtp:-1000000} us; past that the servo thread is stopped until the period ends" \
    "sysctl -w kernel.sched_rt_runtime_us=-1 and persist it in /etc/sysctl.d/90-sai-rt.conf (the servo loop's own overrun and watchdog checks stay in force)"
else
  add sched_rt_runtime warn "cannot read $PROC/sys/kernel/sched_rt_runtime_us" "check that /proc is mounted"
fi

# 9-10. RTPRIO and MEMLOCK limits of the service user. Under systemd the unit's Limit*= set
# them; otherwise the current shell's limits (and root's capabilities) count.
cap_bit() {  # BIT -> 0 when the effective capability set of this process holds it
  local hex
  hex=$(grep '^CapEff:' "$PROC/self/status" 2>/dev/null | awk '{print $2}')
  [ -n "$hex" ] && [ $(( (16#$hex >> $1) & 1 )) -eq 1 ]
}
if [ -n "$UNIT" ] && [ -f "$UNIT" ]; then
  who="sai-rt.service (User=${USER_NAME:-root}, $UNIT)"
  rtprio=$(unit_value LimitRTPRIO)
  memlock=$(unit_value LimitMEMLOCK)
  caps=$(unit_value AmbientCapabilities)
  [[ "$caps" == *CAP_SYS_NICE* ]] && cap_nice=1 || cap_nice=0
  [[ "$caps" == *CAP_IPC_LOCK* ]] && cap_lock=1 || cap_lock=0
  [ "${USER_NAME:-root}" = "root" ] && cap_nice=1 && cap_lock=1
  limit_fix_rt="set LimitRTPRIO=95 and AmbientCapabilities=CAP_SYS_NICE in $UNIT (systemctl edit sai-rt)"
  limit_fix_ml="set LimitMEMLOCK=infinity and AmbientCapabilities=CAP_IPC_LOCK in $UNIT (systemctl edit sai-rt)"
else
  who="user $(id -un) (no sai-rt.service installed: this shell's limits)"
  rtprio=$(ulimit -r)
  memlock=$(ulimit -l)
  cap_bit 23 && cap_nice=1 || cap_nice=0
  cap_bit 14 && cap_lock=1 || cap_lock=0
  limit_fix_rt="install the sai-rt package (its service sets LimitRTPRIO=95 and CAP_SYS_NICE), or add '$(id -un) - rtprio 95' to /etc/security/limits.d/sai.conf and log in again"
  limit_fix_ml="install the sai-rt package (its service sets LimitMEMLOCK=infinity and CAP_IPC_LOCK), or add '$(id -un) - memlock unlimited' to /etc/security/limits.d/sai.conf and log in again"
fi
if [ "$rtprio" = "infinity" ] || [ "$rtprio" = "unlimited" ] || { [[ "$rtprio" =~ ^[0-9]+$ ]] && [ "$rtprio" -ge 90 ]; }; then
  add rtprio_limit pass "$who may use SCHED_FIFO 90 (RLIMIT_RTPRIO ${rtprio})"
elif [ "$cap_nice" = "1" ]; then
  add rtprio_limit pass "$who has CAP_SYS_NICE (RLIMIT_RTPRIO ${rtprio:-unset} does not bind it)"
else
  add rtprio_limit fail "$who may not use SCHED_FIFO 90 (RLIMIT_RTPRIO ${rtprio:-unset}, no CAP_SYS_NICE): sai-rt would run best-effort" "$limit_fix_rt"
fi
if [ "$memlock" = "infinity" ] || [ "$memlock" = "unlimited" ]; then
  add memlock_limit pass "$who may lock all memory (RLIMIT_MEMLOCK ${memlock})"
elif [ "$cap_lock" = "1" ]; then
  add memlock_limit pass "$who has CAP_IPC_LOCK (RLIMIT_MEMLOCK ${memlock:-unset} does not bind it)"
else
  add memlock_limit fail "$who may lock only ${memlock:-unset} KiB (RLIMIT_MEMLOCK, no CAP_IPC_LOCK): mlockall fails and page faults reach the servo loop" "$limit_fix_ml"
fi

# 11. CAN interface of the canopen HAL.
if [ -z "$CAN_IF" ]; then
  add can_interface pass "no CAN interface configured (sim or mock HAL; pass --can IF or set SAI_CAN_IF in $ENV_FILE to check one)"
else
  CAN_FIX="ip link set $CAN_IF down; ip link set $CAN_IF type can bitrate $BITRATE; ip link set $CAN_IF up (persist it in /etc/systemd/network/80-$CAN_IF.network with [CAN] BitRate=$BITRATE)"
  if [ ! -d "$SYS/class/net/$CAN_IF" ]; then
    add can_interface fail "no network interface '$CAN_IF'" "load the CAN adapter's driver (e.g. modprobe peak_usb / gs_usb / mttcan), check 'ip link', or set SAI_CAN_IF in $ENV_FILE"
  elif [ "$(read_file "$SYS/class/net/$CAN_IF/type")" != "280" ]; then
    add can_interface fail "'$CAN_IF' is not a CAN interface (ARPHRD type $(read_file "$SYS/class/net/$CAN_IF/type"), CAN is 280)" "set SAI_CAN_IF in $ENV_FILE to the CAN interface (ip -details link show)"
  else
    flags=$(read_file "$SYS/class/net/$CAN_IF/flags")
    rate=$("$IP_CMD" -details -json link show "$CAN_IF" 2>/dev/null | grep -o '"bitrate": *[0-9]*' | head -n 1 | grep -o '[0-9]*$')
    if [ -z "$flags" ] || [ $(( flags & 1 )) -eq 0 ]; then
      add can_interface fail "$CAN_IF is down" "$CAN_FIX"
    elif [ "$rate" != "$BITRATE" ]; then
      add can_interface fail "$CAN_IF is up at ${rate:-an unknown} bit/s, the drives expect $BITRATE" "$CAN_FIX"
    else
      add can_interface pass "$CAN_IF is up at $rate bit/s"
    fi
  fi
fi

# 12. Clock source.
cs=$(read_file "$SYS/devices/system/clocksource/clocksource0/current_clocksource")
avail=$(read_file "$SYS/devices/system/clocksource/clocksource0/available_clocksource")
case "$cs" in
  tsc|arch_sys_counter)
    add clocksource pass "clock source $cs (available: $avail)" ;;
  "")
    add clocksource warn "cannot read the clock source" "check that /sys is mounted" ;;
  *)
    add clocksource warn "clock source is $cs (available: ${avail:-unknown}): reading the clock costs more and may jump" \
      "boot with clocksource=tsc tsc=reliable (x86-64, invariant TSC) or clocksource=arch_sys_counter (arm64); on a VM kvm-clock is the best there is" ;;
esac

# Output.
json_str() {
  local s=$1
  s=${s//\\/\\\\}; s=${s//\"/\\\"}; s=${s//$'\n'/\\n}; s=${s//$'\t'/\\t}; s=${s//$'\r'/}
  printf '"%s"' "$s"
}
fails=0 warns=0
for st in "${STATUSES[@]}"; do
  [ "$st" = fail ] && fails=$((fails + 1))
  [ "$st" = warn ] && warns=$((warns + 1))
done
HOST=$(read_file "$PROC/sys/kernel/hostname")
[ -z "$HOST" ] && HOST=$(uname -n)
if [ "$JSON" = 1 ]; then
  printf '{"host": %s, "kernel": %s, "cpu": %s, "fails": %d, "warnings": %d, "checks": [' \
    "$(json_str "$HOST")" "$(json_str "$KVER")" "$CPU" "$fails" "$warns"
  for i in "${!NAMES[@]}"; do
    [ "$i" -gt 0 ] && printf ', '
    printf '\n  {"name": %s, "status": %s, "detail": %s, "fix": %s}' "$(json_str "${NAMES[$i]}")" \
      "$(json_str "${STATUSES[$i]}")" "$(json_str "${DETAILS[$i]}")" "$(json_str "${FIXES[$i]}")"
  done
  printf '\n]}\n'
else
  echo "sai rt-check on $HOST: kernel $KVER, servo CPU $CPU"
  for i in "${!NAMES[@]}"; do
    printf '  %-5s %-17s %s\n' "${STATUSES[$i]}" "${NAMES[$i]}" "${DETAILS[$i]}"
    [ "${STATUSES[$i]}" != pass ] && printf '  %-5s %-17s fix: %s\n' "" "" "${FIXES[$i]}"
  done
  echo "$((${#NAMES[@]} - fails - warns)) pass, $warns warn, $fails fail"
fi
[ "$fails" -eq 0 ]
