"""What every sai plot shares (scripts/plot/README.md): the style, atomic PNG output of a fixed
pixel size, input errors that name the file, and reading a topic of an MCAP recording.

A recording is read through `sai-record cat --topic T` (shared/mcap's reader, which checks
chunks and CRCs and decodes with the schemas stored in the file), so the plots need no MCAP or
zstd module of their own; the JSON lines `sai-record cat` prints are accepted as input too.
"""
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]

# One palette and look for every plot (matplotlib's tab10, light grid, 10 pt).
COLORS = {"actual": "#1f77b4", "predicted": "#ff7f0e", "limit": "#d62728", "skill": "#2ca02c",
          "operator": "#1f77b4", "output": "#9467bd", "registered": "#bcbd22"}
STYLE = {"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "axes.titlesize": 10,
         "legend.fontsize": 8, "figure.dpi": 100, "savefig.dpi": 100}
DPI = 100


class InputError(Exception):
    pass


def fail(tool, msg, code=1):
    print(f"{tool}: {msg}", file=sys.stderr)
    sys.exit(code)


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update(STYLE)
    return plt


def parse_size(text):
    """'WxH' in pixels -> (w, h); raises InputError."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size '{text}': expected WIDTHxHEIGHT in pixels, e.g. 1200x800")
    if not (200 <= w <= 8000 and 200 <= h <= 8000):
        raise InputError(f"--size '{text}': each side must be in [200, 8000] pixels")
    return w, h


def figure(plt, size, rows=1, cols=1, **kw):
    w, h = size
    return plt.subplots(rows, cols, figsize=(w / DPI, h / DPI), squeeze=False, **kw)


def atomic_write(path, write):
    """write(tmp) into a temporary file beside `path`, then rename it over `path`."""
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise InputError(f"{path}: the folder {d} does not exist")
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", dir=d)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save_png(fig, path):
    """The figure at exactly its figsize x DPI pixels (no tight bounding box), atomically."""
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def sai_record_binary(given=None):
    """--sai-record, $SAI_RECORD, build/tools/sai-record of this checkout, or sai-record on PATH."""
    for cand in (given, os.environ.get("SAI_RECORD"), str(ROOT / "build" / "tools" / "sai-record"),
                 shutil.which("sai-record")):
        if cand and os.path.isfile(cand) and os.access(cand, os.X_OK):
            return cand
    raise InputError("sai-record not found (build it: cmake --build build --target sai-record, "
                     "or give --sai-record PATH / $SAI_RECORD)")


def read_topic(path, topic, sai_record=None):
    """[(log_time_ns, message dict)] of `topic` from an .mcap recording (through sai-record cat)
    or from the JSON lines of `sai-record cat` (any other name)."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    if str(path).endswith(".mcap"):
        exe = sai_record_binary(sai_record)
        p = subprocess.run([exe, "cat", "--topic", topic, str(path)], capture_output=True,
                           text=True)
        if p.returncode != 0:
            raise InputError(f"{path}: sai-record cat failed: {p.stderr.strip()}")
        lines = p.stdout.splitlines()
    else:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    out = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as e:
            raise InputError(f"{path}: line {n}: not JSON ({e.msg}); expected the output of "
                             "`sai-record cat`")
        if not isinstance(rec, dict) or "message" not in rec or "topic" not in rec:
            raise InputError(f"{path}: line {n}: no 'topic' and 'message' (not `sai-record cat` "
                             "output)")
        if rec["topic"] != topic:
            continue
        out.append((int(rec.get("log_time_ns", 0)), rec["message"]))
    return out


def number(value, where):
    """A finite float from a JSON/CSV cell (protobuf JSON writes 64-bit integers as strings)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where}: '{value}' is not a number")
    if v != v or v in (float("inf"), float("-inf")):
        raise InputError(f"{where}: {value} is not finite")
    return v
