"""The claims of the paper and the rules that grade them (reproduce study).

Verdicts are pure functions of the analysis data (``metrics.json``): each claim
has a rule written next to it (``CLAIM_RULES``), never a typed-in verdict.
Joint reducer: every comparison is made **per joint** (``reduce="joint"``) and
the rule counts the joints on which it holds.
"""

from __future__ import annotations

import math

import numpy as np

from ... import metrics as M
from ..._report import fmt, from_json_number, vec

#: The runs each reading uses for the claims: Section 4.1 trio and the three Table 1 cases.
READINGS = {
    "default": {"ctc": "ctc", "anftsmc": "anftsmc", "ftnsm": "ftnsm",
                "cases": ("ftnsm_case1", "ftnsm_case2", "ftnsm_case3")},
    "printed": {"ctc": "ctc", "anftsmc": "anftsmc", "ftnsm": "ftnsm_printed",
                "cases": ("ftnsm_printed", "ftnsm_printed_case2", "ftnsm_printed_case3")},
}
PRINTED_READING = "FTNSM with j_coeff=printed and uv=printed (the literal (13) and (23))"

CONV_TOL = 0.01       # rad, tolerance of claim 3 and 4
PAPER_CONV = 2.3      # s, Section 4.2
PAPER_T = 21.0        # s, Section 4
SIMILAR_RATIO = 1.5   # claim 3: slowest case / fastest case
STEP_RATIO = 0.75     # claim 2: max |d tau| per step at dt/2 over that at dt (continuous: 0.5, a jump: ~1)
HF_RATIO = 2.0        # claim 2: HF RMS (98-102 Hz kept) over that of the CTC baseline
TIMING_REPEATS = 9
TIE_MARGIN = 0.10     # claim 6: a run is "slower" only if it takes > 10 % longer
BORDERLINE = 0.10     # a verdict whose deciding value is within 10 % of its threshold is borderline
RECON_TOL = 0.10      # claim 4 (c): the reconstruction must pin T within 10 % of 21 s

CLAIM_RULES = {
    1: "holds if RMS(FTNSM) < RMS(ANFTSMC) and RMS(ANFTSMC) < RMS(CTC) on both joints (4 comparisons, "
       "each a ratio against 1); fails if none of the 4 holds; partly otherwise. The paper prints no "
       "tracking-error numbers: the order tested is the one read from its Figs. 4-5.",
    2: "per joint, the FTNSM torque over the whole run (transient included) must pass two tests: (i) "
       "continuity: the largest one-step change |tau[k] - tau[k-1]| of a run at dt/2 divided by that of the "
       f"run at dt is below {STEP_RATIO:g} (a continuous law's step change halves with the step, ratio ~0.5; "
       "a jump keeps its size, ratio ~1); (ii) high frequency: the RMS of tau above "
       f"{M.DEFAULT_CUTOFF:g} Hz, the 98-102 Hz band kept, is below {HF_RATIO:g} x that of the CTC baseline "
       "(a smooth law that only reproduces the 100 Hz disturbance), taken as the larger of the transient "
       "window and the report window. Holds if both joints pass, fails if neither, partly otherwise. "
       "ANFTSMC's numbers are reported, not graded.",
    3: f"holds if every joint of every case stays within {CONV_TOL:g} rad after <= {PAPER_CONV:g} s and the "
       f"slowest case takes <= {SIMILAR_RATIO:g} x the fastest; partly if only one of the two; fails otherwise.",
    4: "holds if (a) the reduced dynamics reach 1e-6 rad (2-norm) before (15) from every start, (b) every "
       f"Table 1 case settles (tol {CONV_TOL:g} rad) before {PAPER_T:g} s and (c) the reconstruction "
       f"determines T within {RECON_TOL:.0%} of {PAPER_T:g} s (both ends of its range); fails if (a) fails; "
       "partly otherwise.",
    5: "holds if T_sigma (15) < T_a and T_sigma < T_b (derived T_b under the default reading, printed T_b "
       "under the printed reading), each a ratio against 1; fails if neither; partly if one.",
    6: f"from the medians of repeated interleaved runs (CTC, ANFTSMC, FTNSM, FTNSM printed, in turn): "
       f"holds if ANFTSMC/CTC and FTNSM/ANFTSMC both exceed {1 + TIE_MARGIN:g} (the paper's order CTC < "
       f"ANFTSMC < FTNSM, smaller gaps are timing noise); partly if FTNSM/CTC exceeds {1 + TIE_MARGIN:g} and "
       "the holds condition fails; fails otherwise. A ratio whose min-max over the repeats crosses the threshold is borderline. "
       "Absolute times are not comparable (compiled code here, MATLAB/Simulink there).",
}
COMMON_RULE = (f"Every rule reports its margin, (value - threshold) / threshold, for each value that decides "
               f"it; if one of them is within {BORDERLINE:.0%} of its threshold the verdict is **borderline** "
               "(the measured text gives both numbers and the verdict the rule would give).")

