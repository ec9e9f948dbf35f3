"""Plumbing shared by every study and figure: number formatting, Markdown
tables, JSON-safe conversion, figure saving, the colour table and atomic
writes. Studies (``fixedtime.studies``) and figures (``fixedtime.plotting``)
both build on this module; it imports nothing of theirs.
"""

from __future__ import annotations

import functools
import json
import math
import threading

import numpy as np

from ._io import atomic_path, check_output, ensure_writable_dir, write_text, writing_folder

__all__ = ["fmt", "vec", "jsonable", "from_json_number", "dump_json", "md_table", "save_figure",
           "FIGURE_LOCK", "figure_maker", "COLOR_CYCLE", "STYLE_CYCLE", "CONTROLLER_COLORS", "color_of", "style_of",
           "atomic_path", "write_text", "ensure_writable_dir", "check_output", "writing_folder"]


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
#: colour cycle of the line plots (k-th series), and its line styles
COLOR_CYCLE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
STYLE_CYCLE = ("-", "-", "-", "--", "-.", ":")

#: colours of the variants and sliding variables that are not controller families (Okabe-Ito,
#: beside the families' own): a controller's colour is its class's PLOT_STYLE
CONTROLLER_COLORS = {
    "ftnsm_printed": "#CC79A7", "FTNSM printed": "#CC79A7",
    "huang_jia": "#E69F00", "ni": "#56B4E9",
}


def style_of(name, k=0) -> dict:
    """{color, linestyle, marker} of a controller (by name or display label, from its
    class's ``PLOT_STYLE``), else of a variant, else the k-th cycle entry."""
    from .controllers import registry

    cls = registry.by_label(name)
    if cls is not None and cls.PLOT_STYLE:
        return {"color": COLOR_CYCLE[k % len(COLOR_CYCLE)], "linestyle": "-", "marker": None, **cls.PLOT_STYLE}
    return {"color": CONTROLLER_COLORS.get(name, COLOR_CYCLE[k % len(COLOR_CYCLE)]),
            "linestyle": STYLE_CYCLE[k % len(STYLE_CYCLE)] if name not in CONTROLLER_COLORS else "-",
            "marker": None}


def color_of(name, k=0):
    """The colour of a controller / variant name, else the k-th cycle colour."""
    return style_of(name, k)["color"]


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


def save_figure(fig, path, dpi=110):
    """Write ``fig`` as PNG to ``path`` atomically and close it; returns ``path``."""
    import matplotlib.pyplot as plt

    with FIGURE_LOCK:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)
        plt.close(fig)
    return path
