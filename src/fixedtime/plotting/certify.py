"""Figures of the certification study (``fixedtime.studies.certify``).

Each function takes the study's per-run arrays and returns ``(fig, axes)``."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .style import TWO_COLUMN, caption, color_of, journal_figure, legend_entries, wrap_title

__all__ = ["plot_certify_closed_loop", "plot_certify_reduced", "plot_certify_remark2", "quantile_curves",
           "plot_certify_continuous", "plot_certify_sampled", "plot_certify_physical"]

_BOUND_STYLE = {
    "Theorem 1 (15)": dict(color="k", ls="-"),
    "Remark 2 T_a": dict(color="#D55E00", ls="--"),
    "Remark 2 T_b printed": dict(color="#CC79A7", ls="-."),
    "Remark 2 T_b derived": dict(color="#009E73", ls=":"),
    "T_bar+T_sigma (reconstructed, min over l)": dict(color="#E69F00", ls="--"),
    "T_bar+T_sigma (reconstructed, max over l)": dict(color="#E69F00", ls=":"),
    "paper's T = T_bar+T_sigma claim": dict(color="0.45", ls="-"),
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


def _log_xlim(ax, x):
    """Limits of a log x-axis from the positive values of ``x``: a log axis with no positive
    data (too few runs to draw a curve, only lines across the axes) cannot place its ticks."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x) & (x > 0)]
    if x.size:
        lo, hi = float(x.min()), float(x.max())
        ax.set_xlim(lo / 1.5, hi * 1.5)
    else:
        ax.set_xlim(1e-3, 1e2)


def _panel(ax, x, y, horizon, bl, title, xlabel, show_bounds=True, color="#0072B2", logy=False):
    fin = np.isfinite(y)
    yy = np.maximum(y, _FLOOR) if logy else y
    ax.scatter(x[fin], yy[fin], s=3, alpha=0.35, color=color, lw=0, rasterized=True)
    top = (horizon * 1.25 if logy else horizon * 1.08) if math.isfinite(horizon) else None
    if (~fin).any() and top is not None:
        ax.scatter(x[~fin], np.full((~fin).sum(), top), s=6, marker="x", color="#D55E00", lw=0.6,
                   label="did not settle / failed (drawn above the horizon)")
    edges = np.logspace(math.log10(max(x.min(), 1e-12)), math.log10(x.max()) + 1e-9, 16)
    c, curves = quantile_curves(x, yy, edges)
    for q, ls in zip(curves, ("-", "--", ":")):
        v = curves[q]
        if v.size:
            ok = np.isfinite(v)
            ax.plot(c[ok], v[ok], ls, color="#000000", lw=1.4, label=f"{'max' if q == 1 else f'{int(q * 100)}%'} per bin")
    ymax = (top * (1.6 if logy else 1.04)) if top is not None else None
    if show_bounds:
        for name, v in bl.items():
            ax.axhline(v, lw=1.0, label=f"{name} = {v:.3g} s", **_BOUND_STYLE.get(name, {}))
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("settling time [s]")
    if (~fin).any() and top is not None:
        title += f"\n{100 * (~fin).mean():.1f}% did not settle / failed"
    wrap_title(ax, title)
    if top is not None:
        ax.axhline(horizon, color="0.6", lw=0.6)
        if logy:
            ax.set_yscale("log")
            ax.set_ylim(_FLOOR * 0.7, ymax)
        else:
            ax.set_ylim(-0.02 * top, ymax)
    ax.grid(alpha=0.3)


@journal_figure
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
    fig, axes = plt.subplots(rows, cols, figsize=(TWO_COLUMN, (TWO_COLUMN / cols) * 0.9 * rows + 1.0), squeeze=False, sharex=True)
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
    fig.legend(h, lab, loc="outside lower center", ncol=2, frameon=False)
    caption(fig, f"Closed loop, {B} starts per configuration, horizon {t_final:g} s (grey line); red x: did "
                 f"not settle or failed; runs within tolerance from t = 0 drawn at {_FLOOR * 1e3:g} ms")
    return fig, axes


