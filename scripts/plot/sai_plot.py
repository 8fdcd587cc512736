#!/usr/bin/python3
"""sai's plots, one entry point (scripts/plot/README.md lists each with its command).

    scripts/plot/sai_plot.py nmpc    REC.mcap|CAT.jsonl --out F.png [--arm A] [--predicted K] [--th M]
    scripts/plot/sai_plot.py skill   TRAJ.json --out F.png [--skill S] [--index I]
    scripts/plot/sai_plot.py pour    INPUT[:label]... --out F.png
    scripts/plot/sai_plot.py latency OUT_DIR            (= scripts/plot/latency.py OUT_DIR)

Every PNG is written atomically at exactly --size pixels (default per plot). Bad input exits 1
naming the file and the field; bad options exit 2. Uses Debian's python3-matplotlib.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plotlib  # noqa: E402

KINDS = {  # kind: (module, default size, help)
    "nmpc": ("nmpc", "1000x700", "NMPC-MP stage cost and clearance over time (Fig. 4.9)"),
    "skill": ("skill", "1500x550", "Skill-CPD reproduction vs operator (Fig. 5.5)"),
    "pour": ("pour", "1000x600", "poured mass vs time per controller"),
}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "latency":
        import latency
        return latency.main(argv[1:])
    p = argparse.ArgumentParser(prog="sai_plot.py", description=__doc__.strip().splitlines()[0])
    sub = p.add_subparsers(dest="kind", required=True, metavar="{nmpc,skill,pour,latency}")
    mods = {}
    for kind, (mod, size, what) in KINDS.items():
        m = __import__(mod)
        mods[kind] = m
        sp = sub.add_parser(kind, help=what, description=m.__doc__.strip().splitlines()[0])
        m.add_args(sp)
        sp.add_argument("--out", required=True, help="the PNG to write (atomically)")
        sp.add_argument("--size", default=size, help=f"WIDTHxHEIGHT in pixels (default {size})")
        sp.add_argument("--sai-record", help="sai-record binary for .mcap input (default: "
                        "$SAI_RECORD, build/tools/sai-record, PATH)")
    sub.add_parser("latency", help="latency histograms of a scripts/latency.sh run "
                   "(scripts/plot/latency.py OUT_DIR)")
    args = p.parse_args(argv)
    try:
        size = plotlib.parse_size(args.size)
    except plotlib.InputError as e:
        p.error(str(e))  # exit 2: a bad option
    try:
        fig = mods[args.kind].plot(args, size)
        plotlib.save_png(fig, args.out)
    except plotlib.InputError as e:
        plotlib.fail(f"sai_plot.py {args.kind}", str(e))
    print(f"wrote {args.out} ({size[0]}x{size[1]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
