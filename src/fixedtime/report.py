"""The reproduction report: run the paper's scenarios, compute every metric,
the bounds and the claims table, and write REPORT.md / REPORT.html.

Verdicts are computed from the measured numbers by the rules stated next to
each claim (``CLAIM_RULES``), never typed in. ``fixedtime reproduce`` is the
front end (:mod:`fixedtime.commands.reproduce`).
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
import re
import time
from pathlib import Path

import numpy as np

from . import bounds as B
from . import metrics as M
from . import paper
from ._io import atomic_path, write_text
from .controllers import FTNSMGains
from .scenarios import load_scenario

SCENARIOS = ("section_4_1", "section_4_2", "printed_readings")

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
       "reproduce it, and it is not chattering (the table's HF column keeps it, as NOTES.md defines). ANFTSMC's "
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


# ---- formatting ---------------------------------------------------------------------
def fmt(x, digits=4):
    """Numbers as the report prints them: 4 significant digits, 'inf', 'n/a'."""
    if x is None:
        return "n/a"
    x = float(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def _vec(v):
    return "[" + ", ".join(fmt(x, 3) for x in v) + "]"


def _jsonable(o):
    """inf -> "inf", nan -> None, numpy -> Python (metrics.json is strict JSON)."""
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (np.floating, float)):
        x = float(o)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    return o


def _f(x):
    """Inverse of _jsonable for one number."""
    if x is None:
        return float("nan")
    if x == "inf":
        return float("inf")
    if x == "-inf":
        return float("-inf")
    return float(x)


# ---- running -----------------------------------------------------------------------------
def report_window(t_final):
    """(5, 30) s for the paper's horizon; scaled into shorter runs."""
    return (min(5.0, 0.5 * t_final), min(30.0, t_final))


def run_all(t_final=None, progress=print):
    """Run every run of the three scenarios; returns {id: dict(spec, scenario, result)}."""
    runs = {}
    for name in SCENARIOS:
        scen = load_scenario(name)
        for spec in scen.runs:
            t1 = time.perf_counter()
            res = spec.run(t_final)
            runs[spec.id] = {"spec": spec, "scenario": scen.name, "scenario_title": scen.title, "result": res}
            progress(f"  {scen.name}/{spec.id:<22s} {res.status:<9s} rms e = {_rms_text(res)} rad "
                     f"({time.perf_counter() - t1:.2f} s)")
    return runs


def _rms_text(res):
    try:
        return _vec(M.rms_error(res, M.clip_window(res, report_window(res.t[-1]))))
    except (ValueError, TypeError):
        return "n/a"


def time_controllers(runs, t_final, repeats=TIMING_REPEATS):
    """Best-of-``repeats`` wall time of the Section 4.1 runs and the printed FTNSM [s]."""
    out = {}
    for rid in ("ctc", "anftsmc", "ftnsm", "ftnsm_printed"):
        spec = runs[rid]["spec"]
        walls = [runs[rid]["result"].wall_time]
        for _ in range(repeats - 1):
            walls.append(spec.run(t_final).wall_time)
        out[rid] = float(min(walls))
    return out


