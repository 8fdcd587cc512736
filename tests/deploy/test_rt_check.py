#!/usr/bin/env python3
"""scripts/rt-check.sh: the pre-flight's verdicts on this machine and on fake /sys + /proc trees.

This machine: the preempt_rt verdict must match what the kernel itself says (/sys/kernel/realtime,
/proc/sys/kernel/version); on the development VM that is a fail, with the fix shown and exit 1.
A fake tree of a well set-up robot computer passes every check; breaking one thing at a time
turns exactly that check to warn or fail.
"""
import json
import os
import pathlib
import stat
import subprocess
import sys
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "rt-check.sh"
NAMES = {"preempt_rt", "isolcpus", "nohz_full", "rcu_nocbs", "cpu_governor", "smt_sibling",
         "irq_affinity", "sched_rt_runtime", "rtprio_limit", "memlock_limit", "can_interface",
         "clocksource"}


def run(args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run(["bash", str(SCRIPT), *args], env=e, capture_output=True, text=True,
                          timeout=120)


def checks_of(proc):
    doc = json.loads(proc.stdout)
    return doc, {c["name"]: c for c in doc["checks"]}


def write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


class FakeMachine:
    """A robot computer with 4 CPUs, CPU 3 isolated for sai-rt, can0 up at 1 Mbit/s."""

    def __init__(self, tmp):
        self.root = pathlib.Path(tmp)
        self.sys = self.root / "sys"
        self.proc = self.root / "proc"
        self.unit = self.root / "sai-rt.service"
        self.ip = self.root / "ip"
        self.bitrate = 1000000
        cpu = self.sys / "devices/system/cpu"
        write(self.sys / "kernel/realtime", "1\n")
        write(self.proc / "sys/kernel/version", "#1 SMP PREEMPT_RT Debian 6.1.0-rt\n")
        write(self.proc / "sys/kernel/osrelease", "6.1.0-28-rt-amd64\n")
        write(self.proc / "sys/kernel/hostname", "robot\n")
        write(self.proc / "cmdline", "BOOT_IMAGE=/vmlinuz isolcpus=3 nohz_full=3 rcu_nocbs=3 quiet\n")
        write(cpu / "isolated", "3\n")
        write(cpu / "nohz_full", "3\n")
        write(cpu / "smt/control", "on\n")
        for n in range(4):
            write(cpu / f"cpu{n}/cpufreq/scaling_governor", "performance\n")
            sib = {0: "0,2", 2: "0,2", 1: "1,3", 3: "1,3"}[n]
            write(cpu / f"cpu{n}/topology/thread_siblings_list", sib + "\n")
            write(cpu / f"cpu{n}/online", "1\n")
        write(cpu / "cpu1/online", "0\n")  # the isolated core's SMT sibling is offline
        for irq in (0, 1, 24, 25):
            write(self.proc / f"irq/{irq}/smp_affinity_list", "0-2\n")
        write(self.proc / "irq/0/smp_affinity_list", "0-3\n")  # the timer: not movable, ignored
        write(self.proc / "irq/default_smp_affinity", "7\n")
        write(self.proc / "sys/kernel/sched_rt_runtime_us", "-1\n")
        write(self.proc / "sys/kernel/sched_rt_period_us", "1000000\n")
        write(self.proc / "self/status", "CapEff:\t0000000000000000\n")
        write(self.unit, "[Service]\nUser=sai\nCPUAffinity=0 3\nLimitRTPRIO=95\n"
                         "LimitMEMLOCK=infinity\nAmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK CAP_NET_RAW\n")
        write(self.sys / "class/net/can0/type", "280\n")
        write(self.sys / "class/net/can0/flags", "0x40c1\n")
        write(self.sys / "devices/system/clocksource/clocksource0/current_clocksource", "tsc\n")
        write(self.sys / "devices/system/clocksource/clocksource0/available_clocksource", "tsc hpet acpi_pm\n")
        self.write_ip()

    def write_ip(self):
        write(self.ip, "#!/bin/sh\necho '[{\"ifname\": \"can0\", \"linkinfo\": {\"info_kind\": \"can\", "
                       f"\"info_data\": {{\"bittiming\": {{\"bitrate\": {self.bitrate}, \"sample_point\": \"0.875\"}}}}}}}}]'\n")
        self.ip.chmod(self.ip.stat().st_mode | stat.S_IXUSR)

    def env(self):
        return {"SAI_RTCHECK_SYS": str(self.sys), "SAI_RTCHECK_PROC": str(self.proc),
                "SAI_RTCHECK_UNIT": str(self.unit), "SAI_RTCHECK_IP": str(self.ip),
                "SAI_RTCHECK_ENV": str(self.root / "sai-rt.env")}

    def check(self, *extra):
        return run(["--json", "--can", "can0", *extra], self.env())


class ThisMachine(unittest.TestCase):
    def test_preempt_rt_verdict_matches_the_kernel(self):
        p = run(["--json"])
        doc, c = checks_of(p)
        self.assertEqual(set(c), NAMES)
        for chk in doc["checks"]:
            self.assertIn(chk["status"], ("pass", "warn", "fail"), chk)
            self.assertTrue(chk["detail"], chk)
            if chk["status"] != "pass":
                self.assertTrue(chk["fix"], f"{chk['name']} is {chk['status']} without a fix")
        try:
            rt = pathlib.Path("/sys/kernel/realtime").read_text().strip() == "1"
        except OSError:
            rt = False
        rt = rt or "PREEMPT_RT" in pathlib.Path("/proc/sys/kernel/version").read_text()
        if rt:
            self.assertEqual(c["preempt_rt"]["status"], "pass")
        else:
            self.assertEqual(c["preempt_rt"]["status"], "fail")
            self.assertIn("linux-image-rt-", c["preempt_rt"]["fix"])
            self.assertEqual(p.returncode, 1, p.stderr)
        self.assertEqual(doc["fails"], sum(1 for x in doc["checks"] if x["status"] == "fail"))
        self.assertEqual(p.returncode != 0, doc["fails"] > 0)

    def test_table_shows_the_fix(self):
        p = run([])
        self.assertIn("preempt_rt", p.stdout)
        for line in p.stdout.splitlines():
            if line.split()[:1] == ["fail"] or line.split()[:1] == ["warn"]:
                break
        else:
            return  # a machine on which everything passes
        self.assertIn("fix: ", p.stdout)

    def test_bad_usage(self):
        p = run(["--cpu", "three"])
        self.assertEqual(p.returncode, 2)
        self.assertIn("'three' is not a CPU number", p.stderr)
        p = run(["--frobnicate"])
        self.assertEqual(p.returncode, 2)
        self.assertIn("unknown argument '--frobnicate'", p.stderr)


class FakeTree(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.m = FakeMachine(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def verdicts(self, *extra):
        p = self.m.check(*extra)
        doc, c = checks_of(p)
        return p, doc, {k: v["status"] for k, v in c.items()}

    def assert_only(self, name, status, rc):
        p, doc, v = self.verdicts()
        self.assertEqual(v[name], status, doc)
        others = {k: s for k, s in v.items() if k != name and s != "pass"}
        self.assertEqual(others, {}, doc)
        self.assertEqual(p.returncode, rc, p.stdout)
        fix = next(x["fix"] for x in doc["checks"] if x["name"] == name)
        self.assertTrue(fix)
        return doc

    def test_well_set_up_machine_passes(self):
        p, doc, v = self.verdicts()
        self.assertEqual(p.returncode, 0, p.stdout)
        self.assertEqual(set(v.values()), {"pass"}, doc)
        self.assertEqual(doc["cpu"], 3)  # the last CPU of the unit's CPUAffinity=
        self.assertEqual(doc["host"], "robot")

    def test_servo_cpu_from_the_env_file(self):
        write(self.m.root / "sai-rt.env", "SAI_RT_CPU=2\n")
        p, doc, v = self.verdicts()
        self.assertEqual(doc["cpu"], 2)
        self.assertEqual(v["isolcpus"], "warn")

    def test_not_rt_kernel_fails(self):
        (self.m.sys / "kernel/realtime").write_text("0\n")
        write(self.m.proc / "sys/kernel/version", "#1 SMP PREEMPT_DYNAMIC Debian 6.1.0\n")
        self.assert_only("preempt_rt", "fail", 1)

    def test_core_not_isolated_warns(self):
        (self.m.sys / "devices/system/cpu/isolated").write_text("\n")
        # CPU 3 is no longer isolated; its sibling 1 is still offline, so only isolcpus changes.
        self.assert_only("isolcpus", "warn", 0)

    def test_other_core_named_warns_on_isolation(self):
        p, doc, v = self.verdicts("--cpu", "2")
        self.assertEqual(v["isolcpus"], "warn")
        self.assertEqual(v["nohz_full"], "warn")
        self.assertEqual(v["rcu_nocbs"], "warn")
        self.assertEqual(v["irq_affinity"], "warn")  # IRQs 1, 24, 25 may run on 0-2
        self.assertEqual(v["smt_sibling"], "warn")   # CPU 0 is online, not isolated
        self.assertEqual(doc["cpu"], 2)

    def test_powersave_governor_warns(self):
        (self.m.sys / "devices/system/cpu/cpu3/cpufreq/scaling_governor").write_text("powersave\n")
        doc = self.assert_only("cpu_governor", "warn", 0)
        self.assertIn("cpupower frequency-set -c 3 -g performance",
                      next(x["fix"] for x in doc["checks"] if x["name"] == "cpu_governor"))

    def test_busy_smt_sibling_warns(self):
        (self.m.sys / "devices/system/cpu/cpu1/online").write_text("1\n")
        self.assert_only("smt_sibling", "warn", 0)

    def test_irq_on_servo_core_warns(self):
        write(self.m.proc / "irq/25/smp_affinity_list", "0-3\n")
        doc = self.assert_only("irq_affinity", "warn", 0)
        self.assertIn("25", next(x["detail"] for x in doc["checks"] if x["name"] == "irq_affinity"))

    def test_rt_throttling_warns(self):
        (self.m.proc / "sys/kernel/sched_rt_runtime_us").write_text("950000\n")
        self.assert_only("sched_rt_runtime", "warn", 0)

    def test_service_without_limits_fails(self):
        self.m.unit.write_text("[Service]\nUser=sai\nCPUAffinity=3\n")
        p, doc, v = self.verdicts()
        self.assertEqual(v["rtprio_limit"], "fail")
        self.assertEqual(v["memlock_limit"], "fail")
        self.assertEqual(p.returncode, 1)

    def test_drop_in_overrides_the_unit(self):
        write(pathlib.Path(str(self.m.unit) + ".d") / "override.conf", "[Service]\nLimitMEMLOCK=64K\n"
              "AmbientCapabilities=CAP_SYS_NICE\n")
        self.assert_only("memlock_limit", "fail", 1)

    def test_can_down_fails(self):
        (self.m.sys / "class/net/can0/flags").write_text("0x1002\n")
        self.assert_only("can_interface", "fail", 1)

    def test_can_wrong_bitrate_fails(self):
        self.m.bitrate = 500000
        self.m.write_ip()
        doc = self.assert_only("can_interface", "fail", 1)
        fix = next(x["fix"] for x in doc["checks"] if x["name"] == "can_interface")
        self.assertIn("bitrate 1000000", fix)

    def test_can_bitrate_from_the_env_file(self):
        self.m.bitrate = 500000
        self.m.write_ip()
        write(self.m.root / "sai-rt.env", "SAI_CAN_BITRATE=500000\n")
        p, doc, v = self.verdicts()
        self.assertEqual(v["can_interface"], "pass", doc)

    def test_missing_can_interface_fails(self):
        p, doc, v = self.verdicts("--can", "can7")
        self.assertEqual(v["can_interface"], "fail")

    def test_hpet_clocksource_warns(self):
        (self.m.sys / "devices/system/clocksource/clocksource0/current_clocksource").write_text("hpet\n")
        self.assert_only("clocksource", "warn", 0)


if __name__ == "__main__":
    unittest.main(verbosity=2)
