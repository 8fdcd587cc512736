#!/usr/bin/env python3
"""Per-link sphere sets from a URDF's collision geometry (issue 20 §3).

Covers every <collision> of the links link_0 .. link_N (the frames of sai's generated URDFs,
shared/robot/robot_model.cpp urdf_text) with spheres and writes them, in the link frames, to a
YAML file that a robot YAML names with `spheres: <file>` (selected by `collision_model: spheres`):
  * <sphere>: itself (exact);
  * <cylinder radius R length L>: n = ceil(L / (spacing * R)) spheres on the axis at the centres
    of n equal slabs, radius sqrt(R^2 + (L / 2n)^2) (each covers its slab: the set covers the
    cylinder, at most (sqrt(1 + spacing^2 / 4) - 1) R larger);
  * <box size>: a grid of cells no longer than box_cell * (smallest edge) per axis, one sphere
    per cell with the cell's circumscribed radius (covers the box).
So the sphere set always contains the URDF's collision geometry (conservative). The command line
is written into the output's header; rerun it after changing the URDF (the file is replaced
atomically). Usage:
  python3 scripts/gen-spheres.py config/robots/urdf/panda.urdf config/robots/panda-spheres.yaml
"""

import argparse
import math
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET


def fail(msg):
    sys.exit(f"gen-spheres: {msg}")


def floats(text, n, what):
    try:
        v = [float(x) for x in (text or "").split()]
    except ValueError:
        fail(f"{what}: not numbers: '{text}'")
    if len(v) != n or not all(math.isfinite(x) for x in v):
        fail(f"{what}: expected {n} finite numbers, got '{text}'")
    return v


def rpy_matrix(r, p, y):
    # URDF: fixed-axis roll (x), pitch (y), yaw (z): R = Rz(y) Ry(p) Rx(r).
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def apply(rot, xyz, local):
    return [xyz[i] + sum(rot[i][j] * local[j] for j in range(3)) for i in range(3)]


def cover(geom, rot, xyz, spacing, box_cell, what):
    out = []
    sphere = geom.find("sphere")
    cyl = geom.find("cylinder")
    box = geom.find("box")
    if sphere is not None:
        r = floats(sphere.get("radius"), 1, what + " sphere radius")[0]
        out.append((xyz, r))
    elif cyl is not None:
        radius = floats(cyl.get("radius"), 1, what + " cylinder radius")[0]
        length = floats(cyl.get("length"), 1, what + " cylinder length")[0]
        if radius <= 0 or length <= 0:
            fail(f"{what}: cylinder radius and length must be > 0")
        n = max(1, math.ceil(length / (spacing * radius) - 1e-9))
        s = length / n
        r = math.hypot(radius, 0.5 * s)
        for i in range(n):
            out.append((apply(rot, xyz, [0.0, 0.0, -0.5 * length + (i + 0.5) * s]), r))
    elif box is not None:
        size = floats(box.get("size"), 3, what + " box size")
        if min(size) <= 0:
            fail(f"{what}: box edges must be > 0")
        cell_max = box_cell * min(size)
        counts = [max(1, math.ceil(e / cell_max - 1e-9)) for e in size]
        cell = [e / c for e, c in zip(size, counts)]
        r = 0.5 * math.sqrt(sum(c * c for c in cell))
        for i in range(counts[0]):
            for j in range(counts[1]):
                for k in range(counts[2]):
                    local = [-0.5 * size[0] + (i + 0.5) * cell[0], -0.5 * size[1] + (j + 0.5) * cell[1],
                             -0.5 * size[2] + (k + 0.5) * cell[2]]
                    out.append((apply(rot, xyz, local), r))
    else:
        fail(f"{what}: only sphere, cylinder and box collision geometry is supported (no meshes)")
    return out


def num(x):
    v = round(x, 6)
    return "0" if v == 0 else repr(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("urdf")
    ap.add_argument("out")
    ap.add_argument("--arm", default="arm", help="arm name written to the file (default: arm)")
    ap.add_argument("--spacing", type=float, default=0.75,
                    help="cylinder: sphere spacing / radius (default 0.75)")
    ap.add_argument("--box-cell", type=float, default=1.0,
                    help="box: longest cell edge / smallest box edge (default 1.0)")
    a = ap.parse_args()
    if not (a.spacing > 0 and a.box_cell > 0):
        fail("--spacing and --box-cell must be > 0")
    try:
        root = ET.parse(a.urdf).getroot()
    except (OSError, ET.ParseError) as e:
        fail(f"{a.urdf}: {e}")
    spheres = []
    for link in root.findall("link"):
        m = re.fullmatch(r"link_(\d+)", link.get("name", ""))
        if m is None:
            continue
        index = int(m.group(1))
        for col in link.findall("collision"):
            name = col.get("name") or f"link_{index}"
            what = f"{a.urdf}: link {link.get('name')} collision '{name}'"
            origin = col.find("origin")
            xyz = floats(origin.get("xyz", "0 0 0"), 3, what + " origin xyz") if origin is not None else [0, 0, 0]
            rpy = floats(origin.get("rpy", "0 0 0"), 3, what + " origin rpy") if origin is not None else [0, 0, 0]
            geom = col.find("geometry")
            if geom is None:
                fail(f"{what}: no <geometry>")
            for c, r in cover(geom, rpy_matrix(*rpy), xyz, a.spacing, a.box_cell, what):
                spheres.append((name, index, c, r))
    if not spheres:
        fail(f"{a.urdf}: no collision geometry on links link_0 .. link_N")
    cmd = " ".join(["python3", "scripts/gen-spheres.py"] + sys.argv[1:])
    lines = [f"# Sphere set of {root.get('name')} arm '{a.arm}' ({len(spheres)} spheres), generated from",
             f"# {os.path.basename(a.urdf)}'s collision geometry by (from the repository root):",
             f"#   {cmd}",
             "# Do not edit by hand: change the robot YAML, regenerate the URDF, rerun this (docs/robots.md).",
             f"robot: {root.get('name')}",
             f"arm: {a.arm}",
             f"generator: {{spacing: {a.spacing}, box_cell: {a.box_cell}}}",
             "spheres:"]
    # Centres are rounded to 1e-6 m: radii are rounded up with 1e-6 m to spare (still covering).
    for name, index, c, r in spheres:
        lines.append(f"  - {{source: {name}, link: {index}, center: [{num(c[0])}, {num(c[1])}, {num(c[2])}], "
                     f"radius: {num(math.ceil((r + 1e-6) * 1e6) / 1e6)}}}")
    text = "\n".join(lines) + "\n"
    d = os.path.dirname(os.path.abspath(a.out))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".gen-spheres-")
    with os.fdopen(fd, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, a.out)
    print(f"gen-spheres: {a.out}: {len(spheres)} spheres")


if __name__ == "__main__":
    main()