# ---- analysis -----------------------------------------------------------------------------
def analyse(runs, t_final, timing, progress=print):
    """Metrics of every run, the bounds, and the claims table (plain data)."""
    window = report_window(t_final)
    tols = M.DEFAULT_TOLERANCES
    mets = {}
    for rid, r in runs.items():
        mets[rid] = {"scenario": r["scenario"], "label": r["spec"].label, "spec": r["spec"].describe(),
                     "metrics": M.summarize(r["result"], window=window, tolerances=tols)}
    progress("  bounds: Theorem 1, Remark 2, reduced-dynamics check from 0.1 to 1e4 rad ...")
    g = FTNSMGains()
    per, overall = B.theorem1_bound(g, 2)
    check = B.theorem1_check(g, starts=np.logspace(-1, 4, 11), tol=1e-6,
                             directions=((1.0, 1.0), (1.0, 0.0), (0.0, 1.0)))
    est = B.settling_time_estimate(g, 2)
    bnds = {
        "theorem1": {"per_joint": per.tolist(), "overall": overall},
        "remark2": {"T_a": B.remark2_Ta(g), "T_a_per_joint": B.remark2_Ta(g, per_joint=True).tolist(),
                    "T_b_printed": B.remark2_Tb(g, variant="printed"),
                    "T_b_printed_per_joint": B.remark2_Tb(g, variant="printed", per_joint=True).tolist(),
                    "T_b_derived": B.remark2_Tb(g, variant="derived"),
                    "T_b_derived_per_joint": B.remark2_Tb(g, variant="derived", per_joint=True).tolist()},
        "theorem1_check": check,
        "settling_estimate": est,
        "lemma1_reconstruction": {"q1": est["q1"], "q2": est["q2"]},
    }
    data = {"t_final": t_final, "window": list(window), "tolerances": list(tols), "cutoff": M.DEFAULT_CUTOFF,
            "runs": mets, "bounds": bnds, "timing": {"wall_time": timing, "matlab": dict(paper.MATLAB_TIMES),
                                                      "repeats": TIMING_REPEATS}}
    data["claims"] = claims(data)
    return data


def _m(data, rid, key):
    return [_f(x) for x in data["runs"][rid]["metrics"][key]]


def _conv(data, rid, tol=CONV_TOL):
    return [_f(x) for x in data["runs"][rid]["metrics"]["convergence_time"][repr(float(tol))]]


def _grade(n_ok, n_all):
    return "holds" if n_ok == n_all else ("fails" if n_ok == 0 else "partly")


def _claim1(data, rd):
    r = READINGS[rd]
    rc, ra, rf = (_m(data, r[k], "rms_error") for k in ("ctc", "anftsmc", "ftnsm"))
    oks = [rf[i] < ra[i] for i in range(2)] + [ra[i] < rc[i] for i in range(2)]
    txt = (f"RMS e over {fmt(data['window'][0])}-{fmt(data['window'][1])} s [rad]: CTC {_vec(rc)}, "
           f"ANFTSMC {_vec(ra)}, FTNSM {_vec(rf)}; FTNSM < ANFTSMC on {sum(oks[:2])}/2 joints, "
           f"ANFTSMC < CTC on {sum(oks[2:])}/2")
    if rd == "printed":
        st = data["runs"]["anftsmc_printed"]["metrics"]
        txt += (f" (ANFTSMC is kept in its standard form: with sign_convention=printed it ends "
                f"'{st['status']}' at t = {fmt(_f(st['t_stop']))} s)")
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
    txt = (f"RMS of tau above {fmt(data['cutoff'])} Hz without the 100 Hz disturbance line [N m]: CTC {_vec(hc)}, "
           f"ANFTSMC {_vec(ha)}, FTNSM {_vec(hf)}, i.e. FTNSM {_vec([100 * x for x in rel])} % and ANFTSMC "
           f"{_vec([100 * x for x in rel_a])} % of their RMS torque; with the line: CTC {_vec(fc)}, ANFTSMC "
           f"{_vec(fa)}, FTNSM {_vec(ff)}; TV of tau [N m/s]: CTC {_vec(tc)}, ANFTSMC {_vec(ta)}, FTNSM {_vec(tf)}")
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


# ---- writing ------------------------------------------------------------------------------
CSV_FIELDS = ["run", "scenario", "label", "controller", "case", "settings", "joint", "status", "t_stop",
              "wall_time", "rms_error", "max_error", "iae", "ise", "effort", "peak_tau", "tv_rate", "hf_rms",
              "hf_rms_no_dist"]