CLAIM_TEXT = {
    1: "Tracking: the adaptive FTNSM beats ANFTSMC, which beats CTC (Figs. 4-5).",
    2: "The FTNSM control input is chattering-free (Fig. 8); ANFTSMC's is smoothed by tanh.",
    3: "All three Table 1 cases converge within 2.3 s, with similar convergence times (Figs. 9-10).",
    4: "Settling-time estimate T = T_bar + T_sigma ~ 21 s; Theorem 1 bound (15).",
    5: "Remark 2: T_sigma < T_a and T_sigma < T_b.",
    6: "Computation: MATLAB took 1.50 s (CTC), 2.80 s (ANFTSMC), 3.51 s (FTNSM) for 30 s.",
}


def _m(data, rid, key):
    return [from_json_number(x) for x in data["runs"][rid]["metrics"][key]]


def _conv(data, rid, tol=CONV_TOL):
    return [from_json_number(x) for x in data["runs"][rid]["metrics"]["convergence_time"][repr(float(tol))]]


def _grade(n_ok, n_all):
    return "holds" if n_ok == n_all else ("fails" if n_ok == 0 else "partly")


def margin(name, value, threshold, spread=None):
    """One deciding quantity: {name, value, threshold, margin, borderline}. ``margin`` is
    (value - threshold) / threshold; borderline if |margin| <= BORDERLINE, if the value is
    not finite-comparable (NaN), or if ``spread`` = (lo, hi) crosses the threshold."""
    value, threshold = float(value), float(threshold)
    if threshold == 0 or not math.isfinite(threshold):
        raise ValueError(f"threshold must be finite and non-zero, got {threshold!r}")
    if math.isnan(value):
        rel, border = float("nan"), True
    elif math.isinf(value):
        rel, border = math.copysign(math.inf, value) * math.copysign(1.0, threshold), False
    else:
        rel = (value - threshold) / abs(threshold)
        border = abs(rel) <= BORDERLINE
    row = {"name": name, "value": value, "threshold": threshold, "margin": rel, "borderline": border}
    if spread is not None:
        lo, hi = float(spread[0]), float(spread[1])
        row["spread"] = [lo, hi]
        if lo <= threshold <= hi:
            row["borderline"] = True
    return row


def decide(rule_verdict, margins):
    """(verdict, rule_verdict): "borderline" if any deciding margin is borderline."""
    return ("borderline" if any(m["borderline"] for m in margins) else rule_verdict), rule_verdict


def margin_text(margins):
    """"; margins: name value vs threshold (+x %), ..." with the borderline ones marked."""
    parts = []
    for m in margins:
        pct = "n/a" if math.isnan(m["margin"]) else ("inf" if math.isinf(m["margin"]) else f"{100 * m['margin']:+.1f} %")
        sp = f" (min-max {fmt(m['spread'][0], 3)}-{fmt(m['spread'][1], 3)})" if "spread" in m else ""
        parts.append(f"{m['name']} {fmt(m['value'], 4)}{sp} vs {fmt(m['threshold'], 4)} ({pct}"
                     + (", BORDERLINE" if m["borderline"] else "") + ")")
    return "; margins: " + ", ".join(parts)


def _ratio(a, b):
    return a / b if b > 0 else (math.inf if a > 0 else float("nan"))


