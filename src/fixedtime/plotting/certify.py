"""Figures of the certification study (``fixedtime.studies.certify``).

Each function takes the study's per-run arrays and returns ``(fig, axes)``."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .._report import color_of

__all__ = ["plot_certify_closed_loop", "plot_certify_reduced", "plot_certify_remark2", "quantile_curves"]

_BOUND_STYLE = {
    "Theorem 1 (15)": dict(color="k", ls="-"),
    "Remark 2 T_a": dict(color="tab:red", ls="--"),
    "Remark 2 T_b printed": dict(color="tab:purple", ls="-."),
    "Remark 2 T_b derived": dict(color="tab:olive", ls=":"),
    "T_bar+T_sigma (reconstructed, min over l)": dict(color="tab:brown", ls="--"),
    "T_bar+T_sigma (reconstructed, max over l)": dict(color="tab:brown", ls=":"),
    "paper's T = T_bar+T_sigma claim": dict(color="tab:gray", ls="-"),
}


def quantile_curves(x, y, edges, qs=(0.5, 0.9, 1.0)):
    """Per log-bin of x the quantiles of y (inf counts as not settled: a bin
    with more than 1-q of its runs unsettled has no q-quantile)."""
    centers, curves = [], {q: [] for q in qs}
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (x >= lo) & (x < hi)
        if m.sum() < 5:
            continue
        centers.append(math.sqrt(lo * hi))
        v = np.sort(y[m])
        for q in qs:
            j = min(int(math.ceil(q * v.size)) - 1, v.size - 1)
            curves[q].append(v[max(j, 0)])
    return np.array(centers), {q: np.array(c) for q, c in curves.items()}


_FLOOR = 5e-3  # s: runs already within tolerance at t = 0 are drawn here on the log axis


def _panel(ax, x, y, horizon, bl, title, xlabel, show_bounds=True, color="tab:blue", logy=False):
    fin = np.isfinite(y)
    yy = np.maximum(y, _FLOOR) if logy else y
    ax.scatter(x[fin], yy[fin], s=3, alpha=0.35, color=color, lw=0, rasterized=True)
    top = (horizon * 1.25 if logy else horizon * 1.08) if math.isfinite(horizon) else None
    if (~fin).any() and top is not None:
        ax.scatter(x[~fin], np.full((~fin).sum(), top), s=6, marker="x", color="tab:red", lw=0.6,
                   label="did not settle / failed (drawn above the horizon)")
    edges = np.logspace(math.log10(max(x.min(), 1e-12)), math.log10(x.max()) + 1e-9, 16)
    c, curves = quantile_curves(x, yy, edges)
    for q, ls in zip(curves, ("-", "--", ":")):
        v = curves[q]
        if v.size:
            ok = np.isfinite(v)
            ax.plot(c[ok], v[ok], ls, color="navy", lw=1.4, label=f"{'max' if q == 1 else f'{int(q * 100)}%'} per bin")
    ymax = (top * (1.6 if logy else 1.04)) if top is not None else None
    if show_bounds:
        for name, v in bl.items():
            off = " (above the plot in some panels)" if ymax is not None and v > ymax else ""
            ax.axhline(v, lw=1.0, label=f"{name} = {v:.3g} s{off}", **_BOUND_STYLE.get(name, {}))
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("settling time [s]")
    if (~fin).any() and top is not None:
        title += f"\n{100 * (~fin).mean():.1f}% did not settle / failed"
    ax.set_title(title, fontsize=9)
    if top is not None:
        ax.axhline(horizon, color="0.6", lw=0.6)
        if logy:
            ax.set_yscale("log")
            ax.set_ylim(_FLOOR * 0.7, ymax)
        else:
            ax.set_ylim(-0.02 * top, ymax)
    ax.grid(alpha=0.3)


def plot_certify_closed_loop(mag, data, configs, tolerances, t_final, bounds):
    """Closed loop: settling time against the initial error, one row per
    tolerance (+ the ||sigma|| band), one column per configuration.
    ``mag``: initial error magnitude per run; ``data``: {"<config>/conv" (B, K),
    "<config>/sigma_time" (B,), "<config>/sigma_band"}; ``bounds``: {name: s}."""
    d, bl = data, bounds
    B = mag.size
    configs, tolerances, t_final = tuple(configs), tuple(tolerances), float(t_final)
    # closed loop: one row per tolerance (+ sigma), one column per configuration
    rows = len(tolerances) + 1
    cols = len(configs)
    fig, axes = plt.subplots(rows, cols, figsize=(3.8 * cols, 3.2 * rows), squeeze=False, sharex=True)
    for j, c in enumerate(configs):
        for k, tol in enumerate(tolerances):
            _panel(axes[k, j], mag, d[f"{c}/conv"][:, k], t_final, bl, f"{c}: max|e_i| <= {tol:g} rad",
                   "||(e0, de0)||", logy=True)
        sg = d[f"{c}/sigma_time"]
        ax = axes[-1, j]
        if np.isnan(sg).all():
            ax.text(0.5, 0.5, f"{c}: no sliding variable", ha="center", va="center", transform=ax.transAxes)
            ax.set_axis_off()
        else:
            _panel(ax, mag, sg, t_final, bl, f"{c}: ||sigma|| <= {float(d[f'{c}/sigma_band']):.3g}",
                   "||(e0, de0)||", logy=True)
    h, lab = [], []
    for ax in axes.ravel():
        for hh, ll in zip(*ax.get_legend_handles_labels()):
            if ll.split(" = ")[0] not in [x.split(" = ")[0] for x in lab]:
                h.append(hh)
                lab.append(ll)
    fig.legend(h, lab, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"Closed loop, {B} starts per configuration, horizon {t_final:g} s (grey line); red x: did "
                 f"not settle or failed; runs within tolerance from t = 0 drawn at {_FLOOR * 1e3:g} ms", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    return fig, axes


def plot_certify_reduced(mag_r, data, tolerances, samples, bounds, surfaces, surface_bound):
    """Reduced sliding dynamics: time to each tolerance and to z1 = 0 against
    ||e0||, one panel per surface. Returns (fig, axes)."""
    d, bl = data, bounds
    SURFACES, SURFACE_BOUND = tuple(surfaces), dict(surface_bound)
    # reduced dynamics: one panel per surface
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), squeeze=False, sharey=True)
    colors = ("tab:green", "tab:orange", "tab:blue")
    for j, surf in enumerate(SURFACES):
        ax = axes[0, j]
        T = d[f"reduced_{surf}/time"]
        T0 = d[f"reduced_{surf}/time_zero"]
        for k, tol in enumerate(tolerances):
            ax.scatter(mag_r, T[:, k], s=2, alpha=0.3, lw=0, color=colors[k % 3], rasterized=True,
                       label=f"max|z1_i| <= {tol:g}")
        sub = {k: v for k, v in bl.items() if "T_bar" not in k}
        _panel(ax, mag_r, T0, math.inf, sub, f"reduced dynamics, surface {surf} ({SURFACE_BOUND[surf]} claimed)",
               "||e0|| [rad]", color="k")
        ax.set_ylim(-0.3, 1.1 * max(max(sub.values()), np.nanmax(T0)))
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=5, fontsize=8, frameon=False, markerscale=4)
    fig.suptitle(f"Reduced sliding dynamics of Theorem 1 from {samples} starts: time to tolerance (colours) and "
                 f"to z1 = 0 (black)", fontsize=11)
    fig.tight_layout(rect=(0, 0.13, 1, 0.95))
    return fig, axes


def plot_certify_remark2(mag, mag_r, data, configs, tolerances, t_final, bounds, surfaces, late_fraction):
    """Remark 2: median and max time per bin of every sliding variable, on the
    reduced dynamics and in the closed loop (a run that settles after
    ``late_fraction`` x the horizon is not counted). Returns (fig, axes)."""
    d, bl = data, bounds
    SURFACES = tuple(surfaces)
    B = mag.size
    LATE_FRACTION = late_fraction

    def _confirmed(t, horizon):
        return np.where(t > late_fraction * horizon, np.inf, t)

    # Remark 2 overlay: median and max per bin, every surface, both levels
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.0), squeeze=False)
    sc = {surf: color_of(surf, k) for k, surf in enumerate(SURFACES)}
    ax = axes[0, 0]
    edges = np.logspace(math.log10(mag_r.min()), math.log10(mag_r.max()) + 1e-9, 16)
    for surf in SURFACES:
        c, cur = quantile_curves(mag_r, d[f"reduced_{surf}/time_zero"], edges)
        ax.plot(c, cur[0.5], "-", color=sc[surf], label=f"{surf} median")  # noqa: E501
        ax.plot(c, cur[1.0], ":", color=sc[surf], label=f"{surf} max")
    for name in ("Theorem 1 (15)", "Remark 2 T_a", "Remark 2 T_b printed"):
        ax.axhline(bl[name], lw=0.8, label=f"{name} = {bl[name]:.3g} s", **_BOUND_STYLE[name])
    ax.set_xscale("log")
    ax.set_xlabel("||e0|| [rad]")
    ax.set_ylabel("time to z1 = 0 [s]")
    ax.set_title("Reduced dynamics (on the surface)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    surf_cl = [x for x in SURFACES if x in configs]
    panels = [(axes[0, 1], "conv", f"time to max|e_i| <= {tolerances[0]:g} rad [s]",
               f"Closed loop, tolerance {tolerances[0]:g} rad"),
              (axes[0, 2], "sigma_time", "time to ||sigma|| band [s]", "Closed loop, ||sigma|| into its band")]
    for ax, fld, ylab, title in panels:
        if not (surf_cl and B):
            ax.set_axis_off()
            continue
        edges = np.logspace(math.log10(mag.min()), math.log10(mag.max()) + 1e-9, 13)
        drew = False
        for surf in surf_cl:
            y = d[f"{surf}/{fld}"]
            y = _confirmed(y[:, 0] if y.ndim == 2 else y, t_final)
            c, cur = quantile_curves(mag, np.maximum(y, _FLOOR), edges)
            for q, ls in ((0.5, "-"), (1.0, ":")):
                ok = np.isfinite(cur[q])
                drew = drew or bool(ok.any())
                ax.plot(c[ok], cur[q][ok], ls, color=sc[surf], label=f"{surf} {'median' if q == 0.5 else 'max'}")
            ax.plot([], [], " ", label=f"{surf}: {100 * np.isfinite(y).mean():.1f}% settled before "
                                       f"{LATE_FRACTION * t_final:g} s")
        ax.set_xscale("log")
        ax.set_xlabel("||(e0, de0)||")
        ax.set_ylabel(ylab)
        if drew:  # a log axis needs a positive value: with nothing settled there is none
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no bin settled", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(title + "\n(median / max per bin, drawn while half / all of the bin settled)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Remark 2: which sliding variable converges fastest under the same gains?", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return fig, axes