def write_metrics(data, out):
    """metrics.json (everything), metrics.csv (one row per run and joint), bounds.json."""
    out = Path(out)
    write_text(out / "metrics.json", json.dumps(_jsonable(data), indent=1, allow_nan=False) + "\n")
    write_text(out / "bounds.json", json.dumps(_jsonable(data["bounds"]), indent=1, allow_nan=False) + "\n")
    tols = data["tolerances"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS + [f"convergence_time_{t:g}" for t in tols])
    for rid, r in data["runs"].items():
        m = r["metrics"]
        sp = r["spec"]
        for i in range(len(m["rms_error"])):
            w.writerow([rid, r["scenario"], r["label"], sp["controller"], sp["case"],
                        ";".join(f"{k}={v}" for k, v in sp["settings"].items()), i + 1, m["status"],
                        m["t_stop"], m["wall_time"]]
                       + [m[k][i] for k in CSV_FIELDS[10:]]
                       + [m["convergence_time"][repr(float(t))][i] for t in tols])
    write_text(out / "metrics.csv", buf.getvalue())


def metrics_table_rows(data):
    """(header, rows) of the report's metrics table; cells are fmt() of metrics.json values."""
    tol = repr(float(CONV_TOL))
    header = ["run", "status", "RMS e1", "RMS e2", "max e1", "max e2", f"t_c({CONV_TOL:g}) 1",
              f"t_c({CONV_TOL:g}) 2", "peak tau1", "peak tau2", "TV tau1", "TV tau2", "HF tau1", "HF tau2",
              "HF-d tau1", "HF-d tau2", "effort 1", "effort 2", "wall [ms]"]
    rows = []
    for rid, r in data["runs"].items():
        m = r["metrics"]
        vals = (m["rms_error"] + m["max_error"] + m["convergence_time"][tol] + m["peak_tau"] + m["tv_rate"]
                + m["hf_rms"] + m["hf_rms_no_dist"] + m["effort"])
        rows.append([rid, m["status"]] + [fmt(_f(v)) for v in vals] + [fmt(_f(m["wall_time"]) * 1e3)])
    return header, rows


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |")
    return "\n".join(lines)


