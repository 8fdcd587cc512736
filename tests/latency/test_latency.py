#!/usr/bin/python3
"""scripts/latency.sh and scripts/plot/latency.py (issue 18 §4): a short smoke run of the whole
suite (1 s per measurement, idle and under stress-ng --cpu) must produce every figure, the JSON
summary and the PNG histograms; it never asserts on a timing. The report's percentile definition
(the nearest rank of shared/realtime/latency_histogram.hpp) and its errors for broken input are
checked on synthetic files; bad options are usage errors (exit 2).

    test_latency.py --bin BUILD_DIR [Usage Report | Smoke]

Exit 77 (ctest: skipped) when every test that ran was skipped (no SCHED_FIFO here), so ctest
registers the smoke run on its own (tests/CMakeLists.txt).
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "latency.sh"
REPORT = ROOT / "scripts" / "plot" / "latency.py"
PY = "/usr/bin/python3"
BIN = None
METRICS = ["servo_wakeup", "servo_exec", "plan_time", "end_to_end", "cyclictest"]


def run_suite(args, timeout=240):
    env = dict(os.environ, SAI_BUILD_DIR=str(BIN))
    return subprocess.run(["bash", str(SCRIPT), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def can_run_fifo():
    try:
        p = subprocess.run(["cyclictest", "-m", "-p", "90", "-i", "1000", "-l", "2", "-q"],
                           capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return p.returncode == 0


def histogram_file(path, name, bins, maxv):
    count = sum(c for _, c in bins)
    doc = {"meta": {}, "histograms": {name: {
        "bin_us": 1, "range_us": 100000, "bins": bins, "overflow": 0, "count": count,
        "min_us": 0.0, "p50_us": 0.0, "p99_us": 0.0, "p999_us": 0.0, "max_us": maxv,
        "mean_us": 1.0}}}
    path.write_text(json.dumps(doc))


def condition_dir(root, name, cyclic_bins=((3, 99), (40, 1)), cyclic_max=40):
    d = root / name
    d.mkdir(parents=True)
    bins = [[0, 98], [9, 1], [99, 1]]  # 100 samples: p50 1 us, p99 10 us, max 99.5 us
    servo = {"meta": {"fifo": "true"}, "histograms": {}}
    for k in ("servo_wakeup", "servo_exec", "plan_time/right", "plan_time/left"):
        servo["histograms"][k] = {"bin_us": 1, "range_us": 10000, "bins": bins, "overflow": 0,
                                  "count": 100, "min_us": 0.2, "p50_us": 1.0, "p99_us": 10.0,
                                  "p999_us": 99.5, "max_us": 99.5, "mean_us": 1.5}
    (d / "servo.json").write_text(json.dumps(servo))
    histogram_file(d / "e2e.json", "end_to_end", bins, 99.5)
    lines = ["# /dev/cpu_dma_latency set to 0us"]
    lines += [f"{i:06d} {c:06d}" for i, c in cyclic_bins]
    total = sum(c for _, c in cyclic_bins)
    lines += [f"# Total: {total:09d}", "# Min Latencies: 00003", "# Avg Latencies: 00003",
              f"# Max Latencies: {cyclic_max:05d}", "# Histogram Overflows: 00000"]
    (d / "cyclictest.txt").write_text("\n".join(lines) + "\n")
    (d / "bench.json").write_text(json.dumps({"sent": 10, "latency_n": 5, "latency_p50_us": 300,
                                              "latency_p99_us": 900, "latency_max_us": 950}))
    (d / "condition.json").write_text(json.dumps({"condition": name, "load": None,
                                                  "duration_s": 1, "machine": {"cpus": 2}}))
    return d


class Usage(unittest.TestCase):
    def test_bad_options_are_usage_errors(self):
        for args, word in [(["--load", "disk"], "disk"), (["--duration", "0"], "--duration"),
                           (["--duration", "x"], "--duration"), (["--frobnicate"], "--frobnicate"),
                           (["--cpu", "one"], "--cpu")]:
            p = run_suite(args, timeout=60)
            self.assertEqual(p.returncode, 2, f"{args}: {p.stderr}")
            self.assertIn(word, p.stderr, args)


class Report(unittest.TestCase):
    def test_percentiles_are_the_histograms_nearest_rank(self):
        with tempfile.TemporaryDirectory() as t:
            root = pathlib.Path(t)
            condition_dir(root, "idle")
            condition_dir(root, "cpu", cyclic_bins=((3, 98), (19, 1), (60, 1)), cyclic_max=60)
            p = subprocess.run([PY, str(REPORT), str(root)], capture_output=True, text=True,
                               timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            doc = json.loads((root / "latency.json").read_text())
            idle = doc["conditions"]["idle"]["metrics"]
            w = idle["servo_wakeup"]
            self.assertEqual((w["count"], w["p50_us"], w["p99_us"], w["max_us"]),
                             (100, 1.0, 10.0, 99.5))
            # Two planners' step times pooled: 200 samples, same percentiles.
            self.assertEqual(idle["plan_time"]["count"], 200)
            self.assertEqual(idle["plan_time"]["p99_us"], 10.0)
            # cyclictest's histogram under the same rule: p99 is the bin holding rank 99 (3 us,
            # upper edge 4), p99.9 clamped to the exact max.
            self.assertEqual(idle["cyclictest"]["p99_us"], 4.0)
            self.assertEqual(idle["cyclictest"]["p999_us"], 40.0)
            self.assertAlmostEqual(doc["conditions"]["idle"]["p99_ratio_to_cyclictest"]
                                   ["servo_wakeup"], 10.0 / 4.0)
            self.assertEqual(doc["conditions"]["cpu"]["metrics"]["cyclictest"]["p99_us"], 20.0)
            self.assertAlmostEqual(doc["p99_ratio_to_idle"]["cpu"]["cyclictest"], 5.0)
            for png in doc["png"]:
                self.assertEqual((root / png).read_bytes()[:8], b"\x89PNG\r\n\x1a\n", png)
            self.assertIn("p99/cyclictest p99", p.stdout)

    def test_broken_inputs_name_the_file(self):
        with tempfile.TemporaryDirectory() as t:
            root = pathlib.Path(t)
            d = condition_dir(root, "idle")
            (d / "e2e.json").write_text('{"histograms": {')
            p = subprocess.run([PY, str(REPORT), str(root)], capture_output=True, text=True,
                               timeout=120)
            self.assertEqual(p.returncode, 1)
            self.assertIn("e2e.json", p.stderr)
            self.assertIn("not valid JSON", p.stderr)
            condition_dir(root / "b", "idle")
            (root / "b" / "idle" / "cyclictest.txt").write_text("000001 000010\n")
            p = subprocess.run([PY, str(REPORT), str(root / "b")], capture_output=True,
                               text=True, timeout=120)
            self.assertEqual(p.returncode, 1)
            self.assertIn("cyclictest.txt", p.stderr)
            p = subprocess.run([PY, str(REPORT), str(root / "none")], capture_output=True,
                               text=True, timeout=120)
            self.assertEqual(p.returncode, 1)
            self.assertIn("no condition folder", p.stderr)


class Smoke(unittest.TestCase):
    def test_one_second_run_idle_and_cpu_load_produces_every_figure(self):
        for exe in ("rt/sai-rt", "host/sai-host", "tools/saictl"):
            self.assertTrue((BIN / exe).exists(), f"{BIN / exe} not built")
        if not can_run_fifo():
            self.skipTest("cyclictest cannot run SCHED_FIFO 90 here (needs root or CAP_SYS_NICE)")
        with tempfile.TemporaryDirectory() as t:
            out = pathlib.Path(t) / "lat"
            p = run_suite(["--duration", "1", "--load", "cpu", "--no-build", "--out", str(out)])
            self.assertEqual(p.returncode, 0, p.stdout[-3000:] + p.stderr[-3000:])
            doc = json.loads((out / "latency.json").read_text())
            self.assertEqual(sorted(doc["conditions"]), ["cpu", "idle"])
            for c, cs in doc["conditions"].items():
                for m in METRICS:
                    self.assertGreater(cs["metrics"][m]["count"], 0, f"{c} {m}")
                for m in METRICS[:-1]:
                    self.assertIn(m, cs["p99_ratio_to_cyclictest"])
            self.assertIn("cpu", doc["p99_ratio_to_idle"])
            self.assertEqual(len(doc["png"]), 4)
            for png in doc["png"]:
                self.assertEqual((out / png).read_bytes()[:8], b"\x89PNG\r\n\x1a\n", png)
            self.assertIn("p99 cpu / p99 idle", p.stdout)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    args, rest = ap.parse_known_args()
    BIN = pathlib.Path(args.bin).resolve()
    prog = unittest.main(argv=[sys.argv[0], *rest], exit=False, verbosity=2)
    r = prog.result
    if r.wasSuccessful() and r.skipped and len(r.skipped) == r.testsRun:
        sys.exit(77)
    sys.exit(0 if r.wasSuccessful() else 1)