@journal_figure
def plot_certify_reduced(mag_r, data, tolerances, samples, bounds, surfaces, surface_bound):
    """Reduced sliding dynamics: time to each tolerance and to z1 = 0 against
    ||e0||, one panel per surface. Returns (fig, axes)."""
    d, bl = data, bounds
    SURFACES, SURFACE_BOUND = tuple(surfaces), dict(surface_bound)
    # reduced dynamics: one panel per surface
    fig, axes = plt.subplots(1, 3, figsize=(TWO_COLUMN, 3.4), squeeze=False, sharey=True)
    colors = ("#009E73", "#E69F00", "#0072B2")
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
    fig.legend(h, lab, loc="outside lower center", ncol=3, frameon=False, markerscale=4)
    caption(fig, f"Reduced sliding dynamics of Theorem 1 from {samples} starts: time to tolerance (colours) and "
                 f"to z1 = 0 (black)")
    return fig, axes


@journal_figure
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
    fig, axes = plt.subplots(1, 3, figsize=(TWO_COLUMN, 4.4), squeeze=False)
    sc = {surf: color_of(surf, k) for k, surf in enumerate(SURFACES)}
    ax = axes[0, 0]
    edges = np.logspace(math.log10(mag_r.min()), math.log10(mag_r.max()) + 1e-9, 16)
    drew = False
    for surf in SURFACES:
        c, cur = quantile_curves(mag_r, d[f"reduced_{surf}/time_zero"], edges)
        drew = drew or bool(c.size)
        ax.plot(c, cur[0.5], "-", color=sc[surf], label=f"{surf} median")  # noqa: E501
        ax.plot(c, cur[1.0], ":", color=sc[surf], label=f"{surf} max")
    for name in ("Theorem 1 (15)", "Remark 2 T_a", "Remark 2 T_b printed"):
        ax.axhline(bl[name], lw=0.8, label=f"{name} = {bl[name]:.3g} s", **_BOUND_STYLE[name])
    ax.set_xscale("log")
    _log_xlim(ax, mag_r)
    if not drew:
        ax.text(0.5, 0.5, "too few starts per bin (5 needed)", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("||e0|| [rad]")
    ax.set_ylabel("time to z1 = 0 [s]")
    wrap_title(ax, "Reduced dynamics (on the surface)")
    ax.grid(alpha=0.3)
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
        settled = []
        for surf in surf_cl:
            y = d[f"{surf}/{fld}"]
            y = _confirmed(y[:, 0] if y.ndim == 2 else y, t_final)
            c, cur = quantile_curves(mag, np.maximum(y, _FLOOR), edges)
            for q, ls in ((0.5, "-"), (1.0, ":")):
                ok = np.isfinite(cur[q])
                drew = drew or bool(ok.any())
                ax.plot(c[ok], cur[q][ok], ls, color=sc[surf], label=f"{surf} {'median' if q == 0.5 else 'max'}")
            settled.append(f"{surf} {100 * np.isfinite(y).mean():.0f}%")
        ax.set_xscale("log")
        _log_xlim(ax, mag)
        ax.set_xlabel("||(e0, de0)||")
        ax.set_ylabel(ylab)
        if drew:  # a log axis needs a positive value: with nothing settled there is none
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no bin of 5 or more runs settled", ha="center", va="center", transform=ax.transAxes)
        wrap_title(ax, f"{title}; settled before {LATE_FRACTION * t_final:g} s: " + ", ".join(settled))
        ax.grid(alpha=0.3)
    h, lab = legend_entries(axes)
    fig.legend(h, lab, loc="outside lower center", ncol=3, frameon=False)
    caption(fig, "Remark 2: which sliding variable converges fastest under the same gains? Median (solid) and "
                 "max (dotted) per bin, drawn while half / all of the bin settled.")
    return fig, axes


# ---- the three-part verdict --------------------------------------------------------------------

_VERDICT_COLORS = {"holds": "#009E73", "fails": "#D55E00", "inconclusive": "#E69F00"}
_THEOREM1 = "Theorem 1 (15)"


def _theorem1_line(ax, bounds, **kw):
    if _THEOREM1 in bounds:
        v = bounds[_THEOREM1]
        ax.axhline(v, lw=1.0, label=f"{_THEOREM1} = {v:.3g} s", **{**_BOUND_STYLE[_THEOREM1], **kw})


@journal_figure
def plot_certify_continuous(mag, settle_time, verdict, min_step, bounds, tol, horizon, bound_time=None,
                            error_label="max_i |e_i|"):
    """Continuous-time part: settling time (error-controlled integration) against
    ||(e0, de0)|| coloured by verdict, beside the Theorem 1 bound, and the smallest
    accepted step of each start. Returns (fig, axes)."""
    mag = np.asarray(mag, dtype=float)
    settle_time = np.asarray(settle_time, dtype=float)
    verdict = np.asarray(verdict).astype(str)
    fig, axes = plt.subplots(1, 2, figsize=(TWO_COLUMN, 3.4), squeeze=False)
    ax = axes[0, 0]
    top = horizon * 1.25
    for v, col in _VERDICT_COLORS.items():
        m = verdict == v
        if not m.any():
            continue
        y = np.where(np.isfinite(settle_time[m]), np.maximum(settle_time[m], _FLOOR), top)
        ax.scatter(mag[m], y, s=18, color=col, label=f"{v}: {int(m.sum())}", zorder=3)
    _theorem1_line(ax, bounds)
    if bound_time is not None and not (_THEOREM1 in bounds and abs(bounds[_THEOREM1] - bound_time) < 1e-12):
        ax.axhline(bound_time, color="0.45", lw=1.0, ls="--", label=f"bound tested = {bound_time:.3g} s")
    ax.axhline(horizon, color="0.6", lw=0.6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_xlim(ax, mag)
    ax.set_ylim(_FLOOR * 0.7, top * 1.6)
    ax.set_xlabel("||(e0, de0)||")
    ax.set_ylabel(f"time to {error_label} <= {tol:g} rad for good [s]")
    wrap_title(ax, f"Continuous time: settling time per start\n(not settled: drawn above the {horizon:g} s horizon "
                 f"(grey); settled at t = 0: drawn at {_FLOOR * 1e3:g} ms)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax = axes[0, 1]
    ms = np.asarray(min_step, dtype=float)
    ok = np.isfinite(ms) & (ms > 0)
    for v, col in _VERDICT_COLORS.items():
        m = (verdict == v) & ok
        if m.any():
            ax.scatter(mag[m], ms[m], s=18, color=col, label=v, zorder=3)
    ax.set_xscale("log")
    _log_xlim(ax, mag)
    if ok.any():
        ax.set_yscale("log")
    ax.set_xlabel("||(e0, de0)||")
    ax.set_ylabel("smallest accepted step [s]")
    wrap_title(ax, "Continuous time: how small the error control had to step\n(inconclusive: the minimum step "
                 "or the step budget was reached)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    return fig, axes


def _ladder_x(steps, dt_paper):
    """x positions [s] of the ladder's rungs: the step, and for the paper's setting its RK4 step."""
    return np.array([dt_paper if st == "paper" else float(st) for st in steps])


@journal_figure
def plot_certify_sampled(steps, labels, radius, bracket, r_lo, r_hi, grid, grid_settle, grid_converged, bounds,
                         horizon, tol, dt_paper=1e-3, limited=None, torque_limit=None, limit_label=None):
    """Sampled part. Left: survivable radius against the step (log-log), one line per
    direction, "below" / "above" the bracket drawn at its ends with triangles; the
    paper's setting (controller at every RK4 stage) as stars. Right: the settling time
    of the grid runs against ||(e0, de0)|| per step, beside the Theorem 1 bound, with the
    median survivable radius of each step as a vertical line.

    ``radius``, ``bracket``: (S, D) per rung and direction; ``grid`` (G,);
    ``grid_settle``, ``grid_converged``: (S, D, G); ``limited``: (S, D) radii under the
    torque limit (optional); ``limit_label``: how the legend names that limit (default
    "|tau| <= {torque_limit} N m"). Returns (fig, axes)."""
    radius = np.asarray(radius, dtype=float)
    bracket = np.asarray(bracket).astype(str)
    S, D = radius.shape
    x = _ladder_x(steps, dt_paper)
    zoh = np.array([st != "paper" for st in steps])
    fig, axes = plt.subplots(1, 2, figsize=(TWO_COLUMN, 3.6), squeeze=False)
    ax = axes[0, 0]
    shown = np.where(bracket == "below", r_lo, np.where(bracket == "above", r_hi, radius))
    order = np.argsort(x)
    zo = order[zoh[order]]
    for j in range(D):
        col = plt.cm.tab10(j % 10)
        if zo.size:
            ax.plot(x[zo], shown[zo, j], "-o", color=col, lw=1.0, ms=4, alpha=0.8,
                    label="survivable radius, one line per direction (zoh)" if j == 0 else None)
        for i in np.flatnonzero(~zoh):
            ax.plot(x[i] * 1.15, shown[i, j], "*", color=col, ms=9,
                    label="paper's setting (RK4, controller at every stage)" if j == 0 else None)
    for i in range(S):
        for j in range(D):
            if bracket[i, j] != "inside":
                ax.plot(x[i] * (1.15 if not zoh[i] else 1.0), shown[i, j], "v" if bracket[i, j] == "below" else "^",
                        color="k", ms=8, mfc="none")
    if limited is not None:
        lim = np.asarray(limited, dtype=float)
        med = np.array([np.sort(lim[i])[(D - 1) // 2] for i in range(S)])
        if zo.size:
            ax.plot(x[zo], med[zo], "--", color="k", lw=1.5,
                    label=f"median radius under {limit_label}" if limit_label else
                    f"median radius under |tau| <= {torque_limit:g} N m" if torque_limit else "median, limited")
    ylo, yhi = float(np.nanmin(shown)) / 2.0, float(np.nanmax(shown)) * 2.0
    if limited is not None:
        ylo, yhi = min(ylo, float(np.nanmin(lim)) / 2.0), max(yhi, float(np.nanmax(lim)) * 2.0)
    for r, name in ((r_lo, "lower"), (r_hi, "upper")):
        if ylo <= r <= yhi:
            ax.axhline(r, color="0.6", lw=0.8, ls=":", label=f"{name} end of the bracket {r:g} (triangles: outside it)")
    ax.set_xscale("log")
    ax.set_ylim(ylo, yhi)  # limits first: log-scaling an autoscaled one-value axis warns
    ax.set_yscale("log")
    ax.set_xlim(x.min() / 3, x.max() * 3)
    ax.set_xlabel("step = control period [s]")
    ax.set_ylabel("survivable radius ||(e0, de0)||")
    wrap_title(ax, f"Sampled: largest initial error that converges (max_i |e_i| <= {tol:g} rad over the last quarter "
                 f"of {horizon:g} s)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right")
    ax = axes[0, 1]
    grid = np.asarray(grid, dtype=float)
    top = horizon * 1.25
    for i in range(S):
        col = color_of(labels[i], i)
        st = np.asarray(grid_settle[i], dtype=float)
        cv = np.asarray(grid_converged[i], dtype=bool)
        rr = np.broadcast_to(grid, st.shape) * (1.0 + 0.04 * (i - (S - 1) / 2))
        ax.scatter(rr[cv], np.maximum(st[cv], _FLOOR), s=12, color=col, label=f"{labels[i]}: converged")
        if (~cv).any():
            ax.scatter(rr[~cv], np.full((~cv).sum(), top), s=14, marker="x", color=col, lw=0.8)
        med = np.sort(shown[i])[(D - 1) // 2]
        ax.axvline(med, color=col, lw=0.8, ls="--")
    ax.plot([], [], "x", color="0.3", label="did not converge (drawn above the horizon)")
    ax.plot([], [], "--", color="0.3", label="median survivable radius of the step")
    _theorem1_line(ax, bounds)
    ax.axhline(horizon, color="0.6", lw=0.6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_xlim(ax, grid)
    ax.set_ylim(_FLOOR * 0.7, max(top * 1.6, bounds.get(_THEOREM1, 0) * 1.3))
    ax.set_xlabel("||(e0, de0)|| (runs along the same directions, a grid of radii)")
    ax.set_ylabel(f"time to max_i |e_i| <= {tol:g} rad for good [s]")
    wrap_title(ax, "Sampled: settling time against the initial error, per step")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="lower right")
    return fig, axes


@journal_figure
def plot_certify_physical(labels, grid, peak, converged, torque_limit=None, radius=None, limited=None,
                          r_lo=None, r_hi=None, limit_label=None, ylabel=None):
    """Physical part. Left: peak torque max_t max_i |tau_i| against ||(e0, de0)|| per
    step (log-log; converging runs, with the median per radius), with the torque
    limit. Right (when ``radius`` and ``limited`` are given, (S, D)): the median
    survivable radius of each step without and with the torque limit.
    ``limit_label`` and ``ylabel`` rename the limit and the left y-axis (per-joint
    limits are drawn as peak / limit against 1). Returns (fig, axes)."""
    grid = np.asarray(grid, dtype=float)
    S = len(labels)
    right = radius is not None and limited is not None
    fig, axes = plt.subplots(1, 2 if right else 1, figsize=(TWO_COLUMN, 3.6), squeeze=False)
    ax = axes[0, 0]
    drew = False
    for i in range(S):
        col = color_of(labels[i], i)
        pk = np.asarray(peak[i], dtype=float)
        cv = np.asarray(converged[i], dtype=bool) & np.isfinite(pk) & (pk > 0)
        rr = np.broadcast_to(grid, pk.shape)
        if cv.any():
            drew = True
            ax.scatter(rr[cv], pk[cv], s=10, color=col, alpha=0.6)
            med = np.array([np.median(pk[:, g][cv[:, g]]) if cv[:, g].any() else np.nan for g in range(grid.size)])
            ok = np.isfinite(med)
            ax.plot(grid[ok], med[ok], "-", color=col, lw=1.4, label=f"{labels[i]} (median of converging runs)")
    if torque_limit is not None:
        ax.axhline(torque_limit, color="k", lw=1.2, ls="--",
                   label=f"torque limit {limit_label or f'{torque_limit:g} N m'}")
    ax.set_xscale("log")
    if drew or torque_limit is not None:
        ax.set_yscale("log")
    _log_xlim(ax, grid)
    ax.set_xlabel("||(e0, de0)||")
    ax.set_ylabel(ylabel or "peak torque max_t max_i |tau_i| [N m]")
    wrap_title(ax, "Physical: the torque a converging run needs (runs that do not converge are left out)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper left")
    if right:
        ax = axes[0, 1]
        rad = np.asarray(radius, dtype=float)
        lim = np.asarray(limited, dtype=float)
        D = rad.shape[1]
        xs = np.arange(S)
        for arr, off, name, col in ((rad, -0.12, "unlimited", "#0072B2"),
                                    (lim, 0.12, limit_label or f"|tau_i| <= {torque_limit:g} N m", "k")):
            med = np.array([np.sort(arr[i])[(D - 1) // 2] for i in range(S)])
            for i in range(S):
                ax.plot(np.full(D, xs[i] + off), arr[i], "o", color=col, ms=3, alpha=0.5)
            ax.plot(xs + off, med, "s", color=col, ms=8, label=f"{name} (median; dots: each direction)")
        ylo = min(float(np.nanmin(rad)), float(np.nanmin(lim))) / 2.0
        yhi = max(float(np.nanmax(rad)), float(np.nanmax(lim))) * 2.0
        for r in (r_lo, r_hi):
            if r is not None and ylo <= r <= yhi:
                ax.axhline(r, color="0.6", lw=0.8, ls=":")
        ax.set_ylim(ylo, yhi)
        ax.set_yscale("log")
        ax.set_xticks(xs)
        ax.set_xticklabels(labels, rotation=15, ha="right")
        ax.set_ylabel("survivable radius ||(e0, de0)||")
        wrap_title(ax, "Physical: survivable radius with the actuator limited")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    return fig, axes
