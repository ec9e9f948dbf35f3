"""Verdicts of a certificate: pure functions of the per-run arrays.

Error measure: the max over joints (reducer "max") of |e_i| and of |z1_i|."""

from __future__ import annotations

import math

import numpy as np

from .settings import STATUS_NAMES, SURFACES

#: the joint reducer of the settling tests (metrics.reduce_joints)
REDUCER = "max"
#: the bound the closed-loop verdicts test (the paper's Section 4 claim, T ~ 21 s)
CLOSED_LOOP_BOUND = "paper's T = T_bar+T_sigma claim"
#: which bound each surface's reduced dynamics is claimed to respect
SURFACE_BOUND = {"ftnsm": "Theorem 1 (15)", "huang_jia": "Remark 2 T_a", "ni": "Remark 2 T_b derived"}


def initial_magnitude(e0, de0):
    """2-norm of the stacked (e0 [rad], de0 [rad/s]) per run."""
    return np.sqrt((e0 ** 2).sum(axis=1) + (de0 ** 2).sum(axis=1))


def _spearman(x, y):
    """Spearman rank correlation (ties get average ranks); nan if undefined."""
    if x.size < 3:
        return float("nan")

    def ranks(v):
        order = np.argsort(v, kind="mergesort")
        r = np.empty(v.size)
        r[order] = np.arange(v.size, dtype=float)
        # average the ranks of ties
        vs = v[order]
        i = 0
        while i < v.size:
            j = i
            while j + 1 < v.size and vs[j + 1] == vs[i]:
                j += 1
            if j > i:
                r[order[i:j + 1]] = 0.5 * (i + j)
            i = j + 1
        return r

    rx, ry = ranks(x), ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def _decade_table(mag, times, low, high):
    """Per decade of ``mag``: runs, fraction settled, median and max settling time."""
    rows = []
    for d in range(int(math.floor(math.log10(low))), int(math.ceil(math.log10(high * math.sqrt(2.0) ** 2)))):
        m = (mag >= 10.0 ** d) & (mag < 10.0 ** (d + 1))
        if not m.any():
            continue
        t = times[m]
        fin = np.isfinite(t)
        rows.append({"decade": d, "runs": int(m.sum()), "settled": float(fin.mean()),
                     "median": float(np.median(t[fin])) if fin.any() else math.inf,
                     "max": float(t[fin].max()) if fin.any() else math.inf})
    return rows


#: growth of the largest settling time between the two largest decades that counts as still growing
GROWTH_LIMIT = 1.15
#: a deciding value within this fraction of its threshold makes a verdict borderline (as in reproduce)
BORDERLINE = 0.10


