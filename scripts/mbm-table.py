#!/usr/bin/env python3
"""The cluttered-family table (issue 20 §4): sai-bench plan on every config/scenes/mbm scene with
the capsule and the sphere collision model, RRT-Connect beside each on the same geometry.

  python3 scripts/mbm-table.py [--bench build/bench/plan/sai-bench] [--instance N]
                               [--models capsules,spheres] [--json out.json]

Per family (instances pooled): goals reached by NMPC-MP / RRT-Connect, time to goal (NMPC-MP:
closed-loop seconds from the goal's issue to the first pose within tolerance; RRT-Connect: its
planning time, execution not simulated), normalised path length (means over the reached goals),
minimum clearance (NMPC-MP: executed, sd - TH over the whole run; RRT-Connect: its path), and
why NMPC-MP failed (sai-bench's failure kinds, summed over plan steps). One closed-loop run and
one RRT-Connect plan per scene and model (`--repeats 1`): both are deterministic.
"""

import argparse
import collections
import glob
import json
import os
import subprocess
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))


def run(bench, scene, model, guidance, compare):
    cmd = [bench, "plan", "--scene", scene, "--json", "--collision-model", model,
           "--guidance", guidance, "--repeats", "1"]
    if compare:
        cmd += ["--compare", "rrtconnect"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"mbm-table: {' '.join(cmd)}: exit {p.returncode}: {p.stderr.strip()}")
    return json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "plan", "sai-bench"))
    ap.add_argument("--json", help="also write every run's JSON here")
    ap.add_argument("--instance", type=int, help="only instance N of each family (default: all)")
    ap.add_argument("--models", default="capsules,spheres",
                    help="collision models, comma-separated, run in this order (default: capsules,spheres)")
    ap.add_argument("--guidance", default="off", choices=["on", "off"],
                    help="NMPC-MP's global guidance on a stall (sai-bench --guidance; default off)")
    ap.add_argument("--no-compare", action="store_true",
                    help="NMPC-MP only, no RRT-Connect runs (its columns stay empty)")
    a = ap.parse_args()
    pattern = "*.yaml" if a.instance is None else f"*-{a.instance}.yaml"
    scenes = sorted(glob.glob(os.path.join(ROOT, "config", "scenes", "mbm", pattern)))
    if not scenes:
        sys.exit("mbm-table: no scenes in config/scenes/mbm (python3 scripts/gen-mbm-scenes.py)")
    models = [m for m in a.models.split(",") if m]
    for m in models:
        if m not in ("capsules", "spheres"):
            sys.exit(f"mbm-table: --models: unknown model '{m}' (capsules, spheres)")
    rows = collections.OrderedDict()
    everything = []
    for model, sc in [(m, s) for m in models for s in scenes]:
        fam = os.path.basename(sc).rsplit("-", 1)[0]
        j = run(a.bench, sc, model, a.guidance, not a.no_compare)
        everything.append({"scene": os.path.basename(sc), "model": model, "result": j})
        if a.json:  # after every run (atomically), so a cut-short table keeps what it measured
            with open(a.json + ".tmp", "w") as f:
                json.dump(everything, f, indent=1)
            os.replace(a.json + ".tmp", a.json)
        r = rows.setdefault((fam, model), {"n": 0, "ok": 0, "rrt_ok": 0.0, "path": [], "clear": [],
                                           "fail": collections.Counter(), "neg": 0, "ttg": [],
                                           "rrt_ttg": [], "rrt_path": [], "rrt_clear": []})
        r["n"] += 1
        reached = j["success_rate"] >= 1.0
        r["ok"] += int(reached)
        rr = j.get("rrtconnect", {"success_rate": 0.0})
        r["rrt_ok"] += rr["success_rate"]
        if reached:
            r["path"].append(j["path_length_normalized"])
            r["ttg"].append(j["time_to_goal_s"])
        if rr["success_rate"] > 0:
            r["rrt_ttg"].append(rr["time_to_goal_s"])
            r["rrt_path"].append(rr["path_length_normalized"])
            r["rrt_clear"].append(rr["min_clearance_m"])
        r["clear"].append(j["min_clearance_m"])
        r["neg"] += int(j["min_clearance_m"] < 0)
        for k, v in j.get("failures", {}).items():
            r["fail"][k] += v
        g = j.get("guidance", {})
        print(f"{os.path.basename(sc):28s} {model:8s} reached {int(reached)} rrt {rr['success_rate']:.2f} "
              f"ttg {j['time_to_goal_s']:.2f} path {j['path_length_normalized']:.2f} "
              f"guidance req {g.get('requests', 0)} applied {g.get('paths_applied', 0)} "
              f"clearance {j['min_clearance_m']:.4f} failures {dict((k, v) for k, v in j.get('failures', {}).items() if v)}",
              file=sys.stderr, flush=True)
    def avg(v, fmt):
        return fmt.format(sum(v) / len(v)) if v else "-"

    print("| family | model | NMPC-MP reached | RRT-Connect reached | time to goal s (NMPC / RRT plan) | "
          "path length norm. (NMPC / RRT) | min clearance m (NMPC executed / RRT path) | NMPC clearance < 0 | "
          "NMPC-MP failed steps by kind |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (fam, model), r in rows.items():
        fails = ", ".join(f"{k} {v}" for k, v in r["fail"].most_common() if v) or "-"
        rrt_clear = f"{min(r['rrt_clear']):.4f}" if r["rrt_clear"] else "-"
        print(f"| {fam} | {model} | {r['ok']}/{r['n']} | {r['rrt_ok']:.1f}/{r['n']} | "
              f"{avg(r['ttg'], '{:.2f}')} / {avg(r['rrt_ttg'], '{:.3f}')} | "
              f"{avg(r['path'], '{:.2f}')} / {avg(r['rrt_path'], '{:.2f}')} | "
              f"{min(r['clear']):.4f} / {rrt_clear} | {r['neg']} | {fails} |")
    tot = collections.Counter()
    for (fam, model), r in rows.items():
        tot[(model, "n")] += r["n"]
        tot[(model, "ok")] += r["ok"]
        tot[(model, "rrt")] += r["rrt_ok"]
    for model in models:
        print(f"| all | {model} | {tot[(model, 'ok')]}/{tot[(model, 'n')]} | {tot[(model, 'rrt')]:.1f}/{tot[(model, 'n')]} | | | | | |")


if __name__ == "__main__":
    main()
