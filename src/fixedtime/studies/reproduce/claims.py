"""The claims of the paper and the rules that grade them (reproduce study).

Verdicts are pure functions of the analysis data (``metrics.json``): each claim
has a rule written next to it (``CLAIM_RULES``), never a typed-in verdict.
Joint reducer: every comparison is made **per joint** (``reduce="joint"``) and
the rule counts the joints on which it holds.
"""

from __future__ import annotations

import math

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
CHATTER_RATIO = 1e-3  # claim 2: HF RMS (without the disturbance line) < 0.1 % of the RMS torque
TIMING_REPEATS = 5
TIE_MARGIN = 0.10     # claim 6: a run is "slower" only if it takes > 10 % longer

CLAIM_RULES = {
    1: "holds if RMS(FTNSM) < RMS(ANFTSMC) and RMS(ANFTSMC) < RMS(CTC) on both joints (4 comparisons); "
       "fails if none of the 4 holds; partly otherwise.",
    2: f"holds if, on both joints, the FTNSM torque's RMS above {M.DEFAULT_CUTOFF:g} Hz, leaving out the "
       "98-102 Hz band, is below "
       f"{CHATTER_RATIO:.1%} of its RMS (both over the window); fails if on neither; partly otherwise. The "
       "98-102 Hz band is the 100 Hz line of disturbance (26): a controller that rejects the disturbance must "
       "reproduce it, and it is not chattering (the table's HF column keeps it, as docs/paper-notes.md defines). ANFTSMC's "
       "numbers are reported, not graded. (A first version of this rule compared FTNSM with CTC; it was "
       "replaced because CTC's high-frequency content without that line is ~3e-8 N m, which makes a ratio "
       "meaningless.)",
    3: f"holds if every joint of every case stays within {CONV_TOL:g} rad after <= {PAPER_CONV:g} s and the "
       f"slowest case takes <= {SIMILAR_RATIO:g} x the fastest; partly if only one of the two; fails otherwise.",
    4: "holds if (a) the reduced dynamics reach the tolerance before (15) from every start, (b) every Table 1 "
       f"case settles (tol {CONV_TOL:g} rad) before {PAPER_T:g} s and (c) the reconstruction determines "
       f"T within 10 % of {PAPER_T:g} s; fails if (a) fails; partly otherwise.",
    5: "holds if T_sigma (15) < T_a and T_sigma < T_b (derived T_b under the default reading, printed T_b "
       "under the printed reading); fails if neither; partly if one.",
    6: "holds if the measured times keep the paper's order CTC < ANFTSMC < FTNSM (each > 10 % slower than "
       "the one before, smaller gaps are timing noise); partly if FTNSM is still > 10 % slower than CTC; "
       "fails otherwise. Absolute times are not comparable (compiled code here, MATLAB/"
       "Simulink there).",
}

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


def _claim1(data, rd):
    r = READINGS[rd]
    rc, ra, rf = (_m(data, r[k], "rms_error") for k in ("ctc", "anftsmc", "ftnsm"))
    oks = [rf[i] < ra[i] for i in range(2)] + [ra[i] < rc[i] for i in range(2)]
    txt = (f"RMS e over {fmt(data['window'][0])}-{fmt(data['window'][1])} s [rad]: CTC {vec(rc)}, "
           f"ANFTSMC {vec(ra)}, FTNSM {vec(rf)}; FTNSM < ANFTSMC on {sum(oks[:2])}/2 joints, "
           f"ANFTSMC < CTC on {sum(oks[2:])}/2")
    if rd == "printed":
        st = data["runs"]["anftsmc_printed"]["metrics"]
        txt += (f" (ANFTSMC is kept in its standard form: with sign_convention=printed it ends "
                f"'{st['status']}' at t = {fmt(from_json_number(st['t_stop']))} s)")
    return _grade(sum(oks), 4), txt


def _claim2(data, rd):
    r = READINGS[rd]
    hc, ha, hf = (_m(data, r[k], "hf_rms_no_dist") for k in ("ctc", "anftsmc", "ftnsm"))
    fc, fa, ff = (_m(data, r[k], "hf_rms") for k in ("ctc", "anftsmc", "ftnsm"))
    tc, ta, tf = (_m(data, r[k], "tv_rate") for k in ("ctc", "anftsmc", "ftnsm"))
    rf, ra = (_m(data, r[k], "tau_rms") for k in ("ftnsm", "anftsmc"))
    rel = [hf[i] / rf[i] if rf[i] > 0 else float("nan") for i in range(2)]
    rel_a = [ha[i] / ra[i] if ra[i] > 0 else float("nan") for i in range(2)]
    oks = [x < CHATTER_RATIO for x in rel]
    txt = (f"RMS of tau above {fmt(data['cutoff'])} Hz without the 100 Hz disturbance line [N m]: CTC {vec(hc)}, "
           f"ANFTSMC {vec(ha)}, FTNSM {vec(hf)}, i.e. FTNSM {vec([100 * x for x in rel])} % and ANFTSMC "
           f"{vec([100 * x for x in rel_a])} % of their RMS torque; with the line: CTC {vec(fc)}, ANFTSMC "
           f"{vec(fa)}, FTNSM {vec(ff)}; TV of tau [N m/s]: CTC {vec(tc)}, ANFTSMC {vec(ta)}, FTNSM {vec(tf)}")
    return _grade(sum(oks), 2), txt