def _verdict(mag, times, horizon, bound_value, bound_name, low, high):
    """A plain-language verdict on 'settling time independent of the initial state',
    computed from (magnitude, settling time) pairs; inf = did not settle.

    Fixed-time stability allows the settling time to grow with the initial error
    as long as it stays below one bound: the test is (1) every run settles,
    (2) no settled run exceeds the claimed bound, (3) the largest settling time
    has stopped growing over the top decades of initial error (saturation:
    max of the largest decade / max of the one below < 1.15, over decades that
    hold at least 5% of the runs).

    As the reproduction's claims do, the verdict reports the margin of its deciding
    values, (value - threshold) / threshold, for the growth ratio against 1.15 and the
    largest settling time against the bound; within 10 % of a threshold it is
    borderline: ``borderline`` is True, ``code`` stays the rule's answer and the text
    starts with BORDERLINE and says what the rule alone would say."""
    fin = np.isfinite(times)
    n = times.size
    if n == 0:
        return {"code": "no-data", "text": "no runs"}
    frac = float(fin.mean())
    rho = _spearman(np.log10(mag[fin]), times[fin]) if fin.sum() > 2 else float("nan")
    dec = _decade_table(mag, times, low, high)
    tmax = float(times[fin].max()) if fin.any() else math.inf
    full = [r for r in dec if r["runs"] >= max(5, 0.05 * n) and math.isfinite(r["max"])]
    top = (full[-1]["max"] / full[-2]["max"]) if len(full) >= 2 and full[-2]["max"] > 0 else math.nan
    exceed = int((times[fin] > bound_value).sum()) if bound_value is not None else 0
    info = {"settled_fraction": frac, "spearman_log_mag": rho, "max_time": tmax, "top_decade_ratio": top,
            "decades": dec, "exceed": exceed, "bound": bound_value, "bound_name": bound_name}
    hz = f"the {horizon:g} s horizon" if math.isfinite(horizon) else "the integration limit"
    if not fin.any():
        info.update(code="never", text=f"NO: none of the {n} runs settled within {hz}.")
        return info
    if frac < 0.99:
        bad = mag[~fin]
        info.update(code="fails",
                    text=(f"NO: {100 * (1 - frac):.1f}% of the {n} runs did not settle within {hz} (the smallest "
                          f"initial error among them is {bad.min():.3g}; {100 * (~fin[mag >= 10]).mean():.0f}% of "
                          f"the runs with initial error >= 10 did not settle)." if (mag >= 10).any() else
                          f"NO: {100 * (1 - frac):.1f}% of the {n} runs did not settle within {hz}."))
        return info
    part = f" ({frac * 100:.2f}% settled)" if frac < 1 else ""
    if exceed:
        info.update(code="exceeds",
                    text=(f"NO: {exceed} settled runs take longer than {bound_name} = {bound_value:.3g} s "
                          f"(max {tmax:.3g} s){part}."))
        return info
    within = f", within {bound_name} = {bound_value:.3g} s" if bound_value is not None else ""
    margins = {}
    if not math.isnan(top):
        margins["growth"] = (top - GROWTH_LIMIT) / GROWTH_LIMIT
    if bound_value:
        margins["bound"] = (tmax - bound_value) / bound_value
    info["margins"] = margins
    near = [k for k, m in margins.items() if abs(m) <= BORDERLINE]
    info["borderline"] = bool(near)
    if not math.isnan(top) and top >= GROWTH_LIMIT:
        info.update(code="grows",
                    text=(f"NOT SHOWN: every run settled{within} (max {tmax:.3g} s), but the largest settling time "
                          f"still grows {top:.2f}x from the second-largest to the largest decade of initial error "
                          f"(Spearman rho = {rho:.2f}){part}: no saturation is visible in the sampled range."))
    else:
        info.update(code="bounded",
                    text=(f"YES within the sample: every run settled{within}; the largest settling time is "
                          f"{tmax:.3g} s and it has saturated (largest decade / the one below = {top:.2f}; "
                          f"Spearman rho over all runs = {rho:.2f}){part}."))
    if near:
        what = {"growth": f"growth {top:.3g}x vs {GROWTH_LIMIT:g}x ({100 * margins['growth']:+.1f} %)",
                "bound": f"largest time {tmax:.3g} s vs {bound_name} = {bound_value:.3g} s "
                         f"({100 * margins.get('bound', 0.0):+.1f} %)"}
        info["text"] = (f"BORDERLINE ({', '.join(what[k] for k in near)}: within {BORDERLINE:.0%} of the threshold; "
                        f"the rule alone says: {info['text']})")
    return info


#: a closed-loop run that "settles" later than this fraction of the horizon is not
#: counted as settled in the verdicts: the horizon left is too short to tell it
#: from a periodic steady error that crosses the tolerance now and then
LATE_FRACTION = 0.75


def _confirmed(t, horizon):
    return np.where(t > LATE_FRACTION * horizon, np.inf, t)


