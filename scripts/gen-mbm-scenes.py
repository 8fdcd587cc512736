#!/usr/bin/env python3
"""MotionBenchMaker-like cluttered Panda scenes (issue 20 §4): config/scenes/mbm/<family>-<i>.yaml.

Seven families after MotionBenchMaker (Chamzas et al. 2022): table_pick, table_under_pick, box,
cage, bookshelf_small, bookshelf_tall, bookshelf_thin. Each instance jitters the structure's and
the target object's placement (seeded: the same files every run) and adds clutter objects. The
target is a cylinder (r 0.03, h 0.12-0.15); the goal is the Franka Hand's grasp pose on it (top
grasp for table_pick and box, side grasp from -x otherwise) moved back `approach: 0.1` m along
the tool z (a pre-grasp), so a goal is reachable without touching the object; the object is the
goal's allowed contact. Start: the Panda's
home. Re-run to regenerate:  python3 scripts/gen-mbm-scenes.py [--instances 3] [--out DIR]
"""

import argparse
import os
import random
import tempfile

TOP = [0.0, 0.0, 1.0, 0.0]    # w x y z: tool z = -world z, fingers along world y
SIDE = [0.70710678, 0.0, 0.70710678, 0.0]  # tool z = +world x, fingers along world y


def f(x):
    return f"{x:.4f}".rstrip("0").rstrip(".") if abs(x) > 1e-9 else "0"


def box(xyz, size):
    return {"shape": "box", "xyz": xyz, "size": size}


def cyl(xyz, r, h):
    return {"shape": "cylinder", "xyz": xyz, "radius": r, "length": h}


def clutter(rng, n, x_range, y_range, z_top, avoid, obstacles):
    """n small boxes / cylinders standing on a surface at z_top, >= 0.12 m from `avoid` (xy)."""
    placed = 0
    tries = 0
    while placed < n and tries < 200:
        tries += 1
        x, y = rng.uniform(*x_range), rng.uniform(*y_range)
        if any((x - a) ** 2 + (y - b) ** 2 < 0.12 ** 2 for a, b in avoid):
            continue
        h = rng.uniform(0.06, 0.14)
        if rng.random() < 0.5:
            obstacles.append(box([x, y, z_top + h / 2], [rng.uniform(0.04, 0.07), rng.uniform(0.04, 0.07), h]))
        else:
            obstacles.append(cyl([x, y, z_top + h / 2], rng.uniform(0.02, 0.035), h))
        avoid.append((x, y))
        placed += 1


def shelf(obstacles, x0, y0, depth, width, levels, spacing, thick=0.02):
    """Bookshelf open towards -x: boards at z = k * spacing, side walls, back wall."""
    height = (levels - 1) * spacing + thick
    xc = x0 + depth / 2
    for k in range(levels):
        obstacles.append(box([xc, y0, k * spacing], [depth, width, thick]))
    for s in (-1, 1):
        obstacles.append(box([xc, y0 + s * (width / 2 + thick / 2), height / 2], [depth, thick, height]))
    obstacles.append(box([x0 + depth + thick / 2, y0, height / 2], [thick, width + 2 * thick, height]))


