"""NMPC-MP stage cost and clearance over time, the dissertation's Fig. 4.9 (ch. 4.4).

From the planned horizons sai-rt publishes (PlanHorizon on /sai/plan_horizon, docs/protocol.md
"Planned horizon") in a recording of sai-host (.mcap) or `sai-record cat` JSON lines:
  upper panel: the actual stage cost e^T Q e (the first point of each published horizon, i.e.
    the state when that plan was made) over time, and the cost predicted by one horizon (by
    default the first: "from the initial time into the future");
  lower panel: the actual closest distance between the arm's collision capsules and the
    obstacles (the minimum over all capsules; the paper draws one curve per cylinder), the one
    that horizon predicted, and the safety distance TH.
"""
import plotlib

TOPIC = "/sai/plan_horizon"


def add_args(p):
    p.add_argument("recording", help="sai-host recording (.mcap) or `sai-record cat` JSON lines")
    p.add_argument("--arm", help="the arm (default: the first with a horizon)")
    p.add_argument("--predicted", type=int, default=0,
                   help="index of the horizon drawn as the prediction (default 0: the first)")
    p.add_argument("--th", type=float, default=0.02,
                   help="safety distance TH in m drawn in the lower panel (Table 4.2: 0.02)")


def load(path, arm, sai_record=None):
    rows = plotlib.read_topic(path, TOPIC, sai_record)
    hs = [m for _, m in rows if arm is None or m.get("arm") == arm]
    if not hs:
        arms = sorted({m.get("arm", "") for _, m in rows})
        raise plotlib.InputError(
            f"{path}: no {TOPIC} messages" + (f" for arm '{arm}' (arms: {', '.join(arms)})"
                                              if arm and arms else
                                              "; record while sai-rt plans towards a goal"))
    arm = arm or hs[0].get("arm", "")
    hs = [h for h in hs if h.get("arm") == arm]
    out = []
    for k, h in enumerate(hs):
        where = f"{path}: {TOPIC} message {k + 1}"
        pts = h.get("points") or []
        if not pts:
            raise plotlib.InputError(f"{where}: no points")
        stamp = plotlib.number(h.get("stamp_ns", 0), where + ": stamp_ns")
        clear = bool(h.get("has_clearance", False))
        ts, cost, cl = [], [], []
        for i, p in enumerate(pts):
            w = f"{where}: points[{i}]"
            ts.append(plotlib.number(p.get("t_s", 0), w + ".t_s"))
            cost.append(plotlib.number(p.get("stage_cost", 0), w + ".stage_cost"))
            cl.append(plotlib.number(p.get("clearance", 0), w + ".clearance") if clear else None)
        out.append({"stamp_ns": stamp, "t": ts, "cost": cost, "clearance": cl, "has_clearance": clear})
    out.sort(key=lambda h: h["stamp_ns"])
    return arm, out


def plot(args, size):
    arm, hs = load(args.recording, args.arm, args.sai_record)
    if not 0 <= args.predicted < len(hs):
        raise plotlib.InputError(f"--predicted {args.predicted}: the recording has {len(hs)} "
                                 f"horizons of arm '{arm}' (0..{len(hs) - 1})")
    if not (args.th >= 0):
        raise plotlib.InputError(f"--th {args.th}: must be >= 0 m")
    t0 = hs[0]["stamp_ns"]
    t = [(h["stamp_ns"] - t0) * 1e-9 for h in hs]
    pred = hs[args.predicted]
    tp = [(pred["stamp_ns"] - t0) * 1e-9 + s for s in pred["t"]]
    plt = plotlib.pyplot()
    fig, ax = plotlib.figure(plt, size, 2, 1, sharex=True)
    top, bottom = ax[0][0], ax[1][0]
    c = plotlib.COLORS
    top.plot(t, [h["cost"][0] for h in hs], color=c["actual"], label="actual stage cost")
    top.plot(tp, pred["cost"], color=c["predicted"], linestyle="--", marker=".",
             label=f"predicted by the horizon at {tp[0]:.2f} s")
    top.set_ylabel("stage cost $e^T Q e$")
    top.set_title(f"NMPC-MP, arm '{arm}': {len(hs)} planned horizons")
    top.legend(loc="upper right")
    with_cl = [(ti, h["clearance"][0]) for ti, h in zip(t, hs) if h["has_clearance"]]
    if with_cl:
        bottom.plot([x for x, _ in with_cl], [y for _, y in with_cl], color=c["actual"],
                    label="actual closest distance (all capsules)")
        if pred["has_clearance"]:
            bottom.plot(tp, pred["clearance"], color=c["predicted"], linestyle="--", marker=".",
                        label="predicted")
        bottom.axhline(args.th, color=c["limit"], linestyle=":", label=f"TH = {args.th:g} m")
        bottom.legend(loc="upper right")
    else:
        bottom.text(0.5, 0.5, "no obstacles in this recording: no clearance",
                    ha="center", va="center", transform=bottom.transAxes)
    bottom.set_ylabel("distance to obstacles (m)")
    bottom.set_xlabel("time since the first horizon (s)")
    fig.tight_layout()
    return fig
