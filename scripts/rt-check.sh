#!/usr/bin/env bash
# Reports whether this machine can run sai-rt with real-time guarantees: PREEMPT_RT kernel,
# SCHED_FIFO and mlock permissions, isolated CPUs, frequency governor. Changes nothing.
set -u
ok() { printf '  [ok]   %s\n' "$1"; }
no() { printf '  [warn] %s\n         fix: %s\n' "$1" "$2"; }
echo "sai rt-check on $(uname -n): $(uname -r)"
if [ "$(cat /sys/kernel/realtime 2>/dev/null)" = "1" ] || uname -v | grep -q PREEMPT_RT; then
  ok "PREEMPT_RT kernel"
else
  no "kernel is not PREEMPT_RT" "install and boot linux-image-rt-amd64 (or -rt-arm64)"
fi
if chrt -f 90 true 2>/dev/null; then ok "SCHED_FIFO 90 allowed"; else
  no "SCHED_FIFO not allowed for $(id -un)" "run as root, setcap cap_sys_nice+ep sai-rt, or rtprio in limits.conf"; fi
ml=$(ulimit -l)
if [ "$ml" = "unlimited" ] || [ "$(id -u)" -eq 0 ]; then ok "mlock limit: $ml"; else
  no "RLIMIT_MEMLOCK is $ml KiB" "ulimit -l unlimited or memlock in limits.conf"; fi
iso=$(cat /sys/devices/system/cpu/isolated 2>/dev/null)
if [ -n "$iso" ]; then ok "isolated CPUs: $iso (use sai-rt --cpu N)"; else
  no "no isolated CPUs" "boot with isolcpus=N nohz_full=N rcu_nocbs=N and pass --cpu N"; fi
gov=$(cat /sys/devices/system/cpu/cpu0/cpufreq/scaling_governor 2>/dev/null || echo n/a)
if [ "$gov" = "performance" ] || [ "$gov" = "n/a" ]; then ok "cpufreq governor: $gov"; else
  no "cpufreq governor is $gov" "cpupower frequency-set -g performance"; fi
exit 0
