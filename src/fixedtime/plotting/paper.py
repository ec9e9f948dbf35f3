"""Figures in the paper's layout, drawn for a two-column journal page (7.2 in
wide, text of at least 8 pt; :mod:`.style`). Every function takes results and
returns ``(fig, axes)``; none calls ``show()`` and none draws a title: the
``title`` argument is kept as the figure's label (``fig.get_label()``), for the
caption the report prints under it. Save with
:func:`fixedtime.plotting.save_figures` (atomic, PDF / PNG / SVG).

* :func:`plot_tracking`: Fig. 4 / Fig. 9, q_i(t) against q_d,i(t) per joint,
  with a zoom panel on the first seconds;
* :func:`plot_errors`: Fig. 5, e_i(t) per joint (left) and |e_i(t)| on a log
  scale (right), where the differences between controllers are small;
  ``separate=True`` (Fig. 10) gives each run its own column of |e_i(t)|;
* :func:`plot_control`: Figs. 6-8, tau_i(t) of one controller on a symmetric-log
  axis when the transient peak dwarfs the rest (the whole range stays visible),
  with a zoom panel on the largest one-step change of the torque;
* :func:`plot_bounds_check`: reduced sliding dynamics times against the bounds.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.ticker import MaxNLocator

from .style import PALETTE, TWO_COLUMN, figure, journal_figure, legend_entries, line_kw

__all__ = ["plot_tracking", "plot_errors", "plot_control", "plot_bounds_check", "largest_step_window"]

_REF = dict(color=PALETTE["black"], ls=(0, (4, 2)), lw=1.2, label="reference $q_d$")


def _pairs(results):
    if isinstance(results, dict):
        results = list(results.items())
    out = []
    for item in results:
        label, res = item
        out.append((str(label), res))
    if not out:
        raise ValueError("results must hold at least one (label, Result) pair")
    return out


def _zoom_panel(ax, xlim, series, title):
    """Draw ``series`` restricted to ``xlim`` in ``ax`` (a zoom panel beside the full view)."""
    lo, hi = np.inf, -np.inf
    for t, y, kw in series:
        m = (t >= xlim[0]) & (t <= xlim[1])
        if m.any():
            kw = dict(kw)
            if "markevery" in kw:   # markers spread over the zoomed samples, not the whole run
                kw["markevery"] = (kw["markevery"][0] % max(1, m.sum() // 6), max(1, m.sum() // 6))
            ax.plot(t[m], y[m], **kw)
            lo, hi = min(lo, float(y[m].min())), max(hi, float(y[m].max()))
    ax.set_xlim(*xlim)
    if np.isfinite(lo):
        pad = 0.08 * max(hi - lo, 1e-9)
        ax.set_ylim(lo - pad, hi + pad)
    ax.xaxis.set_major_locator(MaxNLocator(3))
    ax.set_title(title, loc="left")
    ax.grid(alpha=0.3)


def _letter(i):
    return "abcdefghijklmnop"[i] if i < 16 else str(i + 1)


def _legend_below(fig, axes, ncol=4):
    """One legend for the figure, under its panels (the lines are the same in every panel)."""
    h, lab = legend_entries(axes)
    if h:
        # as many columns as the longest entry lets fit across the figure (about 0.55 em per character)
        size = float(matplotlib.rcParams["legend.fontsize"]) if isinstance(matplotlib.rcParams["legend.fontsize"],
                                                                           (int, float)) else 8.0
        width_pt = 72 * fig.get_size_inches()[0]
        entry_pt = max(len(s) for s in lab) * 0.55 * size + 4.5 * size
        fit = max(1, int(width_pt // entry_pt))
        fig.legend(h, lab, loc="outside lower center", ncol=max(1, min(ncol, len(h), fit)))


@journal_figure
def plot_tracking(results, title="Position tracking", zoom=(0.0, 3.0)):
    """q_i(t) of each run against the reference (Fig. 4 / Fig. 9); the right
    column zooms on the first seconds."""
    pairs = _pairs(results)
    n = pairs[0][1].q.shape[1]
    fig, axes = figure(TWO_COLUMN, 1.75 * n + 0.55, n, 2, gridspec_kw={"width_ratios": [2.0, 1]})
    fig.set_label(title)
    ref = pairs[0][1]
    k_panel = 0
    for i in range(n):
        ax, zx = axes[i]
        series = [(ref.t, ref.q_ref[:, i], _REF)]
        for k, (label, res) in enumerate(pairs):
            series.append((res.t, res.q[:, i], line_kw(label, k, res.t.size)))
        for t, y, kw in series:
            ax.plot(t, y, **kw)
        ax.set_ylabel(f"$q_{i + 1}$ [rad]")
        ax.set_title(f"({_letter(k_panel)}) joint {i + 1}", loc="left")
        ax.grid(alpha=0.3)
        ax.set_xlim(ref.t[0], ref.t[-1])
        zl = (zoom[0], min(zoom[1], ref.t[-1]))
        _zoom_panel(zx, zl, series, f"({_letter(k_panel + 1)}) joint {i + 1}, first {zl[1] - zl[0]:g} s")
        k_panel += 2
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    _legend_below(fig, axes)
    return fig, axes


@journal_figure
def plot_errors(results, title="Tracking errors", floor=1e-7, separate=False):
    """e_i(t) per joint (left column) and |e_i(t)| on a log scale (right), Fig. 5.
    ``separate=True`` (Fig. 10): one column per run, |e_i(t)| on a shared log scale,
    so that runs whose errors overlap do not hide each other."""
    pairs = _pairs(results)
    n = pairs[0][1].q.shape[1]
    t = pairs[0][1].t
    if separate:
        m = len(pairs)
        fig, axes = figure(TWO_COLUMN, 1.6 * n + 0.75, n, m, sharex=True, sharey=True)
        fig.set_label(title)
        for j, (label, res) in enumerate(pairs):
            for i in range(n):
                ax = axes[i, j]
                ax.plot(res.t, np.maximum(np.abs(res.error[:, i]), floor), **line_kw(label, j, res.t.size))
                ax.set_yscale("log")
                ax.grid(alpha=0.3, which="major")
                name = label.split(":")[0] if len(label.split(":")[0]) <= 16 else f"run {j + 1}"
                ax.set_title(f"({_letter(i * m + j)}) {name}, joint {i + 1}", loc="left")
                if j == 0:
                    ax.set_ylabel(f"$|e_{i + 1}|$ [rad]")
        for ax in axes[-1]:
            ax.set_xlabel("time $t$ [s]")
            ax.set_xlim(t[0], t[-1])
        _legend_below(fig, axes, ncol=min(m, 3))
        return fig, axes
    fig, axes = figure(TWO_COLUMN, 1.75 * n + 0.55, n, 2, sharex=True)
    fig.set_label(title)
    for i in range(n):
        lin, lg = axes[i]
        for k, (label, res) in enumerate(pairs):
            e = res.error[:, i]
            kw = line_kw(label, k, res.t.size)
            lin.plot(res.t, e, **kw)
            lg.plot(res.t, np.maximum(np.abs(e), floor), **kw)
        lin.axhline(0.0, color="k", lw=0.5)
        lin.set_ylabel(f"$e_{i + 1}$ [rad]")
        lin.set_title(f"({_letter(2 * i)}) joint {i + 1}", loc="left")
        lg.set_yscale("log")
        lg.set_ylabel(f"$|e_{i + 1}|$ [rad]")
        lg.set_title(f"({_letter(2 * i + 1)}) joint {i + 1}, log scale", loc="left")
        lin.grid(alpha=0.3)
        lg.grid(alpha=0.3, which="major")
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
        ax.set_xlim(t[0], t[-1])
    _legend_below(fig, axes, ncol=3 if len(pairs) > 4 else 4)
    return fig, axes


def _whole_range_axis(ax, steady, finite):
    """A symmetric-log y axis when the peak is more than 8 times the range after the
    transient: linear over the steady range (most of the height), logarithmic out to the
    peak, with ticks at round values in the linear part and at the peaks."""
    from matplotlib.ticker import FixedLocator, FuncFormatter

    lo, hi = float(np.nanmin(steady)), float(np.nanmax(steady))
    full_lo, full_hi = float(finite.min()), float(finite.max())
    span = max(hi - lo, 1e-6)
    if max(full_hi, 0) - min(full_lo, 0) <= 8 * span:
        return
    lt = max(abs(lo), abs(hi), 1e-3) * 1.15
    ax.set_yscale("symlog", linthresh=lt, linscale=1.5)
    ticks = [v for v in MaxNLocator(4, steps=[1, 2, 2.5, 5, 10]).tick_values(-lt, lt) if abs(v) <= lt]
    for peak in (full_lo, full_hi):
        if abs(peak) > 1.2 * lt:
            ticks.append(float(f"{peak:.2g}"))
    ax.yaxis.set_major_locator(FixedLocator(sorted(set(ticks))))
    ax.yaxis.set_minor_locator(FixedLocator([]))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set_ylim(min(full_lo, -lt) * 1.25 if full_lo < -lt else -lt, max(full_hi, lt) * 1.25 if full_hi > lt else lt)


def largest_step_window(res, width=0.2, after=1.0):
    """(t0, t1): a window of ``width`` seconds centred on the largest one-step change
    |tau[k] - tau[k-1]| of any joint after the first ``after`` seconds (the transient
    from the initial error; half the run when it is shorter), clipped to the run: where
    chattering shows first."""
    t = np.asarray(res.t, dtype=float)
    tau = np.asarray(res.tau, dtype=float)
    if t.size < 2:
        return (float(t[0]), float(t[-1]))
    d = np.abs(np.diff(tau, axis=0))
    d[~np.isfinite(d)] = -1.0
    d[t[1:] < t[0] + min(after, 0.5 * (t[-1] - t[0]))] = -1.0
    k = int(np.unravel_index(np.argmax(d), d.shape)[0]) + 1
    lo = min(max(t[k] - width / 2, t[0]), max(t[-1] - width, t[0]))
    return (float(lo), float(min(lo + width, t[-1])))


@journal_figure
def plot_control(res, title="Control input", zoom=None, color=None, label="controller"):
    """tau_i(t) per joint (left) and a zoom (right), Figs. 6-8. The full view uses a
    symmetric-log axis when the peak is more than 8 times the range after the first
    second, so that the whole range stays visible; the zoom is ``zoom`` = (t0, t1), by
    default 0.2 s around the largest one-step change of the torque after the first
    second (:func:`largest_step_window`). ``label`` picks the line style (:func:`.style.style_of`)."""
    n = res.q.shape[1]
    fig, axes = figure(TWO_COLUMN, 1.75 * n + 0.3, n, 2, gridspec_kw={"width_ratios": [2.0, 1]})
    fig.set_label(title)
    t = res.t
    if zoom is None:
        zoom = largest_step_window(res)
    for i in range(n):
        ax, zx = axes[i]
        kw = line_kw(label, i)
        kw.pop("marker", None)
        kw.update(ls="-", lw=0.7)
        if color is not None:
            kw["color"] = color
        ax.plot(t, res.tau[:, i], **kw)
        ax.set_ylabel(fr"$\tau_{i + 1}$ [N m]")
        ax.set_title(f"({_letter(2 * i)}) joint {i + 1}", loc="left")
        ax.grid(alpha=0.3)
        ax.set_xlim(t[0], t[-1])
        ax.axvspan(zoom[0], zoom[1], color="0.75", alpha=0.6, lw=0)
        steady = res.tau[t >= min(1.0, t[-1] / 2), i]
        finite = res.tau[np.isfinite(res.tau[:, i]), i]
        if steady.size and finite.size:
            _whole_range_axis(ax, steady, finite)
        _zoom_panel(zx, zoom, [(t, res.tau[:, i], kw)],
                    f"({_letter(2 * i + 1)}) joint {i + 1}, {zoom[0]:.3g}-{zoom[1]:.3g} s")
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    return fig, axes


@journal_figure
def plot_bounds_check(rows, title="Theorem 1: reduced sliding dynamics vs bounds"):
    """Time to reach the tolerance from each start (log x) against each surface's bound."""
    fig, axes = figure(TWO_COLUMN, 3.0)
    ax = axes[0, 0]
    fig.set_label(title)
    surfaces = list(dict.fromkeys(r["surface"] for r in rows))
    names = {"ftnsm": "FTNSM: bound (15)", "huang_jia": "Huang-Jia: bound $T_a$",
             "ni": "Ni et al.: bound $T_b$ (derived)"}
    lines = {}
    for k, s in enumerate(surfaces):
        rs = [r for r in rows if r["surface"] == s]
        x = [r["z0_norm"] for r in rs]
        kw = line_kw(s, k)
        kw["label"] = f"{names.get(s, s)}: time"
        ax.plot(x, [r["time"] for r in rs], **kw)
        lines.setdefault(round(rs[0]["bound"], 9), []).append((s, k))
    for bound, who in lines.items():
        c = line_kw(who[0][0], who[0][1])["color"]
        ax.axhline(bound, color=c, ls=(0, (6, 2)), lw=0.8)
        ax.text(0.01, bound, "bound of " + " and ".join(s for s, _ in who) + f": {bound:.2f} s",
                transform=ax.get_yaxis_transform(), ha="left", va="bottom", color=c)
    ax.set_xscale("log")
    ax.set_xlabel(r"initial error $\|z_1(0)\|$ [rad]")
    ax.set_ylabel(rf"time to $\|z_1\| \leq$ {rows[0]['tol']:g} rad [s]")
    ax.grid(alpha=0.3, which="both")
    ax.set_ylim(0, 1.5 * max(max(r["bound"] for r in rows), max(r["time"] for r in rows)))
    ax.legend(loc="upper left", ncol=1)
    return fig, ax
