"""The one look of every figure of the package: colours, line styles and markers
per controller, the journal column widths and the smallest text size.

* :data:`PALETTE`: the Okabe-Ito colours (distinguishable under the three common
  colour-vision deficiencies and in grey scale);
* :func:`style_of`: colour, line style and marker of a controller, variant or
  sliding variable (``"CTC"``, ``"ftnsm_printed"``, ``"Adaptive FTNSM"``,
  ``"huang_jia"``, ...), or of the k-th series when the name is none of them;
* :data:`ONE_COLUMN` / :data:`TWO_COLUMN`: figure widths [in] of a two-column
  journal page; :func:`figure` opens a figure at one of them with text of at least
  :data:`MIN_TEXT_PT` points;
* :func:`text_sizes` / :func:`smallest_text`: the font sizes matplotlib will draw,
  which the tests check against :data:`MIN_TEXT_PT`.

A figure drawn here is written at its own size (no scaling when it is placed in a
column), so a text size in points is its printed size.
"""

from __future__ import annotations

import contextlib
import functools
import re
import textwrap

import matplotlib
import matplotlib.pyplot as plt

from .._report import FIGURE_LOCK

__all__ = ["PALETTE", "CONTROLLER_STYLES", "SERIES_STYLES", "ONE_COLUMN", "TWO_COLUMN", "MIN_TEXT_PT", "RC",
           "style_of", "color_of", "line_kw", "figure", "journal", "text_sizes", "smallest_text",
           "enforce_min_text", "journal_figure", "wrap_title", "caption"]

