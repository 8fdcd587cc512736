#!/usr/bin/python3
"""scripts/plot/sai_plot.py (issue 19 §4, scripts/plot/README.md): each plot from a small
generated input comes out as a non-empty PNG of exactly the requested (or default) pixel size;
broken inputs name the file and the field (exit 1), bad options exit 2.

    test_plots.py
"""
import contextlib
import io
import json
import pathlib
import struct
import subprocess
import sys
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PLOT = ROOT / "scripts" / "plot" / "sai_plot.py"
PY = "/usr/bin/python3"
sys.path.insert(0, str(ROOT / "tests" / "latency"))
sys.path.insert(0, str(PLOT.parent))
from test_latency import condition_dir  # noqa: E402  (the latency report's synthetic inputs)
import sai_plot  # noqa: E402


class Result:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def run(*args):
    """sai_plot.py ARGS in this process (matplotlib is imported once: the test stays short)."""
    out, err = io.StringIO(), io.StringIO()
    code = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = sai_plot.main([str(a) for a in args]) or 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
    return Result(code, out.getvalue(), err.getvalue())


def run_process(*args):
    return subprocess.run([PY, str(PLOT), *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def png_size(path):
    data = pathlib.Path(path).read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        raise AssertionError(f"{path}: not a PNG")
    return struct.unpack(">II", data[16:24]) + (len(data),)


def cat_line(topic, t_ns, msg):
    # What `sai-record cat` prints: 64-bit integers as strings, defaults left out.
    return json.dumps({"topic": topic, "sequence": 1, "log_time_ns": str(t_ns),
                       "publish_time_ns": str(t_ns), "message": msg})


def horizons(path, n=30, arm="right", clearance=True):
    lines = [cat_line("/sai/robot_state", 1, {"robot": "jaco2"})]
    for k in range(n):
        pts = []
        for i in range(11):
            c = max(0.0, 1.0 - 0.03 * (k + 2 * i))
            p = {"t_s": 0.1 * i, "position": [0.1 * i] * 7, "ee": {"x": 0.3, "y": 0.01 * i,
                                                                    "z": 0.5},
                 "stage_cost": c}
            if clearance:
                p["clearance"] = 0.05 + 0.01 * abs(5 - i) + 0.002 * k
            pts.append(p)
        msg = {"arm": arm, "planner": "nmpc", "stamp_ns": str(10**9 + k * 10**8),
               "points": pts, "horizon_steps": 20, "cost": 3.0}
        if clearance:
            msg["has_clearance"] = True
            msg["min_clearance"] = 0.05
        lines.append(cat_line("/sai/plan_horizon", k, msg))
    lines.append(cat_line("/sai/plan_horizon", 99, {"arm": "left", "points": [{"t_s": 0}],
                                                    "stamp_ns": "5"}))
    pathlib.Path(path).write_text("\n".join(lines) + "\n")
    return path


def traces(path):
    import math
    out = []
    for mode in ("none", "standard", "skill_cpd"):
        op = [[10 * math.cos(a / 10), 10 * math.sin(a / 10)] for a in range(60)]
        output = [p[:] for p in op]
        for i in range(25, 35):
            output[i] = None if mode == "none" else [op[i][0] + 1, op[i][1]]
        out.append({"skill": "C", "mode": mode, "recognised": "C", "dropout_start": 25,
                    "dropout_end": 35, "operator": op, "output": output,
                    "skill_reproduction": [[p[0] * 1.1, p[1] * 1.1] for p in op],
                    "registered": [] if mode == "none" else [[p[0] + 0.5, p[1]] for p in op]})
    pathlib.Path(path).write_text(json.dumps({"traces": out}))
    return path


def pour_csv(path):
    rows = ["t_s,tilt_deg,source_g,receiver_g,spilled_g,measured_receiver_g"]
    for i in range(50):
        g = min(100.0, 3.0 * i)
        rows.append(f"{0.1 * i},{i},{250 - g},{g},0,{g + 0.5}")
    pathlib.Path(path).write_text("\n".join(rows) + "\n")
    return path


def eval_trace(path):
    rows = ["pour,liquid,container,target_g,t_s,tilt_rad,omega_cmd,measured_g,receiver_g,"
            "in_flight_g,spilled_g,source_g,done"]
    for pour, target in ((0, 50), (1, 100)):
        for i in range(30):
            g = min(target, 4.0 * i)
            rows.append(f"{pour},water,cup,{target},{0.05 * i},0.5,0.1,{g},{g},0,0,{200 - g},0")
    pathlib.Path(path).write_text("\n".join(rows) + "\n")
    return path


def pour_status(path):
    lines = []
    for pid, ctl in ((1, "pd"), (2, "policy")):
        for i in range(40):
            lines.append(cat_line("/sai/pour_status", i, {
                "pour_id": str(pid), "arm": "right", "phase": "pour", "active": True,
                "measured_g": min(100.0, (2.5 + pid) * i), "target_g": 100.0,
                "controller": ctl, "liquid": "water", "elapsed_s": 0.1 * i}))
    pathlib.Path(path).write_text("\n".join(lines) + "\n")
    return path


class Plots(unittest.TestCase):
    def setUp(self):
        self._t = tempfile.TemporaryDirectory()
        self.d = pathlib.Path(self._t.name)

    def tearDown(self):
        self._t.cleanup()

    def assertPng(self, p, proc, w, h):
        self.assertEqual(proc.returncode, 0, proc.stderr)
        pw, ph, n = png_size(p)
        self.assertEqual((pw, ph), (w, h), p)
        self.assertGreater(n, 5000, f"{p}: {n} bytes: empty plot?")

    def test_nmpc_stage_cost_and_clearance(self):
        src = horizons(self.d / "h.jsonl")
        out = self.d / "nmpc.png"
        self.assertPng(out, run("nmpc", src, "--out", out), 1000, 700)
        self.assertPng(out, run("nmpc", src, "--out", out, "--size", "800x500", "--predicted",
                                "3"), 800, 500)
        # Without obstacles the clearance panel says so, still a plot.
        bare = horizons(self.d / "bare.jsonl", clearance=False)
        self.assertPng(out, run("nmpc", bare, "--out", out), 1000, 700)

    def test_nmpc_errors_name_the_file_and_field(self):
        src = horizons(self.d / "h.jsonl")
        p = run("nmpc", src, "--out", self.d / "x.png", "--arm", "middle")
        self.assertEqual(p.returncode, 1)
        self.assertIn("arm 'middle' (arms: left, right)", p.stderr)
        text = src.read_text().replace('"stage_cost": 1.0', '"stage_cost": "abc"', 1)
        bad = self.d / "bad.jsonl"
        bad.write_text(text)
        p = run("nmpc", bad, "--out", self.d / "x.png")
        self.assertEqual(p.returncode, 1)
        self.assertIn("bad.jsonl: /sai/plan_horizon message 1: points[0].stage_cost", p.stderr)
        (self.d / "junk.jsonl").write_text("{not json\n")
        p = run("nmpc", self.d / "junk.jsonl", "--out", self.d / "x.png")
        self.assertEqual(p.returncode, 1)
        self.assertIn("junk.jsonl: line 1: not JSON", p.stderr)
        p = run("nmpc", self.d / "missing.mcap", "--out", self.d / "x.png")
        self.assertEqual(p.returncode, 1)
        self.assertIn("missing.mcap: no such file", p.stderr)
        p = run("nmpc", src, "--out", self.d / "x.png", "--predicted", "30")
        self.assertIn("--predicted 30: the recording has 30 horizons", p.stderr)
        self.assertFalse((self.d / "x.png").exists())
        # Bad options: usage errors.
        self.assertEqual(run("nmpc", src, "--out", self.d / "x.png", "--size", "big").returncode, 2)
        self.assertEqual(run("nmpc", src, "--out", self.d / "x.png", "--frob").returncode, 2)
        self.assertEqual(run("frob").returncode, 2)
        # The command line itself (a process: exit codes as a shell sees them).
        self.assertEqual(run_process("nmpc", src, "--out", self.d / "x.png", "--arm",
                                     "middle").returncode, 1)

    def test_skill_reproduction_vs_operator(self):
        src = traces(self.d / "t.json")
        out = self.d / "skill.png"
        self.assertPng(out, run("skill", src, "--out", out), 1500, 550)
        p = run("skill", src, "--out", out, "--skill", "Z")
        self.assertEqual(p.returncode, 1)
        self.assertIn("no trajectory of skill 'Z' (have: C)", p.stderr)

    def test_pour_mass_per_controller_from_csv_and_recording(self):
        out = self.d / "pour.png"
        self.assertPng(out, run("pour", f"{pour_csv(self.d / 'scripted.csv')}:scripted tilt",
                                pour_status(self.d / "pours.jsonl"), "--out", out), 1000, 600)
        self.assertPng(out, run("pour", f"{eval_trace(self.d / 'pd.csv')}:pd", "--out", out),
                       1000, 600)
        (self.d / "wrong.csv").write_text("a,b\n1,2\n")
        p = run("pour", self.d / "wrong.csv", "--out", out)
        self.assertEqual(p.returncode, 1)
        self.assertIn("wrong.csv: not a sai-sim pour --out CSV", p.stderr)
        p = run("pour", horizons(self.d / "h.jsonl"), "--out", out)
        self.assertIn("no /sai/pour_status messages", p.stderr)

    def test_latency_histograms_through_the_same_entry_point(self):
        condition_dir(self.d, "idle")
        p = run("latency", self.d)
        self.assertEqual(p.returncode, 0, p.stderr)
        for key in ("servo_wakeup", "servo_exec", "plan_time", "end_to_end"):
            w, h, n = png_size(self.d / f"latency-{key}.png")
            self.assertEqual((w, h), (420, 360), key)  # one 4.2 x 3.6 in panel at 100 dpi
            self.assertGreater(n, 5000)


if __name__ == "__main__":
    unittest.main(verbosity=2)