def markdown(data, figures, elapsed=None):
    """REPORT.md text. ``figures``: [(file name, caption)] relative to the report."""
    bn = data["bounds"]
    L = []
    L.append("# fixedtime: reproduction of the adaptive FTNSM paper\n")
    L.append("Generated by `fixedtime reproduce`" + (f" in {elapsed:.1f} s" if elapsed else "") + ".\n")
    if data["t_final"] < paper.T_FINAL:
        L.append(f"**Short horizon: t_final = {fmt(data['t_final'])} s (the paper uses 30 s). The windowed "
                 f"metrics use {fmt(data['window'][0])}-{fmt(data['window'][1])} s and the verdicts below "
                 "are not the paper's.**\n")
    L.append("## Setup\n")
    L.append("* Plant: the two-link arm (25) with the true parameters m1 = 0.6 kg, m2 = 1.8 kg, l1 = 1 m, "
             "l2 = 0.8 m, J1 = J2 = 6 kg m^2; every controller uses the nominal model (m1 = 0.5, m2 = 1.5, "
             "J1 = J2 = 5).")
    L.append("* Disturbance (26), reference (27), Table 1 initial states (zero initial velocity), classic RK4 "
             f"at dt = 1 ms for {fmt(data['t_final'])} s, controller evaluated at every RK stage.")
    L.append(f"* Metrics (NOTES.md): RMS / max |e| over t in [{fmt(data['window'][0])}, {fmt(data['window'][1])}] s; "
             "t_c(tol): time after which |e_i| <= tol to the end; effort: integral of tau^2 over the run; TV: "
             "total variation of tau per second and HF: RMS of tau above "
             f"{fmt(data['cutoff'])} Hz, both over the window.")
    L.append("* Gains: Section 4 of the paper for FTNSM, CTC Kp = 200, Kd = 20 (form=standard), ANFTSMC as "
             "printed with epsilon = 0.01 (sign_convention=standard).\n")
    L.append("### Errata options (NOTES.md)\n")
    L.append("* **Default reading** (mathematically consistent): j_coeff=derived, sbar_switch=ignore, "
             "theta_switch=norm, phi_switch=norm, uv=linear, second_exponent=varphi, surface=ftnsm; "
             "ANFTSMC sign_convention=standard; CTC form=standard.")
    L.append(f"* **Printed reading**: {PRINTED_READING}, everything else as the default. ANFTSMC with its "
             "printed signs (sign_convention=printed) is positive feedback; it is run and reported but the "
             "claims compare against its standard form.")
    L.append("* Every other reading that changes the results is run alone on case 1 (table 'Readings').\n")
    L.append("## Claims\n")
    L.append("Verdicts are computed from the metrics by the rule given for each claim.\n")
    hdr = ["#", "paper's statement", "measured, default reading", "verdict (default)",
           "measured, printed reading", "verdict (printed)"]
    rows = [[c["id"], c["claim"], c["default"]["measured"], f"**{c['default']['verdict']}**",
             c["printed"]["measured"], f"**{c['printed']['verdict']}**"] for c in data["claims"]]
    L.append(_table(hdr, rows) + "\n")
    L.append("Rules:\n")
    for c in data["claims"]:
        L.append(f"{c['id']}. {c['rule']}")
    L.append("")
    L.append("## Computation time\n")
    w, mt = data["timing"]["wall_time"], data["timing"]["matlab"]
    L.append(_table(["controller", f"this machine, best of {data['timing']['repeats']} [ms]",
                     f"MATLAB (paper, 30 s) [s]", "ratio to CTC here", "ratio to CTC in MATLAB"],
                    [[name, fmt(w[rid] * 1e3), fmt(mt[mk]), fmt(w[rid] / w["ctc"], 3), fmt(mt[mk] / mt["ctc"], 3)]
                     for name, rid, mk in (("CTC", "ctc", "ctc"), ("ANFTSMC", "anftsmc", "anftsmc"),
                                           ("FTNSM", "ftnsm", "ftnsm"), ("FTNSM printed", "ftnsm_printed", "ftnsm"))]))
    L.append(f"\nSimulated horizon here: {fmt(data['t_final'])} s (compiled kernel, compilation excluded).\n")
    L.append("## Metrics\n")
    L.append("Per-joint values (1, 2); e in rad, tau in N m, TV in N m/s, effort in N^2 m^2 s; "
             "'inf' = never settles; t_c = the time after which |e_i| <= 0.01 rad; HF = RMS of tau above "
             f"{fmt(data['cutoff'])} Hz, HF-d = the same without the 98-102 Hz band (the 100 Hz line of "
             "disturbance (26)). Every number is in metrics.json / metrics.csv.\n")
    h, r = metrics_table_rows(data)
    L.append(_table(h, r) + "\n")
    L.append("### Readings (case 1)\n")
    base = data["runs"]["ftnsm"]["metrics"]
    rws = []
    for rid, rr in data["runs"].items():
        if rr["scenario"] != "printed_readings" and rid != "ftnsm":
            continue
        m = rr["metrics"]
        if rr["spec"]["case"] != 1:
            continue
        ratio = "/".join(fmt(_f(a) / _f(b), 3) for a, b in zip(m["rms_error"], base["rms_error"]))
        rws.append([rid, rr["label"], m["status"], _vec([_f(x) for x in m["rms_error"]]), ratio,
                    _vec([_f(x) for x in m["hf_rms"]]), _vec([_f(x) for x in m["peak_tau"]])])
    L.append(_table(["run", "reading", "status", "RMS e [rad]", "RMS / default FTNSM", "HF tau [N m]",
                     "peak tau [N m]"], rws) + "\n")
    L.append("## Bounds\n")
    th = bn["theorem1"]
    rm = bn["remark2"]
    L.append(_table(["bound", "joint 1 [s]", "joint 2 [s]", "max [s]"], [
        ["Theorem 1 (15), T_sigma", fmt(th["per_joint"][0]), fmt(th["per_joint"][1]), fmt(th["overall"])],
        ["Remark 2 T_a (Huang-Jia)", fmt(rm["T_a_per_joint"][0]), fmt(rm["T_a_per_joint"][1]), fmt(rm["T_a"])],
        ["Remark 2 T_b as printed (alpha_2i)", fmt(rm["T_b_printed_per_joint"][0]),
         fmt(rm["T_b_printed_per_joint"][1]), fmt(rm["T_b_printed"])],
        ["Remark 2 T_b derived (alpha_1i)", fmt(rm["T_b_derived_per_joint"][0]),
         fmt(rm["T_b_derived_per_joint"][1]), fmt(rm["T_b_derived"])]]) + "\n")
    L.append("**Numerical check of Theorem 1.** The reduced sliding dynamics dz1/dt = -chi(z1)(a1 sig^Theta(z1) + "
             "a2 sig^(T3/T4)(z1)) are integrated (Dormand-Prince 5(4)) from ||z1(0)|| = 0.1 to 1e4 rad along "
             "three directions; the table lists the time to ||z1|| <= 1e-6 rad.\n")
    chk = bn["theorem1_check"]
    dirs = list(dict.fromkeys(tuple(r["direction"]) for r in chk))
    surfs = list(dict.fromkeys(r["surface"] for r in chk))
    starts = list(dict.fromkeys(r["start"] for r in chk))
    look = {(r["surface"], tuple(r["direction"]), r["start"]): r for r in chk}
    hdr = ["start s (z0 = s d)"] + [f"{s} d={list(d)}" for s in surfs for d in dirs]
    rws = [[fmt(s)] + [fmt(look[(su, d, s)]["time"]) for su in surfs for d in dirs] for s in starts]
    rws.append(["bound"] + [fmt(look[(su, d, starts[0])]["bound"]) for su in surfs for d in dirs])
    L.append(_table(hdr, rws) + "\n")
    n_in = sum(r["within"] for r in chk)
    L.append(f"{n_in} of {len(chk)} integrations reach the tolerance before their bound "
             "((15) for ftnsm, T_a for huang_jia, derived T_b for ni).\n")
    est = bn["settling_estimate"]
    L.append("**The paper's T ~ 21 s.** " + " ".join(est["assumptions"]) + "\n")
    L.append(_table(["l_i", "varpi", "Pi1", "Pi2", "T_bar [s]", "T = T_bar + T_sigma [s]"],
                    [[fmt(r["l"]), fmt(r["varpi"]), fmt(r["Pi1"]), fmt(r["Pi2"]), fmt(r["T_bar"]), fmt(r["T"])]
                     for r in est["rows"]]) + "\n")
    lp = est.get("l_for_paper_T")
    L.append(f"Under these assumptions T runs from {fmt(est['T_min'])} s to {fmt(est['T_max'])} s with the free "
             f"constant l_i, so the printed formulas do not determine the paper's {fmt(PAPER_T)} s"
             + (f"; this reading gives {fmt(PAPER_T)} s for l_i = {fmt(lp)}, a value the paper does not state."
                if lp is not None else f"; no l_i gives {fmt(PAPER_T)} s.") + "\n")
    L.append("## Figures\n")
    for name, cap in figures:
        L.append(f"### {cap}\n\n![{cap}]({name})\n")
    return "\n".join(L) + "\n"