def summarize(data, s, bl, bands, extremes):
    """Numbers for CERTIFICATE.md, computed from the per-run data."""
    e0, de0 = data["e0"], data["de0"]
    B = int(data["closed_loop_samples"])
    mag = initial_magnitude(e0[:B], de0[:B])
    mag_r = np.linalg.norm(e0, axis=1)
    T_rec = bl.get(CLOSED_LOOP_BOUND)
    out = {"closed": {}, "reduced": {}, "extremes": extremes, "bands": bands}
    for c in s.configs:
        st = data[f"{c}/status"]
        conv = data[f"{c}/conv"]
        row = {"runs": int(st.size)}
        for code, name in enumerate(STATUS_NAMES):
            row[name] = float((st == code).mean()) if st.size else math.nan
        row["peak_tau_median"] = float(np.median(data[f"{c}/peak_tau"][st == 0])) if (st == 0).any() else math.nan
        tols = []
        for k, tol in enumerate(s.tolerances):
            t = conv[:, k] if conv.size else np.zeros(0)
            fin = np.isfinite(t)
            never = int(((st == 0) & ~fin).sum())
            r = {"tol": tol, "settled": int(fin.sum()), "never": never, "failed": int((st != 0).sum())}
            if fin.any():
                i = int(np.argmax(np.where(fin, t, -1.0)))
                r.update(max=float(t[i]), argmax=i, q50=float(np.median(t[fin])),
                         q99=float(np.quantile(t[fin], 0.99)),
                         late=int((t[fin] > LATE_FRACTION * s.t_final).sum()))
            else:
                r.update(max=math.inf, argmax=-1, q50=math.inf, q99=math.inf, late=0)
            # runs settling after LATE_FRACTION x horizon are reported in "late", not as bound violations
            tc = _confirmed(t, s.t_final)
            finc = np.isfinite(tc)
            r["exceed"] = {name: int((tc[finc] > v).sum()) for name, v in bl.items()}
            worst = {}
            for name, v in bl.items():
                over = np.nonzero(finc & (tc > v))[0]
                if over.size:
                    j = int(over[np.argmax(t[over])])
                    worst[name] = j
            r["worst_over"] = worst
            r["verdict"] = _verdict(mag, _confirmed(t, s.t_final), s.t_final, T_rec, CLOSED_LOOP_BOUND, s.low,
                                    s.high)
            tols.append(r)
        row["tolerances"] = tols
        sg = data[f"{c}/sigma_time"]
        if np.isnan(sg).all():
            row["sigma"] = None
        else:
            fin = np.isfinite(sg)
            row["sigma"] = {"band": bands[c], "settled": int(fin.sum()),
                            "max": float(sg[fin].max()) if fin.any() else math.inf,
                            "argmax": int(np.argmax(np.where(fin, sg, -1.0))) if fin.any() else -1,
                            "q50": float(np.median(sg[fin])) if fin.any() else math.inf,
                            "verdict": _verdict(mag, _confirmed(sg, s.t_final), s.t_final, T_rec,
                                                CLOSED_LOOP_BOUND, s.low, s.high)}
        if f"{c}/peak_tau_joint" in data and s.torque_limit is not None:
            row["limit"] = _closed_limit(data[f"{c}/peak_tau_joint"], st, mag, s.torque_limit)
        if f"{c}/dtcheck_status" in data:
            ds = data[f"{c}/dtcheck_status"]
            row["dtcheck"] = {"runs": int(ds.size), "still_failed": int((ds != 0).sum())}
        out["closed"][c] = row
    for surf in SURFACES:
        T = data[f"reduced_{surf}/time"]
        T0 = data[f"reduced_{surf}/time_zero"]
        bname = SURFACE_BOUND[surf]
        bval = bl[bname]
        i0 = int(np.argmax(T0))
        r = {"runs": int(T0.size), "max_zero": float(T0.max()), "argmax_zero": i0, "bound_name": bname,
             "bound": bval, "exceed_zero": int((T0 > bval).sum()),
             "exceed": {name: int((T0 > v).sum()) for name, v in bl.items()},
             "max_tol": [float(T[:, k].max()) for k in range(T.shape[1])],
             "verdict": _verdict(mag_r, T0, math.inf, bval, bname, s.low, s.high)}
        out["reduced"][surf] = r
    # Remark 2: which surface converges fastest, run by run (paired on the same starts)
    T0s = np.stack([data[f"reduced_{x}/time_zero"] for x in SURFACES])
    fastest = np.argmin(T0s, axis=0)
    tie = (T0s == T0s.min(axis=0)).sum(axis=0) > 1
    out["remark2_reduced"] = {x: float(((fastest == i) & ~tie).mean()) for i, x in enumerate(SURFACES)}
    out["remark2_reduced"]["tie"] = float(tie.mean())
    out["remark2_reduced_max"] = {x: float(T0s[i].max()) for i, x in enumerate(SURFACES)}
    surf_cl = [x for x in SURFACES if x in s.configs]
    if surf_cl and B:
        cmp = {}
        levels = [(f"max|e_i| <= {tol:g}", [_confirmed(data[f"{x}/conv"][:, k], s.t_final) for x in surf_cl])
                  for k, tol in enumerate(s.tolerances)]
        levels.append(("||sigma|| band", [_confirmed(data[f"{x}/sigma_time"], s.t_final) for x in surf_cl]))
        for label, arrs in levels:
            Ts = np.stack(arrs)
            some = np.isfinite(Ts).any(axis=0)
            row = {"starts": int(some.sum()),
                   "settled": {x: float(np.isfinite(Ts[i]).mean()) for i, x in enumerate(surf_cl)}}
            if some.any():
                sub = Ts[:, some]                      # inf (not settled) loses against any finite time
                best = sub.min(axis=0)
                winners = sub == best
                tie = winners.sum(axis=0) > 1
                f = np.argmin(sub, axis=0)
                row["fastest"] = {x: float(((f == i) & ~tie).mean()) for i, x in enumerate(surf_cl)}
                row["fastest"]["tie"] = float(tie.mean())
                both = np.isfinite(Ts).all(axis=0)
                row["paired"] = int(both.sum())
                if both.any():
                    row["median"] = {x: float(np.median(Ts[i, both])) for i, x in enumerate(surf_cl)}
            cmp[label] = row
        out["remark2_closed"] = cmp
    out.update(summarize_parts(data, s, bl))
    return out