def family(name, rng):
    obs = []
    j = lambda a: rng.uniform(-a, a)  # noqa: E731
    if name == "table_pick":
        tx, ty = 0.62 + j(0.03), j(0.05)
        obs.append(box([tx, ty, -0.02], [0.6, 1.0, 0.04]))
        ox, oy, h = 0.5 + j(0.05), j(0.12), 0.15
        obs.append(dict(cyl([ox, oy, h / 2], 0.03, h), target=True))
        clutter(rng, 4, (0.4, 0.8), (-0.35, 0.35), 0.0, [(ox, oy)], obs)
        return obs, [ox, oy, h - 0.03], TOP
    if name == "table_under_pick":
        tx, ty = 0.62 + j(0.03), j(0.05)
        obs.append(box([tx, ty, -0.02], [0.7, 1.0, 0.04]))           # floor plate
        top = 0.33 + j(0.02)
        obs.append(box([tx + 0.05, ty, top], [0.5, 0.8, 0.03]))       # table top above
        for sx in (-1, 1):
            for sy in (-1, 1):
                obs.append(box([tx + 0.05 + sx * 0.23, ty + sy * 0.38, top / 2], [0.03, 0.03, top]))
        ox, oy, h = 0.55 + j(0.04), j(0.1), 0.12
        obs.append(dict(cyl([ox, oy, h / 2], 0.03, h), target=True))
        clutter(rng, 2, (0.62, 0.8), (-0.3, 0.3), 0.0, [(ox, oy)], obs)
        return obs, [ox, oy, h / 2], SIDE
    if name == "box":
        bx, by = 0.55 + j(0.04), j(0.1)
        inner, wall, hw = 0.26, 0.015, 0.15 + j(0.02)
        obs.append(box([bx, by, -0.01], [inner + 2 * wall, inner + 2 * wall, 0.02]))
        for s in (-1, 1):
            obs.append(box([bx + s * (inner + wall) / 2, by, hw / 2], [wall, inner + 2 * wall, hw]))
            obs.append(box([bx, by + s * (inner + wall) / 2, hw / 2], [inner, wall, hw]))
        ox, oy, h = bx + j(0.04), by + j(0.04), 0.12
        obs.append(dict(cyl([ox, oy, h / 2], 0.03, h), target=True))
        return obs, [ox, oy, h - 0.03], TOP
    if name == "cage":
        cx, cy = 0.58 + j(0.03), j(0.08)
        half, height = 0.16, 0.34 + j(0.02)
        obs.append(box([cx, cy, -0.01], [2 * half, 2 * half, 0.02]))
        obs.append(box([cx, cy, height], [2 * half, 2 * half, 0.02]))
        for sx in (-1, 1):
            for sy in (-1, 1):
                obs.append(box([cx + sx * half, cy + sy * half, height / 2], [0.02, 0.02, height]))
        obs.append(box([cx + half, cy, height / 2], [0.02, 2 * half, height]))  # back wall
        ox, oy, h = cx + j(0.04), cy + j(0.05), 0.14
        obs.append(dict(cyl([ox, oy, h / 2], 0.03, h), target=True))
        return obs, [ox, oy, h / 2], SIDE
    spec = {"bookshelf_small": (0.30, 0.7, 3, 0.28, 1),
            "bookshelf_tall": (0.30, 0.7, 5, 0.26, 2),
            "bookshelf_thin": (0.16, 0.7, 4, 0.26, 1)}[name]
    depth, width, levels, spacing, level = spec
    x0, y0 = 0.52 + j(0.03), j(0.1)
    shelf(obs, x0, y0, depth, width, levels, spacing)
    zb = level * spacing + 0.01
    ox, oy, h = x0 + min(0.08, depth / 2), y0 + j(0.15), 0.12
    obs.append(dict(cyl([ox, oy, zb + h / 2], 0.03, h), target=True))
    clutter(rng, 2, (x0 + 0.04, x0 + depth - 0.04), (y0 - width / 2 + 0.05, y0 + width / 2 - 0.05), zb,
            [(ox, oy)], obs)
    return obs, [ox, oy, zb + h / 2], SIDE


FAMILIES = ["table_pick", "table_under_pick", "box", "cage", "bookshelf_small", "bookshelf_tall",
            "bookshelf_thin"]


def write(path, text):
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".mbm-")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--instances", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "config", "scenes", "mbm"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    for fam_i, fam in enumerate(FAMILIES):
        for i in range(a.instances):
            rng = random.Random(1000 * fam_i + i)
            obs, grasp, quat = family(fam, rng)
            if len(obs) > 31:
                raise SystemExit(f"{fam}-{i}: {len(obs)} obstacles (at most 32)")
            lines = [f"# MotionBenchMaker-like '{fam}' instance {i} (scripts/gen-mbm-scenes.py; do not edit).",
                     f"# Target cylinder grasp {[round(v, 4) for v in grasp]}; goal = pre-grasp 0.1 m back along the tool z.",
                     f"name: mbm-{fam}-{i}", f"task: mbm-{fam}", "robot: ../../robots/panda.yaml",
                     "duration_s: 10", "planner_rate_hz: 100", "obstacles:"]
            for k, o in enumerate(obs):
                xyz = ", ".join(f(v) for v in o["xyz"])
                if o["shape"] == "box":
                    size = ", ".join(f(v) for v in o["size"])
                    lines.append(f"  - {{id: {k + 1}, shape: box, xyz: [{xyz}], size: [{size}]}}")
                else:
                    lines.append(f"  - {{id: {k + 1}, shape: cylinder, xyz: [{xyz}], radius: {f(o['radius'])}, "
                                 f"length: {f(o['length'])}}}")
            g = ", ".join(f(v) for v in grasp)
            q = ", ".join(f"{v:.8f}".rstrip("0").rstrip(".") if v else "0" for v in quat)
            lines.append("goals:")
            tid = next(k + 1 for k, o in enumerate(obs) if o.get("target"))
            lines.append(f"  - {{t: 0, xyz: [{g}], quat: [{q}], approach: 0.1, allowed_contacts: [{tid}]}}")
            lines.append("success: {pos_tol: 0.02, ori_tol: 0.1}")
            write(os.path.join(a.out, f"{fam}-{i}.yaml"), "\n".join(lines) + "\n")
    print(f"gen-mbm-scenes: {len(FAMILIES) * a.instances} scenes in {os.path.normpath(a.out)}")


if __name__ == "__main__":
    main()
