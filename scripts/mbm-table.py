#!/usr/bin/env python3
"""The cluttered-family table (issue 20 §4): sai-bench plan on every config/scenes/mbm scene with
the capsule and the sphere collision model, RRT-Connect beside each on the same geometry.

  python3 scripts/mbm-table.py [--bench build/bench/sai-bench] [--instance N] [--json out.json]

Per family (instances pooled): goals reached by NMPC-MP / RRT-Connect, NMPC-MP's normalised path
length and minimum executed clearance over the runs that reached the goal, and why NMPC-MP
failed (sai-bench's failure kinds, summed over plan steps). One closed-loop run and one
RRT-Connect plan per scene and model (`--repeats 1`).
"""

import argparse
import collections
import glob
import json
import os
import subprocess
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))


def run(bench, scene, model):
    cmd = [bench, "plan", "--scene", scene, "--json", "--collision-model", model,
           "--compare", "rrtconnect", "--repeats", "1"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"mbm-table: {' '.join(cmd)}: exit {p.returncode}: {p.stderr.strip()}")
    return json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "plan", "sai-bench"))
    ap.add_argument("--json", help="also write every run's JSON here")
    ap.add_argument("--instance", type=int, help="only instance N of each family (default: all)")
    a = ap.parse_args()
    pattern = "*.yaml" if a.instance is None else f"*-{a.instance}.yaml"
    scenes = sorted(glob.glob(os.path.join(ROOT, "config", "scenes", "mbm", pattern)))
    if not scenes:
        sys.exit("mbm-table: no scenes in config/scenes/mbm (python3 scripts/gen-mbm-scenes.py)")
    rows = collections.OrderedDict()
    everything = []
    for sc in scenes:
        fam = os.path.basename(sc).rsplit("-", 1)[0]
        for model in ("capsules", "spheres"):
            j = run(a.bench, sc, model)
            everything.append({"scene": os.path.basename(sc), "model": model, "result": j})
            r = rows.setdefault((fam, model), {"n": 0, "ok": 0, "rrt_ok": 0.0, "path": [], "clear": [],
                                               "fail": collections.Counter(), "neg": 0})
            r["n"] += 1
            reached = j["success_rate"] >= 1.0
            r["ok"] += int(reached)
            r["rrt_ok"] += j["rrtconnect"]["success_rate"]
            if reached:
                r["path"].append(j["path_length_normalized"])
            r["clear"].append(j["min_clearance_m"])
            r["neg"] += int(j["min_clearance_m"] < 0)
            for k, v in j.get("failures", {}).items():
                r["fail"][k] += v
            print(f"{os.path.basename(sc):28s} {model:8s} reached {int(reached)} rrt {j['rrtconnect']['success_rate']:.2f} "
                  f"clearance {j['min_clearance_m']:.4f} failures {dict((k, v) for k, v in j.get('failures', {}).items() if v)}",
                  file=sys.stderr, flush=True)
    print("| family | model | NMPC-MP reached | RRT-Connect reached | path length (norm., reached) | min clearance (m) | clearance < 0 | NMPC-MP failed steps by kind |")
    print("|---|---|---|---|---|---|---|---|")
    for (fam, model), r in rows.items():
        path = f"{sum(r['path']) / len(r['path']):.2f}" if r["path"] else "-"
        fails = ", ".join(f"{k} {v}" for k, v in r["fail"].most_common() if v) or "-"
        print(f"| {fam} | {model} | {r['ok']}/{r['n']} | {r['rrt_ok']:.1f}/{r['n']} | {path} | "
              f"{min(r['clear']):.4f} | {r['neg']} | {fails} |")
    tot = collections.Counter()
    for (fam, model), r in rows.items():
        tot[(model, "n")] += r["n"]
        tot[(model, "ok")] += r["ok"]
        tot[(model, "rrt")] += r["rrt_ok"]
    for model in ("capsules", "spheres"):
        print(f"| all | {model} | {tot[(model, 'ok')]}/{tot[(model, 'n')]} | {tot[(model, 'rrt')]:.1f}/{tot[(model, 'n')]} | | | | |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(everything, f, indent=1)


if __name__ == "__main__":
    main()
