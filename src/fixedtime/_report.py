"""Plumbing shared by every study and figure: number formatting, Markdown
tables, JSON-safe conversion, figure saving in each format and atomic
writes (the figures' look is :mod:`fixedtime.plotting.style`). Studies (``fixedtime.studies``) and figures (``fixedtime.plotting``)
both build on this module; it imports nothing of theirs.
"""

from __future__ import annotations

import functools
import json
import math
import threading

import numpy as np

from ._io import atomic_path, check_output, ensure_writable_dir, write_text, writing_folder

__all__ = ["fmt", "vec", "jsonable", "from_json_number", "dump_json", "md_table", "save_figure", "save_figures",
           "FIGURE_LOCK", "figure_maker", "FIGURE_FORMATS", "DEFAULT_FORMATS", "FIGURE_DPI", "parse_formats",
           "atomic_path", "write_text", "ensure_writable_dir", "check_output", "writing_folder", "provenance",
           "machine_info"]


# ---- numbers -------------------------------------------------------------------------------
def fmt(x, digits=4, *, spec="g", none="n/a", nan="n/a", inf="inf", neg_inf="-inf"):
    """One number as the studies print it: ``digits`` digits in format ``spec``
    ("g": significant digits, "e": exponent notation, "f": decimals), with words for the special values (``none``
    for None, ``nan`` for NaN, ``inf`` / ``neg_inf`` for the infinities).
    Strings are passed through; other non-floats are ``str()``-ed."""
    if x is None:
        return none
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    x = float(x)
    if math.isnan(x):
        return nan
    if math.isinf(x):
        return inf if x > 0 else neg_inf
    if spec not in ("g", "e", "f"):
        raise ValueError(f"spec must be 'g', 'e' or 'f', got {spec!r}")
    return f"{x:.{digits}{spec}}"


def vec(values, digits=3, **kw):
    """``[a, b, ...]`` with each entry through :func:`fmt`."""
    return "[" + ", ".join(fmt(x, digits, **kw) for x in values) + "]"


# ---- JSON ----------------------------------------------------------------------------------
def jsonable(o):
    """Strict-JSON form: inf -> "inf", -inf -> "-inf", nan -> None, numpy -> Python."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, (np.floating, float)):
        x = float(o)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    return o


def from_json_number(x):
    """Inverse of :func:`jsonable` for one number."""
    if x is None:
        return float("nan")
    if x == "inf":
        return float("inf")
    if x == "-inf":
        return float("-inf")
    return float(x)


def dump_json(obj, indent=1) -> str:
    """``obj`` as strict JSON text (through :func:`jsonable`), newline-terminated."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False) + "\n"


# ---- Markdown ------------------------------------------------------------------------------
def md_table(header, rows, *, escape=True) -> str:
    """A Markdown table; header and body cells are ``str()``-ed and, with
    ``escape``, their ``|`` escaped as ``\\|`` (so "||sigma||" stays one cell)."""
    def cell(c):
        s = str(c)
        return s.replace("|", "\\|") if escape else s

    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(cell(c) for c in r) + " |")
    return "\n".join(lines)


# ---- figures -------------------------------------------------------------------------------
#: the file formats a figure can be written in (``--format``), and the default
FIGURE_FORMATS = ("png", "pdf", "svg")
DEFAULT_FORMATS = ("png", "pdf")
#: raster resolution of the PNG figures [dots per inch]
FIGURE_DPI = 300


def parse_formats(formats):
    """``"pdf,png"`` or an iterable of names -> a tuple of distinct formats in the order
    given (None: :data:`DEFAULT_FORMATS`); an unknown or empty format raises ValueError."""
    if formats is None:
        return DEFAULT_FORMATS
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out = []
    for f in items:
        f = str(f).strip().lower().lstrip(".")
        if f not in FIGURE_FORMATS:
            raise ValueError(f"figure format must be one of {', '.join(FIGURE_FORMATS)} (comma-separated), "
                             f"got {f!r} in {formats!r}")
        if f not in out:
            out.append(f)
    if not out:
        raise ValueError(f"give at least one figure format of {', '.join(FIGURE_FORMATS)}")
    return tuple(out)


#: Matplotlib is not thread-safe: its pyplot figure registry and its shared text
#: caches (the mathtext parser among them) break when two threads lay out or render
#: figures at once, which happens whenever a study runs in threads (two ``tune``
#: workers in one process, a threaded Dask scheduler). Every figure function of
#: ``fixedtime.plotting`` and :func:`save_figure` hold this one lock, so figures are
#: built and written one at a time per process; the simulations around them stay parallel.
FIGURE_LOCK = threading.RLock()


def figure_maker(fn):
    """Run the figure function ``fn`` under :data:`FIGURE_LOCK`."""
    @functools.wraps(fn)
    def locked(*args, **kwargs):
        with FIGURE_LOCK:
            return fn(*args, **kwargs)

    locked.holds_figure_lock = True
    return locked


def save_figures(fig, path, formats=None, dpi=FIGURE_DPI):
    """Write ``fig`` once per format (``path`` with its suffix replaced: ``fig05.png``,
    ``fig05.pdf``, ...), each atomically, at the figure's own size (no cropping, so its
    width is the column width it was drawn for), PNG at ``dpi``; close it and return the
    paths written, in the order of ``formats`` (None: :data:`DEFAULT_FORMATS`)."""
    import matplotlib.pyplot as plt
    from pathlib import Path

    formats = parse_formats(formats)
    path = Path(path)
    stem = path.with_suffix("") if path.suffix.lstrip(".").lower() in FIGURE_FORMATS else path
    paths = []
    with FIGURE_LOCK:
        try:
            for f in formats:
                p = stem.with_name(stem.name + "." + f)
                with atomic_path(p, suffix="." + f) as tmp:
                    fig.savefig(tmp, format=f, dpi=dpi, metadata=_metadata(f))
                paths.append(p)
        finally:
            plt.close(fig)
    return paths


def _metadata(fmt_):
    # no creation date: the same figure gives the same file
    return {"pdf": {"CreationDate": None}, "svg": {"Date": None}, "png": {}}[fmt_]


def save_figure(fig, path, dpi=FIGURE_DPI, formats=("png",)):
    """Write ``fig`` as :func:`save_figures` does (by default as PNG only) and return the
    first path written."""
    return save_figures(fig, path, formats=formats, dpi=dpi)[0]


# ---- provenance ----------------------------------------------------------------------------
def provenance() -> dict:
    """What a report says about where it came from: package version, git commit of the
    source tree (None when not run from a checkout), UTC date, machine (CPU model,
    logical CPUs, platform, Python, NumPy) and the 1-minute load average at the call."""
    import datetime
    import subprocess
    from pathlib import Path

    from . import __version__

    commit = None
    src = Path(__file__).resolve().parent
    try:
        p = subprocess.run(["git", "-C", str(src), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                           text=True, timeout=5, check=False)
        if p.returncode == 0 and p.stdout.strip():
            commit = p.stdout.strip()
            d = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no", "--", "."],
                               capture_output=True, text=True, timeout=5, check=False)
            if d.returncode == 0 and d.stdout.strip():
                commit += " (with local changes)"
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {"fixedtime": __version__, "commit": commit,
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            **machine_info()}


def machine_info() -> dict:
    """The machine as the reports and the benchmark describe it: CPU model, logical CPUs
    this process may use, platform, Python, NumPy and the 1-minute load average now."""
    import os
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cpus = os.cpu_count()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return {"cpu": cpu, "cpus": cpus, "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "load_average": load}
