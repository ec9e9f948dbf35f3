"""Figure of one robustness sweep (``fixedtime.studies.robustness``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np

from .style import TWO_COLUMN, caption, color_of, journal_figure, legend_entries, style_of, wrap_title

__all__ = ["plot_factor"]


@journal_figure
def plot_factor(factor, curves, baselines, metrics, rms_fail):
    """One row per series of the factor, one column per metric.

    ``factor``: the sweep's description (``key``, ``label``, ``log``, ``harder``,
    ``baseline_label``); ``curves``: {series: {variant: (values, {metric: array,
    "bad": array})}} (medians over seeds); ``baselines``: {variant: {metric:
    value}}; ``metrics``: ((metric, axis label), ...); ``rms_fail``: the RMS
    failure threshold drawn dashed. Returns (fig, axes)."""
    key = factor.key
    series = list(curves)
    height = (TWO_COLUMN / len(metrics)) * 0.95 * len(series) + 0.9
    fig, axes = plt.subplots(len(series), len(metrics), figsize=(TWO_COLUMN, height),
                             squeeze=False)
    for i, s in enumerate(series):
        for j, (m, mlabel) in enumerate(metrics):
            ax = axes[i, j]
            x = np.zeros(0)
            for vi, (label, (x, agg)) in enumerate(curves[s].items()):
                if x.size == 0:
                    continue
                y = agg[m]
                c = color_of(label, vi)
                fin = np.isfinite(y) & (y > 0)
                _, ls, mk = style_of(label, vi)
                ax.plot(x[fin], y[fin], color=c, ls=ls, marker=mk, ms=3.5, mfc="white", lw=1.1, label=label)
                bad = agg["bad"] > 0
                if m == "rms":
                    bad = bad | ~np.isfinite(y)
                if bad.any():
                    # failed runs: a cross on the upper edge
                    # (staggered per variant so that coincident failures stay visible)
                    ax.plot(x[bad], np.full(bad.sum(), 1.0 - 0.05 * vi), "x", color=c, ms=8, mew=2,
                            transform=ax.get_xaxis_transform(), clip_on=False)
                b = baselines[label][m]
                if np.isfinite(b) and b > 0:
                    ax.axhline(b, color=c, ls=":", lw=1)
            if m == "rms":
                ax.axhline(rms_fail, color="0.4", ls="--", lw=1)
            if factor.log:
                ax.set_xscale("log")
            ax.set_yscale("log")
            if factor.harder == "down":
                ax.invert_xaxis()
            if key == "param_scale":
                ax.axvline(1.2, color="0.6", lw=0.8)
                ticks = [v for v in (0.25, 0.5, 1.0, 2.0, 4.0) if x.size and x.min() <= v <= x.max()]
                ax.set_xticks(ticks)
                ax.set_xticklabels([f"{v:g}" for v in ticks])
                ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.grid(True, which="major", alpha=0.25)
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            if i == len(series) - 1:
                ax.set_xlabel(factor.label)
            unit = mlabel[mlabel.index(" ["):].strip() if " [" in mlabel else ""
            ax.set_ylabel(unit)
            ttl = mlabel.split(" [")[0]
            wrap_title(ax, f"{ttl}" + (f" ({s})" if s else ""))
    h, lab = legend_entries(axes)
    fig.legend(h, lab, loc="outside lower center", ncol=min(4, len(h)))
    caption(fig, f"{key} sweep, paper case 1 (dotted: {factor.baseline_label}; dashed: RMS failure threshold "
                 f"{rms_fail:g} rad; x: diverged/non-finite)")
    return fig, axes
