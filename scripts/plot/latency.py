#!/usr/bin/python3
"""Summary and histograms of one scripts/latency.sh run (docs/deployment.md "Latency").

    scripts/plot/latency.py OUT_DIR

OUT_DIR holds one folder per condition (idle, cpu, io, net), each with the raw files latency.sh
wrote: servo.json (sai-rt --histograms of the servo + planner run), e2e.json (sai-rt --histograms
of the run behind sai-host), bench.json (saictl bench --json), cyclictest.txt (cyclictest -q -h)
and condition.json. Writes OUT_DIR/latency.json and OUT_DIR/latency-<metric>.png (both atomically:
a temporary file beside the target, then a rename) and prints the table with the p99 ratios.

Percentiles are the nearest rank on 1 us bins, reported as the bin's upper edge and clamped to the
exact maximum: the definition of shared/realtime/latency_histogram.hpp, applied to cyclictest's
histogram too, so every figure of the table is comparable.
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plotlib  # noqa: E402  (the style and atomic output every sai plot shares)

METRICS = [  # (key, label)
    ("servo_wakeup", "servo wake-up latency"),
    ("servo_exec", "servo execution time"),
    ("plan_time", "planner step time"),
    ("end_to_end", "end-to-end sample -> applied"),
    ("cyclictest", "cyclictest wake-up latency"),
]
CONDITIONS = ["idle", "cpu", "io", "net"]


class InputError(Exception):
    pass


def fail(msg):
    print(f"latency.py: {msg}", file=sys.stderr)
    sys.exit(1)


def load_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: missing (did that phase of latency.sh run?)")
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not valid JSON ({e})")


def summarise(bins, count, overflow, max_us, mean_us, min_us):
    """bins: {bin_index: count}; the nearest-rank percentiles of LatencyHistogram."""
    def pct(p):
        if count == 0:
            return 0.0
        rank = max(1, math.ceil(p / 100.0 * count))
        acc = 0
        for i in sorted(bins):
            acc += bins[i]
            if acc >= rank:
                return min(float(i + 1), max_us)
        return max_us  # the rank is in the overflow bin

    return {"count": count, "overflow": overflow, "min_us": min_us, "p50_us": pct(50),
            "p99_us": pct(99), "p999_us": pct(99.9), "max_us": max_us, "mean_us": mean_us}


def from_sai_rt(path, name):
    doc = load_json(path)
    hs = doc.get("histograms")
    if not isinstance(hs, dict):
        raise InputError(f"{path}: no 'histograms' object")
    keys = [k for k in hs if k == name or k.startswith(name + "/")]
    if not keys:
        raise InputError(f"{path}: no histogram '{name}' (has: {', '.join(sorted(hs)) or 'none'})")
    # Several arms' planners: their step times pooled (same 1 us bins).
    bins, count, overflow, total, mx, mn = {}, 0, 0, 0.0, 0.0, None
    for k in keys:
        h = hs[k]
        for field in ("bins", "count", "overflow", "max_us", "mean_us", "min_us"):
            if field not in h:
                raise InputError(f"{path}: histogram '{k}' has no field '{field}'")
        for i, c in h["bins"]:
            bins[int(i)] = bins.get(int(i), 0) + int(c)
        count += int(h["count"])
        overflow += int(h["overflow"])
        total += float(h["mean_us"]) * int(h["count"])
        mx = max(mx, float(h["max_us"]))
        if int(h["count"]) > 0:
            mn = float(h["min_us"]) if mn is None else min(mn, float(h["min_us"]))
    s = summarise(bins, count, overflow, mx, total / count if count else 0.0, mn or 0.0)
    return s, bins


def from_cyclictest(path):
    bins, mx, mn, avg, overflow = {}, None, None, None, 0
    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except FileNotFoundError:
        raise InputError(f"{path}: missing (did cyclictest run?)")
    for line in lines:
        if line.startswith("#"):
            field, _, value = line[1:].partition(":")
            value = value.split()
            if not value:
                continue
            if field.strip() == "Max Latencies":
                mx = float(value[0])
            elif field.strip() == "Min Latencies":
                mn = float(value[0])
            elif field.strip() == "Avg Latencies":
                avg = float(value[0])
            elif field.strip() == "Histogram Overflows":
                overflow = int(value[0])
            continue
        parts = line.split()
        if len(parts) >= 2 and parts[0].isdigit():
            c = int(parts[1])
            if c:
                bins[int(parts[0])] = c
    if mx is None:
        raise InputError(f"{path}: no '# Max Latencies' line: not a cyclictest -h histogram")
    count = sum(bins.values()) + overflow
    return summarise(bins, count, overflow, mx, avg or 0.0, mn or 0.0), bins


def atomic_write(path, write):
    plotlib.atomic_write(path, write)


def plot(out_dir, key, label, panels):
    """panels: [(title, {series: (summary, bins)})]; one log-log histogram per panel, the 1 us
    bins merged into 10 bins per decade so sparse tails stay visible."""
    import numpy as np
    plt = plotlib.pyplot()

    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False,
                             sharey=True)
    hi = 10.0
    for _, series in panels:
        for summary, bins in series.values():
            if bins:
                hi = max(hi, max(bins) + 1.0, summary["max_us"])
    edges = np.logspace(0, math.log10(hi * 1.5), int(10 * math.log10(hi * 1.5)) + 2)
    for ax, (title, series) in zip(axes[0], panels):
        for name, (summary, bins) in series.items():
            if not bins:
                continue
            xs = np.array(sorted(bins), dtype=float) + 0.5  # bin centres (bin 0 -> 0.5 us)
            ws = np.array([bins[int(x)] for x in xs - 0.5], dtype=float) / max(summary["count"], 1)
            ax.hist(np.clip(xs, 1.0, None), bins=edges, weights=ws, histtype="step", linewidth=1.3,
                    label=f"{name} (p99 {summary['p99_us']:.0f} us)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("us")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("fraction of samples")
    fig.suptitle(label, fontsize=11)
    fig.tight_layout()
    target = os.path.join(out_dir, f"latency-{key}.png")
    plotlib.save_png(fig, target)
    return target


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0] in ("-h", "--help"):
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        sys.exit(2)
    out = argv[0]
    conds = [c for c in CONDITIONS if os.path.isdir(os.path.join(out, c))]
    if not conds:
        fail(f"{out}: no condition folder ({', '.join(CONDITIONS)}): run scripts/latency.sh")
    summary = {"conditions": {}, "definition": "nearest rank on 1 us bins, upper bin edge, "
               "clamped to the exact max (shared/realtime/latency_histogram.hpp)"}
    raw = {}
    try:
        for c in conds:
            d = os.path.join(out, c)
            meta = load_json(os.path.join(d, "condition.json"))
            m, b = {}, {}
            m["servo_wakeup"], b["servo_wakeup"] = from_sai_rt(os.path.join(d, "servo.json"),
                                                               "servo_wakeup")
            m["servo_exec"], b["servo_exec"] = from_sai_rt(os.path.join(d, "servo.json"),
                                                           "servo_exec")
            m["plan_time"], b["plan_time"] = from_sai_rt(os.path.join(d, "servo.json"), "plan_time")
            m["end_to_end"], b["end_to_end"] = from_sai_rt(os.path.join(d, "e2e.json"),
                                                           "end_to_end")
            m["cyclictest"], b["cyclictest"] = from_cyclictest(os.path.join(d, "cyclictest.txt"))
            bench = load_json(os.path.join(d, "bench.json"))
            cyc99 = m["cyclictest"]["p99_us"]
            ratios = {k: (m[k]["p99_us"] / cyc99 if cyc99 > 0 else None)
                      for k, _ in METRICS if k != "cyclictest"}
            servo_meta = load_json(os.path.join(d, "servo.json")).get("meta", {})
            summary["conditions"][c] = {
                "load": meta.get("load"), "metrics": m, "p99_ratio_to_cyclictest": ratios,
                "saictl_bench": {k: bench.get(k) for k in ("sent", "latency_n", "latency_p50_us",
                                                            "latency_p99_us", "latency_max_us",
                                                            "late_sends", "rt_seq_gaps")},
                "sai_rt": servo_meta, "loadavg_before": meta.get("loadavg_before")}
            raw[c] = b
    except InputError as e:
        fail(str(e))
    first = load_json(os.path.join(out, conds[0], "condition.json"))
    summary["duration_s"] = first.get("duration_s")
    summary["machine"] = first.get("machine")
    if "idle" in summary["conditions"] and len(conds) > 1:
        idle = summary["conditions"]["idle"]["metrics"]
        summary["p99_ratio_to_idle"] = {
            c: {k: (summary["conditions"][c]["metrics"][k]["p99_us"] / idle[k]["p99_us"]
                    if idle[k]["p99_us"] > 0 else None) for k, _ in METRICS}
            for c in conds if c != "idle"}
    pngs = []
    for key, label in METRICS:
        if key == "cyclictest":
            continue
        if key == "servo_wakeup":  # beside cyclictest, the like-for-like comparison
            panels = [(c, {"sai-rt servo": (summary["conditions"][c]["metrics"][key], raw[c][key]),
                           "cyclictest": (summary["conditions"][c]["metrics"]["cyclictest"],
                                          raw[c]["cyclictest"])}) for c in conds]
        else:
            panels = [("idle and loaded", {c: (summary["conditions"][c]["metrics"][key],
                                               raw[c][key]) for c in conds})]
        pngs.append(os.path.basename(plot(out, key, label, panels)))
    summary["png"] = pngs
    target = os.path.join(out, "latency.json")
    atomic_write(target, lambda tmp: open(tmp, "w", encoding="utf-8").write(
        json.dumps(summary, indent=1) + "\n"))

    print(f"{'condition':<9} {'figure':<30} {'n':>8} {'p50':>7} {'p99':>7} {'p99.9':>7} "
          f"{'max':>8}  p99/cyclictest p99")
    for c in conds:
        cs = summary["conditions"][c]
        for key, label in METRICS:
            s = cs["metrics"][key]
            r = cs["p99_ratio_to_cyclictest"].get(key)
            rs = "" if key == "cyclictest" else (f"{r:.2f}" if r is not None else "n/a")
            print(f"{c:<9} {label:<30} {s['count']:>8} {s['p50_us']:>7.0f} {s['p99_us']:>7.0f} "
                  f"{s['p999_us']:>7.0f} {s['max_us']:>8.0f}  {rs}")
    for c, rs in summary.get("p99_ratio_to_idle", {}).items():
        print(f"p99 {c} / p99 idle: " + ", ".join(
            f"{key} {rs[key]:.2f}" if rs[key] is not None else f"{key} n/a" for key, _ in METRICS))
    print(f"(all in us; {target}, {', '.join(pngs)})")
    return 0


if __name__ == "__main__":
    main()