def _claim1(data, rd):
    r = READINGS[rd]
    rc, ra, rf = (_m(data, r[k], "rms_error") for k in ("ctc", "anftsmc", "ftnsm"))
    mg = ([margin(f"RMS FTNSM/ANFTSMC j{i + 1}", _ratio(rf[i], ra[i]), 1.0) for i in range(2)]
          + [margin(f"RMS ANFTSMC/CTC j{i + 1}", _ratio(ra[i], rc[i]), 1.0) for i in range(2)])
    oks = [m["value"] < 1.0 for m in mg]
    txt = (f"RMS e over {fmt(data['window'][0])}-{fmt(data['window'][1])} s [rad]: CTC {vec(rc)}, "
           f"ANFTSMC {vec(ra)}, FTNSM {vec(rf)}; FTNSM < ANFTSMC on {sum(oks[:2])}/2 joints, "
           f"ANFTSMC < CTC on {sum(oks[2:])}/2")
    if rd == "printed":
        st = data["runs"]["anftsmc_printed"]["metrics"]
        txt += (f" (ANFTSMC is kept in its standard form: with sign_convention=printed it ends "
                f"'{st['status']}' at t = {fmt(from_json_number(st['t_stop']))} s)")
    return _grade(sum(oks), 4), txt, mg


def chatter_numbers(res, res_half, baseline, transient_end, window):
    """The inputs of claim 2's rule from three runs (anything with ``t`` and ``tau``):
    ``res`` at dt, ``res_half`` the same run at dt/2, ``baseline`` the smooth CTC run at dt.
    Returns {step, step_half, step_ratio, hf, hf_base, hf_ratio} (lists per joint): the
    largest one-step |d tau| over the whole run, and the HF RMS (band kept) over the
    transient [t0, transient_end] and ``window``, the larger ratio to the baseline."""
    def step(r):
        tau = np.asarray(r.tau, dtype=float)
        return np.max(np.abs(np.diff(tau, axis=0)), axis=0) if tau.shape[0] > 1 else np.zeros(tau.shape[1])

    def hf(r, w):
        w = M.clip_window(r, w)
        return None if w is None else M.high_frequency_rms(r, window=w)

    s, sh = step(res), step(res_half)
    wins = [(float(res.t[0]), float(transient_end)), tuple(window)]
    ratios, hfs, hbs = [], [], []
    for w in wins:
        a, b = hf(res, w), hf(baseline, w)
        if a is None or b is None:
            continue
        hfs.append(a)
        hbs.append(b)
        ratios.append(np.where(b > 0, a / np.where(b > 0, b, 1.0), np.inf))
    k = np.argmax(np.vstack(ratios), axis=0)
    pick = lambda arrs: [float(np.vstack(arrs)[k[i], i]) for i in range(len(k))]  # noqa: E731
    return {"step": s.tolist(), "step_half": sh.tolist(),
            "step_ratio": [float(_ratio(a, b)) for a, b in zip(sh, s)],
            "hf": pick(hfs), "hf_base": pick(hbs), "hf_ratio": pick(ratios)}


def chatter_verdict(ch, label="FTNSM"):
    """Claim 2's rule on :func:`chatter_numbers` output: (rule verdict, margins)."""
    n = len(ch["step_ratio"])
    mg, oks = [], []
    for i in range(n):
        a = margin(f"{label} step ratio j{i + 1}", ch["step_ratio"][i], STEP_RATIO)
        b = margin(f"{label} HF/CTC j{i + 1}", ch["hf_ratio"][i], HF_RATIO)
        mg += [a, b]
        oks.append(a["value"] < STEP_RATIO and b["value"] < HF_RATIO)
    return _grade(sum(oks), n), mg


def _claim2(data, rd):
    ch = data["chattering"][rd]
    chf, cha = ch["ftnsm"], ch["anftsmc"]
    v, mg = chatter_verdict(chf)
    _, mga = chatter_verdict(cha, "ANFTSMC")
    txt = (f"whole run, transient included: largest one-step |d tau| [N m] at dt / dt/2: FTNSM {vec(chf['step'])} / "
           f"{vec(chf['step_half'])} (ratio {vec(chf['step_ratio'])}), ANFTSMC {vec(cha['step'])} / "
           f"{vec(cha['step_half'])} (ratio {vec(cha['step_ratio'])}); RMS of tau above {fmt(data['cutoff'])} Hz "
           f"with the 98-102 Hz band [N m]: FTNSM {vec(chf['hf'])}, ANFTSMC {vec(cha['hf'])}, CTC baseline "
           f"{vec(chf['hf_base'])}, i.e. FTNSM {vec(chf['hf_ratio'])} x and ANFTSMC {vec(cha['hf_ratio'])} x CTC "
           f"(ANFTSMC {'would pass' if chatter_verdict(cha)[0] == 'holds' else 'would not pass'}: "
           + ", ".join(f"{m['name']} {fmt(m['value'], 3)}" for m in mga) + ")")
    return v, txt, mg


