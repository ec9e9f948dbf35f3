"""Figures in the paper's layout. Every function takes results and returns
``(fig, axes)``; none calls ``show()``. Save with
:func:`fixedtime.plotting.save_figure` (atomic, PNG).

* :func:`plot_tracking`: Fig. 4 / Fig. 9, q_i(t) against q_d,i(t) per joint,
  with a zoom panel on the first seconds;
* :func:`plot_errors`: Fig. 5 / Fig. 10, e_i(t) per joint (left) and |e_i(t)| on
  a log scale (right), where the differences between controllers are small;
* :func:`plot_control`: Figs. 6-8, tau_i(t) of one controller, with a zoom
  panel of 0.2 s in the steady part that shows chattering (or its absence);
* :func:`plot_bounds_check`: reduced sliding dynamics times against the bounds.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from .._report import COLOR_CYCLE as _COLORS
from .._report import STYLE_CYCLE as _STYLES
from .._report import figure_maker

__all__ = ["plot_tracking", "plot_errors", "plot_control", "plot_bounds_check"]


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
            ax.plot(t[m], y[m], **kw)
            lo, hi = min(lo, float(y[m].min())), max(hi, float(y[m].max()))
    ax.set_xlim(*xlim)
    if np.isfinite(lo):
        pad = 0.08 * max(hi - lo, 1e-9)
        ax.set_ylim(lo - pad, hi + pad)
    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.set_title(title, fontsize=10, loc="left")
    ax.grid(alpha=0.3)


def _letter(i):
    return "abcdefgh"[i] if i < 8 else str(i + 1)


@figure_maker
def plot_tracking(results, title="Position tracking", zoom=(0.0, 3.0)):
    """q_i(t) of each run against the reference (Fig. 4 / Fig. 9); the right
    column zooms on the first seconds."""
    pairs = _pairs(results)
    n = pairs[0][1].q.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(11.0, 3.0 * n), constrained_layout=True, squeeze=False,
                             gridspec_kw={"width_ratios": [2.2, 1]})
    ref = pairs[0][1]
    for i in range(n):
        ax, zx = axes[i]
        series = [(ref.t, ref.q_ref[:, i], dict(color="k", ls="--", lw=1.6, label="reference $q_d$"))]
        for k, (label, res) in enumerate(pairs):
            series.append((res.t, res.q[:, i], dict(color=_COLORS[k % 6], ls=_STYLES[k % 6], lw=1.1, label=label)))
        for t, y, kw in series:
            ax.plot(t, y, **kw)
        ax.set_ylabel(f"$q_{i + 1}$ [rad]")
        ax.set_title(f"({_letter(i)}) joint {i + 1}", fontsize=10, loc="left")
        ax.grid(alpha=0.3)
        ax.set_xlim(ref.t[0], ref.t[-1])
        zl = (zoom[0], min(zoom[1], ref.t[-1]))
        _zoom_panel(zx, zl, series, f"joint {i + 1}, first {zl[1] - zl[0]:g} s")
        zx.set_ylabel(f"$q_{i + 1}$ [rad]")
    axes[0, 0].legend(loc="best", fontsize=8, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig, axes


@figure_maker
def plot_errors(results, title="Tracking errors", floor=1e-7):
    """e_i(t) per joint (left column) and |e_i(t)| on a log scale (right), Fig. 5 / Fig. 10."""
    pairs = _pairs(results)
    n = pairs[0][1].q.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(11.0, 3.0 * n), sharex=True, constrained_layout=True, squeeze=False)
    for i in range(n):
        lin, lg = axes[i]
        for k, (label, res) in enumerate(pairs):
            e = res.error[:, i]
            kw = dict(color=_COLORS[k % 6], ls=_STYLES[k % 6], lw=1.0, label=label)
            lin.plot(res.t, e, **kw)
            lg.plot(res.t, np.maximum(np.abs(e), floor), **kw)
        lin.axhline(0.0, color="k", lw=0.6)
        lin.set_ylabel(f"$e_{i + 1} = q_{i + 1} - q_{{d,{i + 1}}}$ [rad]")
        lin.set_title(f"({_letter(i)}) joint {i + 1}", fontsize=10, loc="left")
        lg.set_yscale("log")
        lg.set_ylabel(f"$|e_{i + 1}|$ [rad] (log)")
        lg.set_title(f"joint {i + 1}, log scale", fontsize=10, loc="left")
        lin.grid(alpha=0.3)
        lg.grid(alpha=0.3, which="major")
    axes[0, 0].legend(fontsize=8)
    t = pairs[0][1].t
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
        ax.set_xlim(t[0], t[-1])
    fig.suptitle(title)
    return fig, axes


@figure_maker
def plot_control(res, title="Control input", zoom=None, color=None):
    """tau_i(t) per joint (left) and a 0.2 s zoom in the steady part (right),
    which shows chattering or its absence (Figs. 6-8)."""
    n = res.q.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(11.0, 3.0 * n), constrained_layout=True, squeeze=False,
                             gridspec_kw={"width_ratios": [2.2, 1]})
    t = res.t
    if zoom is None:
        mid = 10.0 if t[-1] >= 10.2 else 0.5 * (t[0] + t[-1])
        zoom = (mid, min(mid + 0.2, t[-1]))
    for i in range(n):
        ax, zx = axes[i]
        kw = dict(color=color or _COLORS[i % 6], lw=0.8)
        ax.plot(t, res.tau[:, i], **kw)
        ax.set_ylabel(fr"$\tau_{i + 1}$ [N m]")
        ax.set_title(f"({_letter(i)}) joint {i + 1}", fontsize=10, loc="left")
        ax.grid(alpha=0.3)
        ax.set_xlim(t[0], t[-1])
        ax.axvspan(zoom[0], zoom[1], color="0.8", alpha=0.6)
        # keep the initial spike from flattening the rest of the trace
        steady = res.tau[t >= min(1.0, t[-1] / 2), i]
        if steady.size:
            lo, hi = float(steady.min()), float(steady.max())
            full_lo, full_hi = float(res.tau[:, i].min()), float(res.tau[:, i].max())
            span = max(hi - lo, 1e-6)
            if full_hi - full_lo > 8 * span:
                ax.set_ylim(lo - 1.5 * span, hi + 1.5 * span)
                ax.text(0.01, 0.03, f"range in the first second [{full_lo:.3g}, {full_hi:.3g}] N m clipped",
                        transform=ax.transAxes, fontsize=7, color="0.3")
        _zoom_panel(zx, zoom, [(t, res.tau[:, i], kw)], f"joint {i + 1}, zoom {zoom[0]:g}-{zoom[1]:g} s")
        zx.set_ylabel(fr"$\tau_{i + 1}$ [N m]")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig, axes


@figure_maker
def plot_bounds_check(rows, title="Theorem 1: reduced sliding dynamics vs bounds"):
    """Time to reach the tolerance from each start (log x) against each surface's bound."""
    fig, ax = plt.subplots(figsize=(8.0, 4.0), constrained_layout=True)
    surfaces = list(dict.fromkeys(r["surface"] for r in rows))
    names = {"ftnsm": "FTNSM (chi, Theta on ||z||): bound (15)", "huang_jia": "Huang-Jia: bound T_a",
             "ni": "Ni et al.: bound T_b (derived)"}
    lines = {}
    for k, s in enumerate(surfaces):
        rs = [r for r in rows if r["surface"] == s]
        x = [r["z0_norm"] for r in rs]
        ax.plot(x, [r["time"] for r in rs], "o-", color=_COLORS[k], label=f"{names.get(s, s)}: time")
        lines.setdefault(round(rs[0]["bound"], 9), []).append((s, k))
    for bound, who in lines.items():
        ax.axhline(bound, color=_COLORS[who[0][1]], ls="--", lw=1.0)
        ax.text(0.01, bound, "bound of " + " and ".join(s for s, _ in who) + f": {bound:.2f} s",
                transform=ax.get_yaxis_transform(), ha="left", va="bottom", fontsize=8,
                color=_COLORS[who[0][1]])
    ax.set_xscale("log")
    ax.set_xlabel(r"initial error $\|z_1(0)\|$ [rad]")
    ax.set_ylabel(rf"time to $\|z_1\| \leq$ {rows[0]['tol']:g} rad [s]")
    ax.grid(alpha=0.3, which="both")
    ax.set_ylim(0, 1.5 * max(max(r["bound"] for r in rows), max(r["time"] for r in rows)))
    ax.legend(fontsize=8, loc="upper left", ncol=1)
    ax.set_title(title)
    return fig, ax
