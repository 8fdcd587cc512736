#!/usr/bin/env python3
"""The installed layout (issue 18 §2): `cmake --install` into a DESTDIR, then the installed
sai-rt and sai-host run for a few seconds with the source and build trees out of the environment
and the working directory elsewhere; their configs come from <prefix>/share/sai.

  test_install.py --build BUILD_DIR --source SOURCE_DIR [--cmake CMAKE]
"""
import argparse
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

ARGS = None
PREFIX = "/opt/sai"


def is_elf_executable(p):
    try:
        if not (p.is_file() and os.access(p, os.X_OK)):
            return False
        with open(p, "rb") as f:
            return f.read(4) == b"\x7fELF"
    except OSError:
        return False


class Installed(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = pathlib.Path(tempfile.mkdtemp(prefix="sai-install-"))
        cls.dest = cls.tmp / "dest"
        env = dict(os.environ, DESTDIR=str(cls.dest))
        r = subprocess.run([ARGS.cmake, "--install", ARGS.build, "--prefix", PREFIX], env=env,
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            raise AssertionError("cmake --install failed:\n" + r.stdout + r.stderr)
        cls.root = cls.dest / PREFIX.lstrip("/")
        cls.bin = cls.root / "bin"
        cls.cwd = cls.tmp / "elsewhere"
        cls.cwd.mkdir()
        (cls.tmp / "home").mkdir()
        # Nothing of the source or build tree in the environment.
        cls.env = {"PATH": f"{cls.bin}:/usr/bin:/bin", "HOME": str(cls.tmp / "home"),
                   "LANG": "C.UTF-8"}
        for k in ("TMPDIR",):
            if k in os.environ:
                cls.env[k] = os.environ[k]
        cls.source = str(pathlib.Path(ARGS.source).resolve())
        cls.build = str(pathlib.Path(ARGS.build).resolve())

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_installed(self, argv, timeout=60):
        return subprocess.run(argv, env=self.env, cwd=self.cwd, capture_output=True, text=True,
                              timeout=timeout)

    def test_environment_is_clean(self):
        for k, v in self.env.items():
            self.assertNotIn(self.source, v, k)
            self.assertNotIn(self.build, v, k)

    def test_layout(self):
        for rel in ["bin/sai-rt", "bin/sai-host", "bin/saictl", "bin/sai-sim", "bin/sai-skills",
                    "bin/sai-rt-check",
                    "share/sai/robots/jaco2.yaml", "share/sai/robots/panda.yaml",
                    "share/sai/robots/movo.yaml", "share/sai/scenes/static-obstacle.yaml",
                    "share/sai/host/gateway.yaml", "share/sai/skills/skill_cpd.yaml",
                    "share/sai/liquids/water.yaml", "share/sai/containers/cup.yaml",
                    "share/sai/proto/sai/v1/sai.proto",
                    "lib/python3/dist-packages/sai/v1/sai_pb2.py",
                    "lib/python3/dist-packages/sai_client.py",
                    "share/doc/sai/README.md", "share/doc/sai/deployment.md",
                    "etc/sai/sai-rt.env", "etc/sai/sai-host.env", "etc/sai/README",
                    "lib/sysusers.d/sai.conf",
                    "lib/systemd/system/sai-rt.service", "lib/systemd/system/sai-host.service"]:
            self.assertTrue((self.root / rel).exists(), f"{rel} not installed")
        self.assertTrue((self.root / "etc/sai/keys/clients").is_dir())
        # Relative includes of the robot files resolve inside the installed tree.
        for urdf in re.findall(r"urdf:\s*(\S+\.urdf)", (self.root / "share/sai/robots/jaco2.yaml").read_text()):
            self.assertTrue((self.root / "share/sai/robots" / urdf).exists(), urdf)
        unit = (self.root / "lib/systemd/system/sai-rt.service").read_text()
        self.assertIn(f"ExecStart={PREFIX}/bin/sai-rt ", unit)
        self.assertIn(f"EnvironmentFile={PREFIX}/etc/sai/sai-rt.env", unit)
        self.assertNotIn("@", re.sub(r"#.*", "", unit))

    def test_every_built_binary_is_installed(self):
        installed = {p.name for p in self.bin.iterdir()}
        build = pathlib.Path(self.build)
        missing = []
        for top in ("rt", "host", "hal", "sim", "tools", "bench/plan"):
            for p in (build / top).rglob("*"):
                if "CMakeFiles" in p.parts or not is_elf_executable(p):
                    continue
                if p.name not in installed:
                    missing.append(str(p.relative_to(build)))
        self.assertEqual(missing, [], "built but not installed; add them to packaging/install.cmake")

    def test_sai_rt_runs_from_the_installed_layout(self):
        r = self.run_installed(["sai-rt", "--robot", "jaco2", "--hal", "sim", "--duration", "2",
                                "--json"], timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        doc = json.loads(r.stdout.strip().splitlines()[-1])
        self.assertEqual(doc["robot"], "jaco2")
        self.assertGreater(doc["cycles"], 0)

    def test_unknown_robot_names_the_installed_folders_only(self):
        r = self.run_installed(["sai-rt", "--robot", "nosuch", "--hal", "sim", "--duration", "1"])
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(f"{self.root}/share/sai (prefix)", r.stderr)
        self.assertIn("known: jaco2, movo, panda", r.stderr)
        self.assertNotIn(self.source, r.stderr)
        self.assertNotIn("source tree", r.stderr)

    def test_config_path_env_comes_first(self):
        mine = self.tmp / "mycfg" / "robots"
        mine.mkdir(parents=True)
        shutil.copy(self.root / "share/sai/robots/panda.yaml", mine / "arm7.yaml")
        # the files panda.yaml names relative to itself: its sphere set and URDF
        shutil.copy(self.root / "share/sai/robots/panda-spheres.yaml", mine / "panda-spheres.yaml")
        shutil.copytree(self.root / "share/sai/robots/urdf", mine / "urdf", dirs_exist_ok=True)
        env = dict(self.env, SAI_CONFIG_PATH=str(self.tmp / "mycfg"))
        r = subprocess.run(["sai-rt", "--robot", "arm7", "--hal", "sim", "--duration", "1", "--json"],
                           env=env, cwd=self.cwd, capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout.strip().splitlines()[-1])["robot"], "panda")

    def test_sai_host_serves_sai_rt_from_the_installed_layout(self):
        rt_ep = f"ipc://{self.tmp}/rt"
        rt = subprocess.Popen(["sai-rt", "--robot", "jaco2", "--hal", "sim", "--duration", "0",
                               "--host-endpoint", rt_ep], env=self.env, cwd=self.cwd,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            h = self.run_installed(["sai-host", "--robot", "jaco2", "--insecure", "--listen",
                                    f"ipc://{self.tmp}/gw", "--rt", rt_ep, "--duration", "4"],
                                   timeout=120)
        finally:
            rt.send_signal(signal.SIGTERM)
            _, rt_err = rt.communicate(timeout=60)
        self.assertEqual(h.returncode, 0, h.stderr)
        m = re.search(r"(\d+) frames to sai-rt, (\d+) from sai-rt", h.stderr)
        self.assertIsNotNone(m, h.stderr)
        self.assertGreater(int(m.group(1)), 0, h.stderr)
        self.assertGreater(int(m.group(2)), 0, h.stderr + rt_err)
        self.assertEqual(rt.returncode, 0, rt_err)

    def test_saictl_finds_letters_in_the_data_search_path_not_the_source_tree(self):
        # No dataset installed: the error names the prefix's data folder, never the checkout's.
        argv = ["saictl", "--insecure", "--connect", f"ipc://{self.tmp}/nohost", "stream", "S"]
        r = self.run_installed(argv)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no data file 'letters2d/csv/S.csv'", r.stderr)
        self.assertIn(f"{self.root}/share/sai/data (prefix; does not exist)", r.stderr)
        self.assertNotIn(self.source, r.stderr)
        self.assertNotIn("build tree default", r.stderr)
        # SAI_DATA_DIR comes first and is named when it lacks the letter.
        env = dict(self.env, SAI_DATA_DIR=str(self.tmp / "nodata"))
        r = subprocess.run(argv, env=env, cwd=self.cwd, capture_output=True, text=True, timeout=60)
        self.assertIn(f"{self.tmp}/nodata (SAI_DATA_DIR; does not exist)", r.stderr)
        # A dataset under <prefix>/share/sai/data is found: saictl gets as far as connecting.
        letters = self.root / "share/sai/data/letters2d/csv"
        letters.mkdir(parents=True)
        (letters / "S.csv").write_text("demo,t,x,y\n0,0,0,0\n0,0.01,1,1\n")
        try:
            r = self.run_installed(argv)
        finally:
            shutil.rmtree(self.root / "share/sai/data")
        self.assertNotEqual(r.returncode, 0)  # there is no sai-host
        self.assertNotIn("no data file", r.stderr)

    def test_python_module_imports(self):
        env = dict(self.env, PYTHONPATH=str(self.root / "lib/python3/dist-packages"))
        r = subprocess.run(["/usr/bin/python3", "-c",
                            "import sai.v1.sai_pb2 as p, sai_client; print(p.Frame.DESCRIPTOR.full_name)"],
                           env=env, cwd=self.cwd, capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("Frame", r.stdout)

    def test_rt_check_is_installed_and_runs(self):
        r = self.run_installed(["sai-rt-check", "--json"], timeout=120)
        doc = json.loads(r.stdout)
        self.assertIn("preempt_rt", {c["name"] for c in doc["checks"]})


class Units(unittest.TestCase):
    """systemd-analyze verify on units installed to a real prefix (ExecStart= must exist)."""

    def test_units_verify(self):
        sa = shutil.which("systemd-analyze")
        if not sa:
            self.skipTest("no systemd-analyze")
        with tempfile.TemporaryDirectory(prefix="sai-units-") as tmp:
            prefix = pathlib.Path(tmp) / "p"
            for comp in ("rt", "host"):
                r = subprocess.run([ARGS.cmake, "--install", ARGS.build, "--prefix", str(prefix),
                                    "--component", comp], capture_output=True, text=True, timeout=300)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            units = [str(prefix / "lib/systemd/system" / u) for u in ("sai-rt.service", "sai-host.service")]
            def problems(paths):
                r = subprocess.run([sa, "verify", "--man=no", *paths], capture_output=True,
                                   text=True, timeout=120)
                out = r.stdout + r.stderr
                # The service user exists only once the package is installed (sysusers).
                return [l for l in out.splitlines() if l.strip() and "User=" not in l
                        and "Group=" not in l], r.returncode, out
            bad, rc, out = problems(units)
            self.assertEqual(bad, [], out)
            self.assertEqual(rc, 0, out)
            # The check sees a broken unit (systemd-analyze only warns on bad values).
            broken = pathlib.Path(tmp) / "sai-broken.service"
            broken.write_text(pathlib.Path(units[0]).read_text().replace("Restart=no", "Restart=sometimes"))
            bad, _, out = problems([str(broken)])
            self.assertTrue(any("restart specifier" in l for l in bad), out)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--cmake", default="cmake")
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