def _claim3(data, rd):
    cases = READINGS[rd]["cases"]
    per_case = [max(_conv(data, c)) for c in cases]
    slowest = max(per_case)
    finite = [x for x in per_case if math.isfinite(x)]
    ratio = (max(finite) / min(finite) if len(finite) == len(per_case) and min(finite) > 0
             else (math.inf if len(finite) < len(per_case) else float("nan")))
    mg = [margin("slowest case [s]", slowest, PAPER_CONV), margin("slowest/fastest", ratio, SIMILAR_RATIO)]
    within = slowest <= PAPER_CONV
    similar = ratio <= SIMILAR_RATIO
    txt = (f"time after which |e_i| <= {fmt(CONV_TOL)} rad (slowest joint), cases 1-3: "
           + ", ".join(f"{fmt(x)} s" for x in per_case)
           + f" (slowest/fastest {fmt(ratio, 4)})"
           + "; at 0.1 rad: " + ", ".join(f"{fmt(max(_conv(data, c, 0.1)))} s" for c in cases))
    return _grade(int(within) + int(similar), 2), txt, mg


def _claim4(data, rd):
    bn = data["bounds"]
    rows = [r for r in bn["theorem1_check"] if r["surface"] == "ftnsm"]
    worst = max(rows, key=lambda r: r["time"])
    bound = bn["theorem1"]["overall"]
    cases = READINGS[rd]["cases"]
    settle = [max(_conv(data, c)) for c in cases]
    est = bn["settling_estimate"]
    dev = max(abs(est["T_max"] - PAPER_T), abs(est["T_min"] - PAPER_T)) / PAPER_T
    mg = [margin("reduced-dynamics time / (15)", worst["time"] / bound, 1.0),
          margin("slowest case settling [s]", max(settle), PAPER_T),
          margin("reconstruction |T - 21 s| / 21 s", dev, RECON_TOL)]
    a = all(r["within"] for r in rows)
    b = max(settle) <= PAPER_T
    c = dev <= RECON_TOL
    norm = bn.get("theorem1_check_norm", "2")
    fast = min(rows, key=lambda r: r["time"])
    lp = est.get("l_for_paper_T")
    txt = (f"(a) bound (15) = {fmt(bound)} s; reduced dynamics reach 1e-6 rad ({norm}-norm of z1) in "
           f"{fmt(fast['time'])}-{fmt(worst['time'])} s (the slowest from ||z1(0)|| = {fmt(worst['z0_norm'])} rad): "
           f"{'within' if a else 'NOT within'} the bound from all {len(rows)} starts; (b) simulated settling "
           f"({fmt(CONV_TOL)} rad), cases 1-3: " + ", ".join(f"{fmt(x)} s" for x in settle)
           + f"; (c) T = T_bar + T_sigma reconstructed as {fmt(est['T_min'])}-{fmt(est['T_max'])} s over "
           f"l_i = {fmt(est['rows'][0]['l'])}-{fmt(est['rows'][-1]['l'])}"
           + (f" ({fmt(PAPER_T)} s at l_i = {fmt(lp, 5)}, a value the paper does not give)" if lp is not None else "")
           + ": the free constant l_i decides it (T_bar is not evaluable as printed)")
    if not a:
        return "fails", txt, mg[:1]
    return ("holds" if (b and c) else "partly"), txt, mg


def _claim5(data, rd):
    bn = data["bounds"]
    ts = bn["theorem1"]["overall"]
    ta = bn["remark2"]["T_a"]
    tb = bn["remark2"]["T_b_derived" if rd == "default" else "T_b_printed"]
    mg = [margin("T_sigma/T_a", ts / ta, 1.0), margin("T_sigma/T_b", ts / tb, 1.0)]
    oks = [ts < ta, ts < tb]
    chk = bn["theorem1_check"]
    by = {}
    for r in chk:
        by.setdefault((r["surface"], tuple(r["direction"]), r["start"]), r["time"])
    keys = [(d, s) for (surf, d, s) in by if surf == "ftnsm"]
    fast_a = sum(by[("ftnsm", d, s)] < by[("huang_jia", d, s)] for d, s in keys)
    fast_b = sum(by[("ftnsm", d, s)] < by[("ni", d, s)] for d, s in keys)
    txt = (f"T_sigma (15) = {fmt(ts)} s, T_a = {fmt(ta)} s, T_b ({'derived' if rd == 'default' else 'printed'}) = "
           f"{fmt(tb)} s; reduced dynamics: FTNSM faster than Huang-Jia from {fast_a}/{len(keys)} starts, than "
           f"Ni et al. from {fast_b}/{len(keys)}")
    return _grade(sum(oks), 2), txt, mg


