"""Skill-CPD reproduction vs the operator, the dissertation's Fig. 5.5 (ch. 5.4).

From `sai-skills eval ... --trajectories FILE.json` (the untransformed operator trajectories with
the fixed dropout, every mode): one panel per mode (none = direct teleoperation, standard,
skill_cpd) for one operator trajectory: the learned skill (its LQT reproduction from the
operator's start, dotted green), the operator's own trajectory (ground truth, blue), the system's
output (purple, the dropout part thicker) and the skill as registered onto the operator at the
switch (dotted yellow).
"""
import json

import plotlib

MODES = ["none", "standard", "skill_cpd"]
TITLES = {"none": "direct teleoperation (no shared autonomy)", "standard": "standard shared autonomy",
          "skill_cpd": "Skill-CPD"}


def add_args(p):
    p.add_argument("trajectories", help="sai-skills eval --trajectories FILE.json")
    p.add_argument("--skill", help="the operator trajectory's skill (default: the first traced)")
    p.add_argument("--index", type=int, default=0,
                   help="which traced trajectory of that skill (default 0)")


def points(rows, where):
    out = []
    for i, r in enumerate(rows or []):
        if r is None:
            out.append(None)
            continue
        if not isinstance(r, list) or len(r) < 2:
            raise plotlib.InputError(f"{where}[{i}]: expected [x, y(, z)]")
        out.append([plotlib.number(v, f"{where}[{i}]") for v in r[:2]])
    return out


def load(path, skill, index):
    try:
        with open(path, encoding="utf-8") as f:
            j = json.load(f)
    except FileNotFoundError:
        raise plotlib.InputError(f"{path}: no such file (sai-skills eval --trajectories writes it)")
    except json.JSONDecodeError as e:
        raise plotlib.InputError(f"{path}: not valid JSON ({e.msg})")
    traces = j.get("traces") if isinstance(j, dict) else None
    if not traces:
        raise plotlib.InputError(f"{path}: no 'traces' (not sai-skills eval --trajectories output)")
    skill = skill or traces[0].get("skill")
    runs = {}
    for k, t in enumerate(traces):
        if t.get("skill") != skill:
            continue
        mode = t.get("mode")
        if mode not in MODES:
            raise plotlib.InputError(f"{path}: traces[{k}].mode '{mode}' is not one of {MODES}")
        runs.setdefault(mode, []).append((k, t))
    if not runs:
        have = sorted({t.get("skill", "") for t in traces})
        raise plotlib.InputError(f"{path}: no trajectory of skill '{skill}' (have: {', '.join(have)})")
    out = {}
    for mode, lst in runs.items():
        if not 0 <= index < len(lst):
            raise plotlib.InputError(f"--index {index}: skill '{skill}' has {len(lst)} traced "
                                     f"trajectories in mode {mode}")
        k, t = lst[index]
        w = f"{path}: traces[{k}]"
        out[mode] = {key: points(t.get(key), f"{w}.{key}")
                     for key in ("operator", "output", "skill_reproduction", "registered")}
        out[mode]["dropout"] = (int(t.get("dropout_start", -1)), int(t.get("dropout_end", -1)))
        out[mode]["recognised"] = t.get("recognised", "")
    return skill, out


def xy(pts):
    return [p[0] if p else float("nan") for p in pts], [p[1] if p else float("nan") for p in pts]


def plot(args, size):
    skill, runs = load(args.trajectories, args.skill, args.index)
    modes = [m for m in MODES if m in runs]
    plt = plotlib.pyplot()
    fig, ax = plotlib.figure(plt, size, 1, len(modes))
    c = plotlib.COLORS
    for a, mode in zip(ax[0], modes):
        r = runs[mode]
        if r["skill_reproduction"]:
            a.plot(*xy(r["skill_reproduction"]), color=c["skill"], linestyle=":", linewidth=2,
                   label=f"learned skill ({r['recognised'] or skill})")
        a.plot(*xy(r["operator"]), color=c["operator"], linewidth=1.5, label="operator (truth)")
        a.plot(*xy(r["output"]), color=c["output"], linewidth=1.2, label="system output")
        s, e = r["dropout"]
        if 0 <= s < e:
            a.plot(*xy(r["output"][s:e]), color=c["output"], linewidth=3.5, alpha=0.6,
                   label=f"output during the dropout ({e - s} steps)")
        if r["registered"]:
            a.plot(*xy(r["registered"]), color=c["registered"], linestyle=":", linewidth=2,
                   label="registered skill")
        a.set_title(TITLES[mode])
        a.set_aspect("equal", adjustable="datalim")
        a.set_xlabel("x (cm)")
        a.legend(loc="best")
    ax[0][0].set_ylabel("y (cm)")
    fig.suptitle(f"Skill-CPD vs the operator: letter {skill}")
    fig.tight_layout()
    return fig