def _claim3(data, rd):
    cases = READINGS[rd]["cases"]
    per_case = [max(_conv(data, c)) for c in cases]
    within = all(x <= PAPER_CONV for x in per_case)
    finite = [x for x in per_case if math.isfinite(x)]
    similar = len(finite) == len(per_case) and min(finite) > 0 and max(finite) / min(finite) <= SIMILAR_RATIO
    txt = (f"time after which |e_i| <= {fmt(CONV_TOL)} rad (slowest joint), cases 1-3: "
           + ", ".join(f"{fmt(x)} s" for x in per_case)
           + "; at 0.1 rad: " + ", ".join(f"{fmt(max(_conv(data, c, 0.1)))} s" for c in cases))
    return _grade(int(within) + int(similar), 2), txt


def _claim4(data, rd):
    bn = data["bounds"]
    rows = [r for r in bn["theorem1_check"] if r["surface"] == "ftnsm"]
    a = all(r["within"] for r in rows)
    worst = max(rows, key=lambda r: r["time"])
    cases = READINGS[rd]["cases"]
    settle = [max(_conv(data, c)) for c in cases]
    b = all(x <= PAPER_T for x in settle)
    est = bn["settling_estimate"]
    c = abs(est["T_max"] - est["T_min"]) <= 0.1 * PAPER_T and abs(0.5 * (est["T_max"] + est["T_min"]) - PAPER_T) \
        <= 0.1 * PAPER_T
    txt = (f"(a) bound (15) = {fmt(bn['theorem1']['overall'])} s; reduced dynamics reach 1e-6 rad after at most "
           f"{fmt(worst['time'])} s (from ||z1(0)|| = {fmt(worst['z0_norm'])} rad): {'within' if a else 'NOT within'}"
           f" the bound from all {len(rows)} starts; (b) simulated settling ({fmt(CONV_TOL)} rad), cases 1-3: "
           + ", ".join(f"{fmt(x)} s" for x in settle)
           + f"; (c) T = T_bar + T_sigma reconstructed as {fmt(est['T_min'])}-{fmt(est['T_max'])} s depending on "
           "the free constant l_i (T_bar is not evaluable as printed)")
    if not a:
        return "fails", txt
    return ("holds" if (b and c) else "partly"), txt


def _claim5(data, rd):
    bn = data["bounds"]
    ts = bn["theorem1"]["overall"]
    ta = bn["remark2"]["T_a"]
    tb = bn["remark2"]["T_b_derived" if rd == "default" else "T_b_printed"]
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
    return _grade(sum(oks), 2), txt


def _claim6(data, rd):
    w = data["timing"]["wall_time"]
    fid = READINGS[rd]["ftnsm"]
    tc, ta, tf = w["ctc"], w["anftsmc"], w[fid]
    mt = data["timing"]["matlab"]
    slower = lambda a, b: a > (1.0 + TIE_MARGIN) * b  # noqa: E731
    verdict = "holds" if (slower(ta, tc) and slower(tf, ta)) else ("partly" if slower(tf, tc) else "fails")
    txt = (f"best of {data['timing']['repeats']} runs of {fmt(data['t_final'])} s: CTC {fmt(tc * 1e3)} ms, ANFTSMC "
           f"{fmt(ta * 1e3)} ms, FTNSM {fmt(tf * 1e3)} ms (MATLAB: {fmt(mt['ctc'])} s, {fmt(mt['anftsmc'])} s, "
           f"{fmt(mt['ftnsm'])} s); FTNSM/CTC = {fmt(tf / tc, 3)} (MATLAB {fmt(mt['ftnsm'] / mt['ctc'], 3)})")
    return verdict, txt


_CLAIM_FUNCS = {1: _claim1, 2: _claim2, 3: _claim3, 4: _claim4, 5: _claim5, 6: _claim6}


def claims(data):
    """The claims table: [{id, claim, rule, default: {verdict, measured}, printed: {...}}]."""
    out = []
    for k in sorted(_CLAIM_FUNCS):
        row = {"id": k, "claim": CLAIM_TEXT[k], "rule": CLAIM_RULES[k]}
        for rd in READINGS:
            v, txt = _CLAIM_FUNCS[k](data, rd)
            row[rd] = {"verdict": v, "measured": txt}
        out.append(row)
    return out
