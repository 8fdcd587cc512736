#!/usr/bin/python3
"""PourNet learning curves (docs/pournet.md) from sai-train's log.csv files, as one PNG.

usage: scripts/plot/pournet_curves.py --out curves.png RUN/log.csv[:label] [...]
Panels against environment steps: extrinsic reward per step, pouring error at episode end
(per lesson), success rate (|error| <= 10 g), intrinsic reward and ICM losses.
"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"{path}: {e.strerror}")
    if not rows or "steps" not in rows[0]:
        sys.exit(f"{path}: not a sai-train log.csv (no 'steps' column)")
    return rows


def col(rows, name):
    xs, ys = [], []
    for r in rows:
        if r.get(name, "") != "":
            xs.append(float(r["steps"]))
            ys.append(float(r[name]))
    return xs, ys


def smooth(ys, k=5):
    out = []
    for i in range(len(ys)):
        w = ys[max(0, i - k + 1): i + 1]
        out.append(sum(w) / len(w))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("logs", nargs="+")
    a = ap.parse_args()
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for spec in a.logs:
        path, _, label = spec.partition(":")
        rows = load(path)
        label = label or path
        x, y = col(rows, "extrinsic_reward")
        ax[0][0].plot(x, smooth(y), label=label)
        for lesson in (1, 2, 3):
            x, y = col(rows, f"error_lesson{lesson}_g")
            if x:
                ax[0][1].plot(x, smooth(y), label=f"{label} lesson {lesson}")
        x, y = col(rows, "success_rate")
        ax[1][0].plot(x, smooth(y), label=label)
        x, y = col(rows, "intrinsic_reward")
        ax[1][1].plot(x, smooth(y), label=f"{label} intrinsic reward")
    ax[0][0].set_title("extrinsic reward per step")
    ax[0][1].set_title("|error| at episode end (g)")
    ax[0][1].set_yscale("log")
    ax[1][0].set_title("success rate (|error| <= 10 g)")
    ax[1][1].set_title("intrinsic reward per step (ICM)")
    for r in ax:
        for p in r:
            p.set_xlabel("environment steps")
            p.grid(alpha=0.3)
            if p.lines:
                p.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out + ".tmp.png", dpi=90)
    import os
    os.replace(a.out + ".tmp.png", a.out)


if __name__ == "__main__":
    main()
