#!/usr/bin/env python3
"""scripts/deploy.sh against a fake robot: ssh and scp replaced by scripts that log what they are
asked and answer like the robot would (rt-check passing or failing). --dry-run runs nothing."""
import os
import pathlib
import stat
import subprocess
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "deploy.sh"

FAKE_SSH = """#!/bin/sh
# fake ssh: log the call; `sai-rt-check` answers with $FAKE_RTCHECK_RC
echo "ssh $*" >> "$FAKE_LOG"
shift  # the host
case "$1" in
  sai-rt-check) echo "  fail  preempt_rt  kernel is not PREEMPT_RT"; exit "${FAKE_RTCHECK_RC:-0}" ;;
esac
exit 0
"""
FAKE_SCP = """#!/bin/sh
echo "scp $*" >> "$FAKE_LOG"
exit 0
"""


class Deploy(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        t = pathlib.Path(self.tmp.name)
        self.log = t / "calls.log"
        self.pkgs = t / "pkgs"
        self.pkgs.mkdir()
        for name in ("sai-common_0.1.0_all.deb", "sai-rt_0.1.0_amd64.deb", "sai-host_0.1.0_amd64.deb",
                     "sai-tools_0.1.0_amd64.deb", "sai-rt_0.1.0_arm64.deb", "sai-rt_0.0.9_arm64.deb"):
            (self.pkgs / name).write_text("not a real package\n")
        for tool, text in (("ssh", FAKE_SSH), ("scp", FAKE_SCP)):
            p = t / tool
            p.write_text(text)
            p.chmod(p.stat().st_mode | stat.S_IXUSR)
        self.env = dict(os.environ, SSH=str(t / "ssh"), SCP=str(t / "scp"), FAKE_LOG=str(self.log))

    def tearDown(self):
        self.tmp.cleanup()

    def deploy(self, *args, rtcheck_rc=0):
        env = dict(self.env, FAKE_RTCHECK_RC=str(rtcheck_rc))
        return subprocess.run(["bash", str(SCRIPT), *args], env=env, capture_output=True, text=True,
                              timeout=120)

    def calls(self):
        return self.log.read_text().splitlines() if self.log.exists() else []

    def test_dry_run_prints_and_runs_nothing(self):
        p = self.deploy("sai@robot", "--packages", str(self.pkgs), "--dry-run")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(self.calls(), [])
        out = p.stdout
        self.assertIn("scp", out)
        self.assertIn(f"{self.pkgs}/sai-rt_0.1.0_amd64.deb", out)
        self.assertIn("sai@robot:/tmp/sai-deploy/", out)
        self.assertIn("apt-get install -y /tmp/sai-deploy/sai-common_0.1.0_all.deb", out)
        self.assertIn("sai@robot sai-rt-check", out)
        self.assertIn("systemctl enable --now sai-rt.service sai-host.service", out)

    def test_dry_run_without_packages_shows_the_build(self):
        p = subprocess.run(["bash", str(SCRIPT), "robot", "--arch", "arm64", "--no-host", "--dry-run"],
                           env=self.env, capture_output=True, text=True, timeout=120,
                           cwd=self.tmp.name)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("scripts/package.sh --arch arm64 --out dist", p.stdout)
        self.assertNotIn("sai-host", p.stdout)
        self.assertEqual(self.calls(), [])

    def test_passing_check_installs_and_enables(self):
        p = self.deploy("robot", "--packages", str(self.pkgs), "--arch", "arm64", "--no-host")
        self.assertEqual(p.returncode, 0, p.stderr)
        c = self.calls()
        self.assertEqual(c[0], "ssh robot mkdir -p /tmp/sai-deploy")
        self.assertEqual(c[1], f"scp {self.pkgs}/sai-common_0.1.0_all.deb {self.pkgs}/sai-rt_0.1.0_arm64.deb "
                               "robot:/tmp/sai-deploy/")  # the newest arm64 sai-rt
        self.assertIn("apt-get install -y /tmp/sai-deploy/sai-common_0.1.0_all.deb "
                      "/tmp/sai-deploy/sai-rt_0.1.0_arm64.deb", c[2])
        self.assertEqual(c[3], "ssh robot sai-rt-check")
        self.assertEqual(c[4], "ssh robot sudo systemctl enable --now sai-rt.service")

    def test_failing_check_enables_nothing_and_says_what_to_do(self):
        p = self.deploy("robot", "--packages", str(self.pkgs), rtcheck_rc=1)
        self.assertEqual(p.returncode, 1)
        c = self.calls()
        self.assertEqual(c[-1], "ssh robot sai-rt-check")
        self.assertFalse(any("systemctl enable" in x for x in c), c)
        self.assertIn("NOT enabled", p.stderr)
        self.assertIn("fail  preempt_rt", p.stdout)  # the check's own table, with its fixes
        self.assertIn("sudo systemctl enable --now sai-rt.service sai-host.service", p.stderr)

    def test_missing_package_is_named(self):
        (self.pkgs / "sai-rt_0.1.0_amd64.deb").unlink()
        p = self.deploy("robot", "--packages", str(self.pkgs))
        self.assertEqual(p.returncode, 1)
        self.assertIn("no sai-rt_*_amd64.deb in", p.stderr)
        self.assertEqual(self.calls(), [])

    def test_cross_arch_without_host_package_asks_for_no_host(self):
        if subprocess.run(["dpkg", "--print-architecture"], capture_output=True, text=True).stdout.strip() == "arm64":
            self.skipTest("native arm64")
        p = self.deploy("robot", "--packages", str(self.pkgs), "--arch", "arm64")
        self.assertEqual(p.returncode, 1)
        self.assertIn("--no-host", p.stderr)

    def test_usage_errors(self):
        p = self.deploy()
        self.assertEqual(p.returncode, 2)
        self.assertIn("HOST is required", p.stderr)
        p = self.deploy("robot", "--arch", "riscv64")
        self.assertEqual(p.returncode, 2)
        self.assertIn("--arch 'riscv64'", p.stderr)
        p = self.deploy("a", "b")
        self.assertEqual(p.returncode, 2)


if __name__ == "__main__":
    unittest.main(verbosity=2)
