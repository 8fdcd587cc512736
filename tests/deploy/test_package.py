#!/usr/bin/env python3
"""The Debian packages (packaging/cpack.cmake): cpack the sai-common and sai-rt components of the
build and read them back with dpkg-deb: files, dependencies, conffiles, maintainer scripts.

  test_package.py --build BUILD_DIR
"""
import argparse
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

ARGS = None


def deb(cmd, path):
    return subprocess.run(["dpkg-deb", cmd, str(path)], capture_output=True, text=True,
                          check=True).stdout


class Packages(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not shutil.which("dpkg-deb") or not shutil.which("cpack"):
            raise unittest.SkipTest("no dpkg-deb or cpack")
        cls.tmp = pathlib.Path(tempfile.mkdtemp(prefix="sai-package-"))
        r = subprocess.run(["cpack", "-G", "DEB", "-B", str(cls.tmp), "-D", "CPACK_COMPONENTS_ALL=common;rt"],
                           cwd=ARGS.build, capture_output=True, text=True, timeout=900)
        if r.returncode != 0:
            raise AssertionError("cpack failed:\n" + r.stdout + r.stderr)
        arch = subprocess.run(["dpkg", "--print-architecture"], capture_output=True, text=True).stdout.strip()
        cls.rt = next(cls.tmp.glob(f"sai-rt_*_{arch}.deb"))
        cls.common = next(cls.tmp.glob("sai-common_*_all.deb"))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def files(self, path):
        return {line.split()[-1].lstrip(".") for line in deb("--contents", path).splitlines()}

    def field(self, path, name):
        return subprocess.run(["dpkg-deb", "--field", str(path), name], capture_output=True,
                              text=True, check=True).stdout.strip()

    def test_sai_rt_contents(self):
        f = self.files(self.rt)
        for p in ("/usr/bin/sai-rt", "/usr/bin/sai-rt-check", "/usr/lib/systemd/system/sai-rt.service",
                  "/etc/sai/sai-rt.env", "/etc/sai/README"):
            self.assertIn(p, f)
        self.assertFalse(any(p.startswith("/usr/share/sai/robots") for p in f), "robots belong to sai-common")

    def test_sai_rt_control(self):
        self.assertEqual(self.field(self.rt, "Package"), "sai-rt")
        dep = self.field(self.rt, "Depends")
        version = self.field(self.rt, "Version")
        self.assertIn(f"sai-common (= {version})", dep)
        for lib in ("libc6", "libstdc++6", "libzmq5", "libprotobuf32", "libyaml-cpp0.7", "libfcl0.7"):
            self.assertRegex(dep, rf"\b{re.escape(lib)}\b", dep)
        with tempfile.TemporaryDirectory() as t:
            subprocess.run(["dpkg-deb", "--control", str(self.rt), t], check=True)
            ctl = pathlib.Path(t)
            self.assertEqual((ctl / "conffiles").read_text().split(), ["/etc/sai/sai-rt.env", "/etc/sai/README"])
            post = (ctl / "postinst").read_text()
            self.assertIn("daemon-reload", post)
            self.assertNotIn("enable", re.sub(r"#.*", "", post))  # installing starts nothing
            self.assertIn("disable --now sai-rt.service", (ctl / "prerm").read_text())

    def test_unit_in_the_package_names_usr(self):
        with tempfile.TemporaryDirectory() as t:
            subprocess.run(["dpkg-deb", "-x", str(self.rt), t], check=True)
            unit = (pathlib.Path(t) / "usr/lib/systemd/system/sai-rt.service").read_text()
            self.assertIn("ExecStart=/usr/bin/sai-rt ", unit)
            self.assertIn("EnvironmentFile=/etc/sai/sai-rt.env", unit)
            self.assertIn("Restart=no", unit)
            self.assertIn("AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK CAP_NET_RAW", unit)
            exe = pathlib.Path(t) / "usr/bin/sai-rt"
            out = subprocess.run(["file", str(exe)], capture_output=True, text=True).stdout
            if out:
                self.assertIn(", stripped", out)

    def test_sai_common(self):
        f = self.files(self.common)
        for p in ("/usr/share/sai/robots/jaco2.yaml", "/usr/share/sai/scenes/static-obstacle.yaml",
                  "/usr/share/sai/proto/sai/v1/sai.proto", "/usr/lib/sysusers.d/sai.conf",
                  "/usr/share/doc/sai/deployment.md"):
            self.assertIn(p, f)
        self.assertEqual(self.field(self.common, "Architecture"), "all")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
