"""Figures of the gain-tuning study (``fixedtime.studies.tuning``)."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .style import TWO_COLUMN, caption, color_of, journal_figure, wrap_title

__all__ = ["plot_history", "plot_comparison"]


@journal_figure
def plot_history(trials, controller):
    """Score per trial (feasible / penalised) and the best so far; ``trials``:
    Optuna frozen trials (``number``, ``value``, ``user_attrs``). Returns (fig, ax)."""
    num = np.array([t.number for t in trials])
    val = np.array([t.value for t in trials])
    feas = np.array([bool(t.user_attrs.get("feasible", False)) for t in trials])
    order = np.argsort(num)
    num, val, feas = num[order], val[order], feas[order]
    fig, ax = plt.subplots(figsize=(TWO_COLUMN, 3.6))
    if feas.any():
        ax.semilogy(num[feas], val[feas], "o", ms=3, color="#0072B2", label="feasible trial: worst-case RMS")
        best = np.minimum.accumulate(np.where(feas, val, np.inf))
        ok = np.isfinite(best)
        ax.semilogy(num[ok], best[ok], "-", color="#D55E00", lw=2, label="best so far")
        top = np.max(val[feas])
    else:
        top = 1.0
    if (~feas).any():
        ax.semilogy(num[~feas], np.full((~feas).sum(), top * 1.5), "x", ms=4, color="0.5",
                    label="penalised (limit broken / diverged), drawn at top")
    paper_trials = [t for t in trials if t.user_attrs.get("start") == "paper gains"]
    for t in paper_trials:
        y = t.value if t.user_attrs.get("feasible") else top * 1.5
        ax.semilogy([t.number], [y], "s", ms=8, mfc="none", mec="k",
                    label="paper gains" + ("" if t.user_attrs.get("feasible") else " (break a limit)"))
    ax.set_xlabel("trial")
    ax.set_ylabel("worst-case RMS error over the ensemble [rad]")
    wrap_title(ax, f"{controller}: optimisation history ({len(trials)} trials)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    return fig, ax


@journal_figure
def plot_comparison(rows, found, spec):
    """Paper vs tuned gains: case 1 error and torque, and the worst-case RMS on
    case 1 and the held-out ensemble. ``rows``: {(controller, "paper"|"tuned"):
    {"case1": Evaluation, "heldout": Evaluation, "result": Result}}. Returns (fig, axes)."""
    fig, axes = plt.subplots(2, 2, figsize=(TWO_COLUMN, 5.6))
    colors = {c: color_of(c, k) for k, c in enumerate(found)}
    ax = axes[0, 0]
    for c in found:
        for label, ls in (("paper", "--"), ("tuned", "-")):
            res = rows[(c, label)]["result"]
            en = np.linalg.norm(res.error, axis=1)
            ax.semilogy(res.t, np.maximum(en, 1e-9), ls, color=colors[c], lw=1, label=f"{c} {label}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||q - q_d|| [rad]")
    wrap_title(ax, "paper case 1: tracking error")
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[0, 1]
    for c in found:
        for label, ls in (("paper", "--"), ("tuned", "-")):
            res = rows[(c, label)]["result"]
            ax.plot(res.t, res.tau[:, 0], ls, color=colors[c], lw=0.8, label=f"{c} {label}")
    ax.set_xlim(0, 10)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tau_1 [N m]")
    wrap_title(ax, "paper case 1: joint-1 torque (first 10 s)")
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="outside lower center", ncol=min(3, len(h)))
    ax.grid(True, alpha=0.3)
    for ax, key, title in ((axes[1, 0], "case1", "paper case 1: RMS error [5, 30] s"),
                           (axes[1, 1], "heldout", "held-out ensemble: worst-case RMS error")):
        x = np.arange(len(found))
        for k, (label, off) in enumerate((("paper", -0.2), ("tuned", 0.2))):
            vals = [rows[(c, label)][key].worst_rms for c in found]
            feas = [rows[(c, label)][key].feasible for c in found]
            top = max([v for v in vals if math.isfinite(v)] + [1e-6]) * 3
            for i, (v, f) in enumerate(zip(vals, feas)):
                h = v if math.isfinite(v) else top
                ax.bar(x[i] + off, h, width=0.38, color=colors[found[i]], alpha=0.45 if label == "paper" else 0.95,
                       hatch=None if f else "xx", edgecolor="k")
                # the value on its bar, turned upright so that neighbouring bars' labels never overlap
                ax.text(x[i] + off, h, " " + ("%.2g" % v if math.isfinite(v) else "diverged") + ("" if f else " (limit)"),
                        ha="center", va="bottom", rotation=90)
        ax.set_yscale("log")
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi * (hi / lo) ** 0.6)     # room above the bars for their upright labels
        ax.set_xticks(x, [f"{c}\npaper | tuned" for c in found])
        ax.set_ylabel("RMS error [rad]")
        wrap_title(ax, title + " (hatched: breaks a limit)")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    caption(fig, f"paper vs tuned gains (limits: peak {spec.limits.peak_torque:g} N m, "
                 f"TV {spec.limits.chattering:g} N m/s)")
    return fig, axes