TIMING_PAIRS = (("FTNSM/CTC", "ftnsm", "ctc"), ("ANFTSMC/CTC", "anftsmc", "ctc"), ("FTNSM/ANFTSMC", "ftnsm", "anftsmc"))


def timing_ratios(walls, fid):
    """Per-repeat ratios from interleaved wall times ``walls`` {run id: [s per repeat]}:
    {pair name: {median, min, max, q1, q3, values}}; ``fid`` is the FTNSM run of the reading."""
    out = {}
    for name, a, b in TIMING_PAIRS:
        a = fid if a == "ftnsm" else a
        v = np.asarray(walls[a], dtype=float) / np.asarray(walls[b], dtype=float)
        out[name] = {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()),
                     "q1": float(np.percentile(v, 25)), "q3": float(np.percentile(v, 75)), "values": v.tolist()}
    return out


def _claim6(data, rd):
    tm = data["timing"]
    fid = READINGS[rd]["ftnsm"]
    rat = timing_ratios(tm["walls"], fid)
    mt = data["timing"]["matlab"]
    thr = 1.0 + TIE_MARGIN
    ab = [margin(n, rat[n]["median"], thr, (rat[n]["min"], rat[n]["max"])) for n in ("ANFTSMC/CTC", "FTNSM/ANFTSMC")]
    f_c = margin("FTNSM/CTC", rat["FTNSM/CTC"]["median"], thr, (rat["FTNSM/CTC"]["min"], rat["FTNSM/CTC"]["max"]))
    short = [m for m in ab if not m["value"] > thr]
    # the deciding values: those whose flip alone would change the verdict
    if not short:
        verdict, mg = "holds", ab
    elif f_c["value"] > thr:
        verdict, mg = "partly", [f_c] + (short if len(short) == 1 else [])
    else:
        verdict, mg = "fails", [f_c]
    mat = {"FTNSM/CTC": mt["ftnsm"] / mt["ctc"], "ANFTSMC/CTC": mt["anftsmc"] / mt["ctc"],
           "FTNSM/ANFTSMC": mt["ftnsm"] / mt["anftsmc"]}
    med = {k: float(np.median(v)) for k, v in tm["walls"].items()}
    txt = (f"medians of {tm['repeats']} interleaved runs of {fmt(data['t_final'])} s: CTC {fmt(med['ctc'] * 1e3)} ms, "
           f"ANFTSMC {fmt(med['anftsmc'] * 1e3)} ms, FTNSM {fmt(med[fid] * 1e3)} ms; ratios here (min-max over "
           "the repeats) vs MATLAB: "
           + ", ".join(f"{n} {fmt(rat[n]['median'], 3)} ({fmt(rat[n]['min'], 3)}-{fmt(rat[n]['max'], 3)}) vs "
                       f"{fmt(mat[n], 3)}" for n, _, _ in TIMING_PAIRS))
    return verdict, txt, mg


_CLAIM_FUNCS = {1: _claim1, 2: _claim2, 3: _claim3, 4: _claim4, 5: _claim5, 6: _claim6}


def claims(data):
    """See :func:`claims_for` (every claim)."""
    return claims_for(data, sorted(_CLAIM_FUNCS))


def claims_for(data, ids):
    """The claims table: [{id, claim, rule, default: {verdict, rule_verdict, measured, margins},
    printed: {...}}]. ``verdict`` is "borderline" where a deciding value is within
    BORDERLINE of its threshold, else ``rule_verdict`` (holds / partly / fails)."""
    out = []
    for k in ids:
        row = {"id": k, "claim": CLAIM_TEXT[k], "rule": CLAIM_RULES[k]}
        for rd in READINGS:
            rule_v, txt, mg = _CLAIM_FUNCS[k](data, rd)
            v, _ = decide(rule_v, mg)
            if v == "borderline":
                txt += f" (the rule alone would say '{rule_v}')"
            row[rd] = {"verdict": v, "rule_verdict": rule_v, "measured": txt + margin_text(mg), "margins": mg}
        out.append(row)
    return out