def _inline(text):
    t = html.escape(text.replace("\\|", "|"), quote=False)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    return t


def markdown_to_html(md, folder, title="fixedtime reproduction report"):
    """The small Markdown subset REPORT.md uses -> a standalone HTML page with the
    PNG figures inlined as base64."""
    out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>"
           "body{font-family:sans-serif;max-width:1200px;margin:2em auto;line-height:1.4;padding:0 1em}"
           "table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}"
           "td,th{border:1px solid #bbb;padding:3px 6px;vertical-align:top}th{background:#eee}"
           "img{max-width:100%;border:1px solid #ddd}code{background:#f3f3f3}</style></head><body>"]
    lines = md.splitlines()
    i = 0
    in_list = None
    while i < len(lines):
        ln = lines[i]
        if in_list and not (ln.startswith("* ") or re.match(r"^\d+\. ", ln)):
            out.append(f"</{in_list}>")
            in_list = None
        if ln.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in re.split(r"(?<!\\)\|", lines[i].strip()[1:-1])])
                i += 1
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in rows[0]) + "</tr>")
            for r in rows[2:]:
                out.append("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>")
            out.append("</table>")
            continue
        m = re.match(r"^(#+) (.*)", ln)
        img = re.match(r"^!\[(.*)\]\((.*)\)$", ln)
        if m:
            k = len(m.group(1))
            out.append(f"<h{k}>{_inline(m.group(2))}</h{k}>")
        elif img:
            p = Path(folder) / img.group(2)
            src = img.group(2)
            if p.is_file():
                src = "data:image/png;base64," + base64.b64encode(p.read_bytes()).decode("ascii")
            out.append(f"<p><img alt='{html.escape(img.group(1))}' src='{src}'></p>")
        elif ln.startswith("* ") or re.match(r"^\d+\. ", ln):
            kind = "ul" if ln.startswith("* ") else "ol"
            if in_list != kind:
                if in_list:
                    out.append(f"</{in_list}>")
                out.append(f"<{kind}>")
                in_list = kind
            item = re.sub(r"^(\* |\d+\. )", "", ln)
            out.append(f"<li>{_inline(item)}</li>")
        elif ln.strip():
            out.append(f"<p>{_inline(ln)}</p>")
        i += 1
    if in_list:
        out.append(f"</{in_list}>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(data, figures, out, elapsed=None):
    out = Path(out)
    md = markdown(data, figures, elapsed)
    write_text(out / "REPORT.md", md)
    write_text(out / "REPORT.html", markdown_to_html(md, out))
    return out / "REPORT.md", out / "REPORT.html"


# ---- figures ------------------------------------------------------------------------------
def make_figures(runs, data, out, progress=print):
    """Write every PNG; returns [(file name, caption)]."""
    from . import plotting as P

    out = Path(out)
    R = {k: v["result"] for k, v in runs.items()}
    figs = []

    def save(name, figax, caption):
        P.save_figure(figax[0], out / name)
        figs.append((name, caption))
        progress(f"  figure {name}")

    for rd, suffix, tag in (("default", "", "default reading"), ("printed", "_printed", "printed reading")):
        rs = READINGS[rd]
        trio = [("CTC", R[rs["ctc"]]), ("ANFTSMC", R[rs["anftsmc"]]), ("Adaptive FTNSM", R[rs["ftnsm"]])]
        save(f"fig04_tracking{suffix}.png", P.plot_tracking(trio, f"Fig. 4: position tracking, case 1 ({tag})"),
             f"Fig. 4 ({tag}): position tracking, CTC / ANFTSMC / FTNSM")
        save(f"fig05_errors{suffix}.png", P.plot_errors(trio, f"Fig. 5: tracking errors, case 1 ({tag})"),
             f"Fig. 5 ({tag}): tracking errors")
        if rd == "default":
            save("fig06_control_ctc.png", P.plot_control(R["ctc"], "Fig. 6: control input of CTC"),
                 "Fig. 6: control input of CTC")
            save("fig07_control_anftsmc.png", P.plot_control(R["anftsmc"], "Fig. 7: control input of ANFTSMC"),
                 "Fig. 7: control input of ANFTSMC")
        save(f"fig08_control_ftnsm{suffix}.png",
             P.plot_control(R[rs["ftnsm"]], f"Fig. 8: control input of the adaptive FTNSM ({tag})"),
             f"Fig. 8 ({tag}): control input of the adaptive FTNSM")
        cases = [(f"Case {k + 1}: q(0) = {list(paper.CASES[k + 1])} rad", R[c]) for k, c in enumerate(rs["cases"])]
        save(f"fig09_tracking_cases{suffix}.png",
             P.plot_tracking(cases, f"Fig. 9: FTNSM position tracking, Table 1 cases ({tag})"),
             f"Fig. 9 ({tag}): FTNSM position tracking for the Table 1 cases")
        save(f"fig10_errors_cases{suffix}.png",
             P.plot_errors(cases, f"Fig. 10: FTNSM tracking errors, Table 1 cases ({tag})"),
             f"Fig. 10 ({tag}): FTNSM tracking errors for the Table 1 cases")
    save("fig07_anftsmc_printed_divergence.png",
         P.plot_errors([("ANFTSMC, sign_convention=printed", R["anftsmc_printed"]),
                        ("ANFTSMC, standard", R["anftsmc"])],
                       "ANFTSMC as printed (positive feedback) vs standard signs: the printed one stops at "
                       f"t = {R['anftsmc_printed'].t_stop:.3g} s ({R['anftsmc_printed'].status})"),
         "ANFTSMC with the printed sign convention diverges")
    variants = [("default", R["ftnsm"]), ("j_coeff=printed", R["ftnsm_jprinted"]),
                ("uv=printed", R["ftnsm_uvprinted"]), ("second_exponent=phi", R["ftnsm_phi"]),
                ("surface=huang_jia", R["ftnsm_huang_jia"]), ("surface=ni", R["ftnsm_ni"])]
    save("readings_errors.png", P.plot_errors(variants, "FTNSM tracking errors under each reading, case 1"),
         "FTNSM under each reading of NOTES.md, case 1")
    save("theorem1_check.png",
         P.plot_bounds_check([r for r in data["bounds"]["theorem1_check"] if r["direction"] == [1.0, 1.0]],
                             "Theorem 1: reduced sliding dynamics from z0 = s (1, 1) vs the bounds"),
         "Theorem 1: reduced sliding dynamics vs the bounds")
    return figs


def reproduce(out, t_final=None, progress=print):
    """Everything ``fixedtime reproduce`` does; returns the analysis data."""
    from ._io import ensure_writable_dir

    t_start = time.perf_counter()
    out = ensure_writable_dir(out)
    t_final = paper.T_FINAL if t_final is None else float(t_final)
    if not (math.isfinite(t_final) and t_final > 0):
        raise ValueError(f"--t-final must be a positive number of seconds, got {t_final!r}")
    progress(f"fixedtime reproduce: {len(SCENARIOS)} scenarios, t_final = {t_final:g} s -> {out}")
    progress("[1/4] simulating (the first run compiles the kernel, ~25 s when not cached)")
    runs = run_all(t_final, progress)
    timing = time_controllers(runs, t_final)
    progress("[2/4] metrics, bounds and claims")
    data = analyse(runs, t_final, timing, progress)
    write_metrics(data, out)
    progress("[3/4] figures")
    figs = make_figures(runs, data, out, progress)
    progress("[4/4] report")
    elapsed = time.perf_counter() - t_start
    md, ht = write_report(data, figs, out, elapsed)
    for c in data["claims"]:
        progress(f"  claim {c['id']}: default {c['default']['verdict']:<7s} printed {c['printed']['verdict']}")
    progress(f"done in {time.perf_counter() - t_start:.1f} s: {md}, {ht}, metrics.csv, metrics.json, bounds.json, "
             f"{len(figs)} figures")
    return data
