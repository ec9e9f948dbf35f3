"""Verdicts of the robustness study: pure functions of the rows."""

from __future__ import annotations

import math

import numpy as np

from .study import DEGRADE_FACTOR, FACTORS, RMS_FAIL, VARIANTS

def aggregate(rows, factor, series, variant):
    """(values, rms, peak, tv, hf, n_failed_status) for one curve: the median
    over seeds of each metric (rms = inf if any seed failed)."""
    sel = [r for r in rows if r["factor"] == factor and r["series"] == series and r["variant"] == variant]
    vals = sorted({r["value"] for r in sel})
    out = {k: [] for k in ("rms", "peak", "tv", "hf", "bad")}
    for v in vals:
        rs = [r for r in sel if r["value"] == v]
        bad = sum(r["status"] != "ok" for r in rs)
        out["bad"].append(bad)
        out["rms"].append(math.inf if bad else float(np.median([r["rms"] for r in rs])))
        for k in ("peak", "tv", "hf"):
            xs = [r[k] for r in rs if np.isfinite(r[k])]
            out[k].append(float(np.median(xs)) if xs else math.nan)
    return np.array(vals), {k: np.array(v, dtype=float) for k, v in out.items()}


def baseline(rows, variant):
    for r in rows:
        if r["factor"] == "baseline" and r["variant"] == variant:
            return r
    raise ValueError(f"no baseline row for {variant!r}")


def _ordered(vals, harder):
    """Indices of ``vals`` from mildest to harshest."""
    idx = list(range(len(vals)))
    return idx[::-1] if harder == "down" else idx


def thresholds(rows, factor, series, variant):
    """(first degraded value, first failed value, reason) walking from the
    mildest to the harshest level; None where it never happens."""
    fac = FACTORS[factor]
    vals, m = aggregate(rows, factor, series, variant)
    base = baseline(rows, variant)["rms"]
    deg = fail = None
    why = ""
    for i in _ordered(vals, fac.harder):
        r = m["rms"][i]
        if deg is None and (m["bad"][i] or r > DEGRADE_FACTOR * base):
            deg = vals[i]
        if fail is None and (m["bad"][i] or r > RMS_FAIL):
            fail = vals[i]
            why = "status " + _bad_status(rows, factor, series, variant, vals[i]) if m["bad"][i] \
                else f"RMS {r:.3g} rad"
    return deg, fail, why


def _bad_status(rows, factor, series, variant, value):
    sts = sorted({r["status"] for r in rows if r["factor"] == factor and r["series"] == series
                  and r["variant"] == variant and r["value"] == value and r["status"] != "ok"})
    return "/".join(sts)


def tolerated_range(rows, factor, series, variant, limit):
    """For a two-sided factor: the (lowest, highest) value of the contiguous
    stretch around 1 where rms <= limit(variant baseline) and the run is ok."""
    vals, m = aggregate(rows, factor, series, variant)
    base = baseline(rows, variant)["rms"]
    good = [(not m["bad"][i]) and m["rms"][i] <= limit(base) for i in range(len(vals))]
    if 1.0 not in list(vals):
        return None
    c = list(vals).index(1.0)
    if not good[c]:
        return None
    lo = hi = c
    while lo > 0 and good[lo - 1]:
        lo -= 1
    while hi < len(vals) - 1 and good[hi + 1]:
        hi += 1
    return vals[lo], vals[hi]


def _range(r):
    return "none of the levels" if r is None else f"[{r[0]:g}, {r[1]:g}]"


def _first(res, harder):
    """The variant whose degradation starts at the mildest level (ties: all named)."""
    key = (lambda v: -v) if harder == "down" else (lambda v: v)
    scored = [(key(d), v) for v, (d, f, w) in res.items() if d is not None]
    if not scored:
        return ""
    best = min(s for s, _ in scored)
    return ", ".join(v for s, v in scored if s == best)


def curves(rows, key):
    """{series: {variant: (values, aggregate)}} of one factor, for its figure."""
    fac = FACTORS[key]
    out = {}
    for s in fac.series:
        if not any(r["factor"] == key and r["series"] == s for r in rows):
            continue
        out[s] = {label: aggregate(rows, key, s, label) for label, *_ in VARIANTS}
    return out