def _closed_limit(peak_joint, status, mag, limit):
    """The closed-loop runs against a per-joint torque limit: how many ok runs break it
    (any joint above its own limit), the smallest ||(e0, de0)|| of one that does, the
    largest of one that does not, and each joint's largest peak over the ok runs."""
    L = np.broadcast_to(np.asarray(limit, dtype=float), (peak_joint.shape[1],))
    ok = status == 0
    over = ok & (peak_joint > L).any(axis=1)
    within = ok & ~over
    return {"ok": int(ok.sum()), "over": int(over.sum()),
            "smallest_over": float(mag[over].min()) if over.any() else math.inf,
            "largest_within": float(mag[within].max()) if within.any() else math.nan,
            "joint_peak": [float(x) for x in (peak_joint[ok].max(axis=0) if ok.any()
                                              else np.full(L.size, np.nan))],
            "limits": [float(x) for x in L]}


# ---- the three-part verdict: continuous time, sampled, physical ----------------------------------

def _order_value(radius, bracket, r_hi):
    """Radii as numbers that sort: "below" -> 0, "above" -> inf."""
    return np.where(bracket == "below", 0.0, np.where(bracket == "above", math.inf, radius))


def lower_median(v):
    """The lower median (always one of the values, so it keeps "below" / "above" meaning)."""
    return float(np.sort(v)[(v.size - 1) // 2]) if v.size else math.nan


def median_radius(v):
    """The usual median of radii in :func:`_order_value` form (the mean of the two middle
    values for an even count); where a middle value is only a bracket ("below" = 0,
    "above" = inf) the lower median, which keeps that meaning."""
    if not v.size:
        return math.nan
    s = np.sort(v)
    a, b = s[(v.size - 1) // 2], s[v.size // 2]
    if a == b or not (0 < a < math.inf and 0 < b < math.inf):
        return float(a)
    return float(0.5 * (a + b))


def _radius_row(data, prefix, r_hi):
    rad, br = data[f"{prefix}/radius"], data[f"{prefix}/bracket"]
    v = _order_value(rad, br, r_hi)
    return {"min": float(v.min()), "median": median_radius(v), "lower_median": lower_median(v), "max": float(v.max()),
            "below": int((br == "below").sum()), "above": int((br == "above").sum()),
            "inside": int((br == "inside").sum()), "directions": int(br.size),
            "argmin": int(np.argmin(v)),
            "peak_torque_max": float(np.nanmax(data[f"{prefix}/peak_torque"]))
            if np.isfinite(data[f"{prefix}/peak_torque"]).any() else math.nan}


def summarize_parts(data, s, bl):
    """The numbers of the three verdicts (continuous time, sampled, physical)."""
    from .sampled import PAPER, ladder_label

    out = {}
    if "continuous/verdict" in data:
        from .continuous import aggregate

        v = data["continuous/verdict"]
        verdict, counts = aggregate(v)
        st = data["continuous/settle_time"]
        fin = np.isfinite(st)
        B = v.size
        mag = initial_magnitude(data["e0"][:B], data["de0"][:B])
        statuses = {str(k): int((data["continuous/status"] == k).sum()) for k in np.unique(data["continuous/status"])}
        out["continuous"] = {
            "verdict": str(verdict), "counts": {str(k): int(c) for k, c in dict(counts).items()}, "starts": int(B),
            "bound_time": float(data["continuous/bound_time"][0]) if B else math.nan,
            "settle_max": float(st[fin].max()) if fin.any() else math.inf,
            "settle_argmax": int(np.argmax(np.where(fin, st, -1.0))) if fin.any() else -1,
            "settle_median": float(np.median(st[fin])) if fin.any() else math.inf,
            "min_step": float(np.min(data["continuous/min_step"])) if B else math.nan,
            "peak_torque_max": float(np.max(data["continuous/peak_torque"][fin])) if fin.any() else math.nan,
            "magnitude": (float(mag.min()), float(mag.max())) if B else (math.nan, math.nan),
            "statuses": statuses, "tol": s.converge_tol, "horizon": s.continuous_t_final,
            "magnitudes": {k: sorted(float(x) for x in mag[v == k]) for k in ("holds", "fails", "inconclusive")},
            "largest_holds": float(mag[v == "holds"].max()) if (v == "holds").any() else None}
    if "radius/steps" not in data:
        return out
    r_hi = s.radius_high
    rows, phys = [], []
    grid = data["radius/grid"]
    for i, step in enumerate(s.radius_steps):
        label = ladder_label(step, s.dt)
        row = {"step": step, "label": label, **_radius_row(data, f"sampled_{i}", r_hi)}
        rows.append(row)
        conv = data[f"grid_{i}/converged"]
        pk = data[f"grid_{i}/peak_torque"]
        pr = {"step": step, "label": label, "runs": int(conv.size), "converged": int(conv.sum())}
        if conv.any():
            j = np.unravel_index(int(np.argmax(np.where(conv, pk, -1.0))), pk.shape)
            pr.update(peak_max=float(pk[j]), peak_max_radius=float(grid[j[1]]),
                      peak_small=float(np.median(pk[:, 0][conv[:, 0]])) if conv[:, 0].any() else math.nan)
            # smallest grid radius where a converging run needs more than the torque limit
            # (per-joint limits: any joint above its own, from max_t max_i |tau_i| / L_i)
            if s.torque_limit is not None:
                usage = data.get(f"grid_{i}/limit_usage")
                broke = usage > 1.0 if usage is not None else pk > s.torque_limit
                over = np.nonzero((conv & broke).any(axis=0))[0]
                pr["over_limit_radius"] = float(grid[over[0]]) if over.size else math.inf
        else:
            pr.update(peak_max=math.nan, peak_max_radius=math.nan, peak_small=math.nan)
        if s.torque_limit is not None:
            pr["limited"] = _radius_row(data, f"limited_{i}", r_hi)
        phys.append(pr)
    sampled_steps = [r for r in rows if r["step"] != PAPER]
    finite = [r for r in rows if r["above"] < r["directions"]]
    out["sampled"] = {"rows": rows, "r_lo": s.radius_low, "r_hi": r_hi, "tol": s.converge_tol,
                      "horizon": s.radius_t_final, "finite_steps": len(finite), "steps": len(rows),
                      "verdict": "fails" if finite else "not refuted",
                      "smallest_step_row": (min(sampled_steps, key=lambda r: r["step"]) if sampled_steps else None)}
    out["physical"] = {"rows": phys, "torque_limit": s.torque_limit, "grid": grid.tolist()}
    return out
