"""Poured mass against time, one curve per controller (docs/pouring.md).

Inputs, each INPUT[:label]:
  *.csv    `sai-sim pour --out FILE.csv` (t_s, receiver_g, measured_receiver_g, ...): the
           receiver's mass (true, solid; as its scale measures it, dashed); label default: the
           file's stem; or `sai-train eval --controller C --trace FILE.csv` (pour, liquid,
           target_g, t_s, measured_g, ...): the weighed mass of each pour (give the controller as
           the label), its target dotted;
  *.mcap   a sai-host recording with the pour task's PourStatus (/sai/pour_status), or the JSON
  other    lines of `sai-record cat` of one: measured_g against elapsed_s per pour (pour_id),
           labelled with its controller (and liquid), its target as a dotted line.
"""
import csv
import os

import plotlib

TOPIC = "/sai/pour_status"


def add_args(p):
    p.add_argument("inputs", nargs="+", metavar="INPUT[:label]",
                   help="sai-sim pour --out CSV, or a recording (.mcap / sai-record cat lines)")


def split_label(arg):
    if ":" in arg and not os.path.exists(arg):
        path, label = arg.rsplit(":", 1)
        return path, label
    return arg, None


def from_csv(path, label):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise plotlib.InputError(f"{path}: {e.strerror}")
    if rows and {"pour", "t_s", "measured_g", "target_g"} <= set(rows[0]):
        return from_trace(path, rows, label)
    if not rows or "t_s" not in rows[0] or "receiver_g" not in rows[0]:
        raise plotlib.InputError(f"{path}: not a sai-sim pour --out CSV (no t_s, receiver_g "
                                 "columns) nor a sai-train eval --trace CSV (no pour, t_s, "
                                 "measured_g, target_g)")
    t, g, m = [], [], []
    for i, r in enumerate(rows, 2):
        t.append(plotlib.number(r["t_s"], f"{path}: line {i}: t_s"))
        g.append(plotlib.number(r["receiver_g"], f"{path}: line {i}: receiver_g"))
        if r.get("measured_receiver_g", "") != "":
            m.append(plotlib.number(r["measured_receiver_g"], f"{path}: line {i}: "
                                    "measured_receiver_g"))
    name = label or os.path.splitext(os.path.basename(path))[0]
    series = [{"label": f"{name} (true)", "t": t, "g": g, "style": "-", "group": name}]
    if len(m) == len(t):
        series.append({"label": f"{name} (scale)", "t": t, "g": m, "style": "--", "group": name})
    return series, []


def from_trace(path, rows, label):
    name = label or os.path.splitext(os.path.basename(path))[0]
    pours = {}
    for i, r in enumerate(rows, 2):
        p = pours.setdefault(r["pour"], {"t": [], "g": [], "liquid": r.get("liquid", ""),
                                         "target": plotlib.number(r["target_g"], f"{path}: line "
                                                                  f"{i}: target_g")})
        p["t"].append(plotlib.number(r["t_s"], f"{path}: line {i}: t_s"))
        p["g"].append(plotlib.number(r["measured_g"], f"{path}: line {i}: measured_g"))
    series, targets = [], []
    for pid, p in pours.items():
        lbl = f"{name} {p['liquid']} {p['target']:g} g" + (f" (pour {pid})" if len(pours) > 1
                                                            else "")
        series.append({"label": lbl, "t": p["t"], "g": p["g"], "style": "-", "group": lbl})
        targets.append((p["target"], lbl))
    return series, targets


def from_recording(path, label, sai_record):
    rows = plotlib.read_topic(path, TOPIC, sai_record)
    if not rows:
        raise plotlib.InputError(f"{path}: no {TOPIC} messages (record while a pour task runs: "
                                 "saictl pour ...)")
    pours = {}
    for k, (_, m) in enumerate(rows):
        w = f"{path}: {TOPIC} message {k + 1}"
        pid = str(m.get("pour_id", "0"))
        p = pours.setdefault(pid, {"t": [], "g": [], "controller": m.get("controller", ""),
                                   "liquid": m.get("liquid", ""), "target": None})
        p["t"].append(plotlib.number(m.get("elapsed_s", 0), w + ": elapsed_s"))
        p["g"].append(plotlib.number(m.get("measured_g", 0), w + ": measured_g"))
        if "target_g" in m:
            p["target"] = plotlib.number(m["target_g"], w + ": target_g")
    series, targets = [], []
    for pid, p in pours.items():
        name = label or " ".join(x for x in (p["controller"] or "controller?", p["liquid"]) if x)
        if len(pours) > 1:
            name += f" (pour {pid})"
        series.append({"label": name, "t": p["t"], "g": p["g"], "style": "-", "group": name})
        if p["target"] is not None:
            targets.append((p["target"], name))
    return series, targets


def plot(args, size):
    series, targets = [], []
    for arg in args.inputs:
        path, label = split_label(arg)
        s, tg = (from_csv(path, label) if path.endswith(".csv")
                 else from_recording(path, label, args.sai_record))
        series += s
        targets += tg
    plt = plotlib.pyplot()
    fig, ax = plotlib.figure(plt, size)
    a = ax[0][0]
    colors = {}
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for s in series:
        col = colors.setdefault(s["group"], cycle[len(colors) % len(cycle)])
        a.plot(s["t"], s["g"], linestyle=s["style"], color=col, label=s["label"])
    for g, name in targets:
        col = colors.get(name, "gray")
        a.axhline(g, color=col, linestyle=":", linewidth=1, label=f"target {g:g} g ({name})")
    a.set_xlabel("time (s)")
    a.set_ylabel("poured mass (g)")
    a.set_title("Poured mass against time per controller")
    a.legend(loc="best")
    fig.tight_layout()
    return fig