#: Okabe & Ito (2008), "Color universal design": every pair stays distinct for
#: protanopes, deuteranopes and tritanopes
PALETTE = {"black": "#000000", "orange": "#E69F00", "sky_blue": "#56B4E9", "bluish_green": "#009E73",
           "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "reddish_purple": "#CC79A7"}

#: one (colour, line style, marker) per variant or sliding variable that is not a controller
#: family, the same in every figure; a controller family's own is its class's PLOT_STYLE
#: (CTC blue dashed circles, ANFTSMC bluish green dash-dot squares, FTNSM vermillion solid
#: triangles), so that a new controller brings its style with its class
CONTROLLER_STYLES = {
    "ftnsm_printed": (PALETTE["reddish_purple"], ":", "D"),
    "anftsmc_printed": (PALETTE["orange"], ":", "v"),
    "huang_jia": (PALETTE["sky_blue"], "--", "v"),
    "ni": (PALETTE["orange"], "-.", "P"),
}

#: the k-th series of a figure whose lines are not controllers (cases, readings, steps)
SERIES_STYLES = (
    (PALETTE["blue"], "-", "o"),
    (PALETTE["vermillion"], "--", "s"),
    (PALETTE["bluish_green"], "-.", "^"),
    (PALETTE["reddish_purple"], ":", "D"),
    (PALETTE["orange"], (0, (5, 1.5, 1, 1.5, 1, 1.5)), "v"),
    (PALETTE["sky_blue"], (0, (1, 1)), "P"),
    (PALETTE["black"], (0, (8, 2)), "X"),
)

_ALIASES = {"adaptive_ftnsm": "ftnsm", "ftnsm_default": "ftnsm", "default": "ftnsm", "surface=ftnsm": "ftnsm",
            "surface=huang_jia": "huang_jia", "surface=ni": "ni", "huang-jia": "huang_jia",
            "anftsmc_standard": "anftsmc", "anftsmc,_standard": "anftsmc",
            "anftsmc,_sign_convention=printed": "anftsmc_printed"}

#: text of journal figures: 8 pt is the smallest size a two-column journal accepts
MIN_TEXT_PT = 8.0
ONE_COLUMN = 3.5   # in
TWO_COLUMN = 7.2   # in
WIDTHS = (ONE_COLUMN, TWO_COLUMN)

RC = {
    "font.size": 8.5, "axes.titlesize": 8.5, "axes.labelsize": 8.5, "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0, "legend.fontsize": 8.0, "figure.titlesize": 9.0, "legend.title_fontsize": 8.0,
    "lines.linewidth": 1.0, "lines.markersize": 3.5, "axes.linewidth": 0.6, "grid.linewidth": 0.4,
    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "legend.handlelength": 2.8, "legend.frameon": False,
    "figure.constrained_layout.use": True, "savefig.dpi": 300, "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none",
    "axes.prop_cycle": matplotlib.cycler(color=[c for c, _, _ in SERIES_STYLES]),
}


def _key(name):
    k = re.sub(r"\s+", "_", str(name).strip().lower())
    return _ALIASES.get(k, k)


def style_of(name, k=0):
    """(colour, line style, marker) of a controller family (its class's ``PLOT_STYLE``, by
    name or label), a variant or a surface name, else of the k-th series."""
    from ..controllers import registry

    key = _key(name)
    cls = registry.by_label(key) or registry.by_label(str(name))
    if cls is not None and cls.PLOT_STYLE:
        st = cls.PLOT_STYLE
        return (st["color"], st.get("linestyle", "-"), st.get("marker"))
    return CONTROLLER_STYLES.get(key, SERIES_STYLES[k % len(SERIES_STYLES)])


def legend_entries(axes):
    """(handles, labels) of every panel of ``axes``, each label once, in the order met:
    the one legend a multi-panel figure shows below its panels."""
    import numpy as np

    h, lab = [], []
    for a in np.ravel(axes):
        for hh, ll in zip(*a.get_legend_handles_labels()):
            if ll not in lab:
                h.append(hh)
                lab.append(ll)
    return h, lab


def color_of(name, k=0):
    """The colour of :func:`style_of`."""
    return style_of(name, k)[0]


def line_kw(name, k=0, n_points=None, marks=8, **extra):
    """Keyword arguments of ``ax.plot`` for a series: colour, line style and, for a
    series of ``n_points`` samples, ``marks`` markers spread along it (offset per
    series so that coincident curves stay apart)."""
    c, ls, mk = style_of(name, k)
    kw = dict(color=c, ls=ls, label=str(name))
    if mk and n_points:
        step = max(1, n_points // marks)
        kw.update(marker=mk, markevery=(min(k * step // 3, n_points - 1), step), ms=3.5, mfc="white", mew=0.8)
    kw.update(extra)
    return kw


@contextlib.contextmanager
def journal():
    """The rc settings of every figure (text sizes, line widths, 300 dpi)."""
    with matplotlib.rc_context(RC):
        yield


def journal_figure(fn):
    """Decorator of a figure function: hold :data:`FIGURE_LOCK` (matplotlib is not
    thread-safe), build the figure under :data:`RC`, and give every axis the tick label
    size of :data:`RC` (ticks are created again at each draw, after the rc settings are gone)."""
    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        with FIGURE_LOCK, journal():
            out = fn(*args, **kwargs)
            fig = out[0] if isinstance(out, tuple) else out
            for ax in fig.axes:
                ax.tick_params(which="both", labelsize=RC["xtick.labelsize"])
                _wrap_labels(ax)
            return out

    wrapped.holds_figure_lock = True
    return wrapped


def figure(width=TWO_COLUMN, height=None, nrows=1, ncols=1, **kw):
    """``plt.subplots`` at a journal width (:data:`ONE_COLUMN` or :data:`TWO_COLUMN`, in)
    with :data:`RC` applied to the figure's text; constrained layout unless asked otherwise."""
    if width not in WIDTHS:
        raise ValueError(f"width must be one of {WIDTHS} in (one or two journal columns), got {width!r}")
    height = height if height is not None else 0.62 * width
    kw.setdefault("constrained_layout", True)
    kw.setdefault("squeeze", False)
    with journal():
        fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), **kw)
    return fig, axes


def text_sizes(fig):
    """[(font size [pt], text)] of every visible, non-empty text of ``fig`` (tick labels,
    axis labels, titles, legends, annotations), after a draw so the tick labels exist."""
    fig.canvas.draw()
    out = []
    for t in fig.findobj(matplotlib.text.Text):
        s = t.get_text()
        if not s.strip() or not t.get_visible():
            continue
        out.append((float(t.get_fontsize()), s))
    return out


def smallest_text(fig):
    """The smallest font size [pt] of :func:`text_sizes`, or inf for a figure without text."""
    sizes = [s for s, _ in text_sizes(fig)]
    return min(sizes) if sizes else float("inf")


def enforce_min_text(fig, minimum=MIN_TEXT_PT):
    """Raise any text of ``fig`` below ``minimum`` points to it (a guard for text sizes set by
    hand or by a library default); returns the figure."""
    for t in fig.findobj(matplotlib.text.Text):
        if t.get_text().strip() and t.get_fontsize() < minimum:
            t.set_fontsize(minimum)
    return fig


def _fill(text, width):
    """Wrap at spaces only: a name such as ``anti_windup=freeze`` is never cut."""
    return textwrap.fill(text, width, break_long_words=False, break_on_hyphens=False)


def _chars(length_in, size):
    return max(12, int(length_in * 72 / (0.52 * size)))


def _wrap_labels(ax):
    """Wrap the axis labels and titles of ``ax`` to its width / height at their size."""
    fig = ax.get_figure()
    w, h = fig.get_size_inches()
    pos = ax.get_position()
    xl, yl = ax.xaxis.label, ax.yaxis.label
    if xl.get_text():
        xl.set_text(_fill(xl.get_text(), _chars(pos.width * w * 1.1, xl.get_fontsize())))
    if yl.get_text():
        yl.set_text(_fill(yl.get_text(), _chars(pos.height * h * 1.2, yl.get_fontsize())))
    for t in (ax.title, ax._left_title, ax._right_title):
        if t.get_text():
            t.set_text("\n".join(_fill(part, _chars(pos.width * w, t.get_fontsize()))
                                 for part in t.get_text().split("\n")))


def wrap_title(ax, text, **kw):
    """``ax.set_title`` with the text wrapped to the axis width at the title size (long
    titles would otherwise run into the next panel at a journal width)."""
    fig = ax.get_figure()
    width_in = ax.get_position().width * fig.get_size_inches()[0]
    size = float(kw.get("fontsize", matplotlib.rcParams["axes.titlesize"]
                        if isinstance(matplotlib.rcParams["axes.titlesize"], (int, float)) else RC["axes.titlesize"]))
    chars = max(12, int(width_in * 72 / (0.52 * size)))
    lines = [_fill(part, chars) for part in str(text).split("\n")]
    kw.setdefault("loc", "left")
    return ax.set_title("\n".join(lines), **kw)


def caption(fig, text, **_ignored):
    """Keep ``text`` as the figure's caption (``fig.get_label()``) instead of drawing a
    title: captions belong to the report that shows the figure."""
    fig.set_label(str(text))
    return None
