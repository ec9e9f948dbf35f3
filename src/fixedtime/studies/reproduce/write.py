"""Writing the reproduction: metrics.json / metrics.csv / bounds.json, the
figures and REPORT.md / REPORT.html."""

from __future__ import annotations

import base64
import csv
import html
import io
import math
import re
from dataclasses import asdict, is_dataclass
from pathlib import Path

from ... import paper
from ..._report import (dump_json, fmt, from_json_number, md_table, parse_formats, provenance, save_figures, vec,
                        write_text, writing_folder)
from .claims import COMMON_RULE, CONV_TOL, PAPER_T, PRINTED_READING, READINGS, TIMING_PAIRS, timing_ratios

# ---- writing ------------------------------------------------------------------------------
CSV_FIELDS = ["run", "scenario", "label", "controller", "case", "settings", "joint", "status", "t_stop",
              "wall_time", "rms_error", "max_error", "iae", "ise", "effort", "peak_tau", "tv_rate", "hf_rms",
              "hf_rms_no_dist"]


def write_metrics(data, out):
    """metrics.json (everything), metrics.csv (one row per run and joint), bounds.json."""
    out = Path(out)
    write_text(out / "metrics.json", dump_json(data))
    write_text(out / "bounds.json", dump_json(data["bounds"]))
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


METRICS_PARTS = (
    ("Tracking", ["RMS e1", "RMS e2", "max e1", "max e2", f"t_c({CONV_TOL:g}) 1", f"t_c({CONV_TOL:g}) 2",
                  "wall [ms]"]),
    ("Torque", ["peak tau1", "peak tau2", "TV tau1", "TV tau2", "HF tau1", "HF tau2", "HF-d tau1", "HF-d tau2",
                "effort 1", "effort 2"]),
)


def metrics_table_rows(data):
    """(header, rows) of every metric of every run; cells are fmt() of metrics.json values.
    The report prints it in the parts of :data:`METRICS_PARTS` (:func:`metrics_tables`)."""
    tol = repr(float(CONV_TOL))
    header = ["run", "status", "RMS e1", "RMS e2", "max e1", "max e2", f"t_c({CONV_TOL:g}) 1",
              f"t_c({CONV_TOL:g}) 2", "peak tau1", "peak tau2", "TV tau1", "TV tau2", "HF tau1", "HF tau2",
              "HF-d tau1", "HF-d tau2", "effort 1", "effort 2", "wall [ms]"]
    rows = []
    for rid, r in data["runs"].items():
        m = r["metrics"]
        vals = (m["rms_error"] + m["max_error"] + m["convergence_time"][tol] + m["peak_tau"] + m["tv_rate"]
                + m["hf_rms"] + m["hf_rms_no_dist"] + m["effort"])
        rows.append([rid, m["status"]] + [fmt(from_json_number(v)) for v in vals]
                    + [fmt(from_json_number(m["wall_time"]) * 1e3)])
    return header, rows


def metrics_tables(data):
    """[(part name, header, rows)]: :func:`metrics_table_rows` split into the parts of
    :data:`METRICS_PARTS`, each led by the run id (and the status in the first), so that
    each part fits a 1,280 px page."""
    header, rows = metrics_table_rows(data)
    out = []
    for k, (name, cols) in enumerate(METRICS_PARTS):
        idx = [0] + ([1] if k == 0 else []) + [header.index(c) for c in cols]
        out.append((name, [header[i] for i in idx], [[r[i] for i in idx] for r in rows]))
    return out


# ---- claims as data -------------------------------------------------------------------------
VERDICT_COLORS = {"holds": "#1a7f37", "partly": "#9a6700", "fails": "#cf222e", "borderline": "#6e40c9"}


def _pct(m):
    x = m["margin"]
    return "n/a" if math.isnan(x) else ("inf" if math.isinf(x) else f"{100 * x:+.1f} %")


def deciding(margins):
    """The deciding quantity of a verdict: of ``margins``, the borderline ones first (a
    borderline verdict shows why), then the one nearest to its threshold (smallest
    |margin|; NaN first), i.e. the first whose change would flip the verdict."""
    def key(m):
        x = m["margin"]
        return (not m["borderline"], -1.0 if math.isnan(x) else abs(x))
    return min(margins, key=key)


def claim_rows(data):
    """The claims table as data: one row per claim and reading, {id, claim, reading,
    verdict, rule_verdict, name, value, threshold, margin, borderline, color} with the
    deciding quantity of :func:`deciding`."""
    rows = []
    for c in data["claims"]:
        for rd in READINGS:
            v = c[rd]
            d = deciding(v["margins"])
            rows.append({"id": c["id"], "claim": c["claim"], "reading": rd, "verdict": v["verdict"],
                         "rule_verdict": v["rule_verdict"], "name": d["name"], "value": d["value"],
                         "threshold": d["threshold"], "margin": d["margin"], "borderline": d["borderline"],
                         "spread": d.get("spread"),
                         "color": VERDICT_COLORS[v["verdict"]]})
    return rows


def _options_text():
    return {"default": "j_coeff=derived, sbar_switch=ignore, theta_switch=norm, phi_switch=norm, uv=linear, "
                       "second_exponent=varphi, surface=ftnsm; ANFTSMC sign_convention=standard; CTC form=standard",
            "printed": "j_coeff=printed, uv=printed, everything else as the default reading"}


def _figure_entries(figures):
    """Normalise ``figures``: (name, caption) pairs or the dicts of :func:`make_figures`."""
    out = []
    for f in figures:
        if isinstance(f, dict):
            out.append(f)
        else:
            name, cap = f[0], f[1]
            out.append({"name": name, "caption": cap, "files": [name]})
    return out


def markdown(data, figures, elapsed=None, about=None):
    """REPORT.md text. ``figures``: [(file name, caption)] relative to the report, or the
    entries of :func:`make_figures`; ``about``: :func:`fixedtime._report.provenance`
    (None: taken now)."""
    bn = data["bounds"]
    about = provenance() if about is None else about
    opts = _options_text()
    L = []
    L.append("# fixedtime: reproduction of the adaptive FTNSM paper\n")
    L.append(md_table(["this report", ""], [
        ["package", f"fixedtime {about.get('fixedtime')}"
         + (f", commit {about['commit']}" if about.get("commit") else " (commit not known: not run from a checkout)")],
        ["date", about.get("date", "n/a")],
        ["machine", f"{about.get('cpu', 'n/a')}, {about.get('cpus', 'n/a')} logical CPUs, {about.get('platform', '')}, "
                    f"Python {about.get('python', '')}, NumPy {about.get('numpy', '')}; load average "
                    f"{fmt(about.get('load_average'), 3)} at the start of writing"],
        ["command", "`fixedtime reproduce`" + (f", {elapsed:.1f} s" if elapsed else "")
         + f"; t_final = {fmt(data['t_final'])} s, dt = 1 ms, RK4"],
        ["default reading", opts["default"]],
        ["printed reading", opts["printed"]],
    ]) + "\n")
    if data["t_final"] < paper.T_FINAL:
        L.append(f"**Short horizon: t_final = {fmt(data['t_final'])} s (the paper uses 30 s). The windowed "
                 f"metrics use {fmt(data['window'][0])}-{fmt(data['window'][1])} s and the verdicts below "
                 "are not the paper's.**\n")
    L.append("## Claims\n")
    L.append("One row per claim and reading: the verdict and the quantity that decides it (of those the rule "
             "tests, the one nearest to its threshold, whose change would flip the verdict first). "
             + COMMON_RULE + " Every number behind a verdict is in the claim's detail below.\n")
    rows, prev = [], None
    for r in claim_rows(data):
        first = r["id"] != prev
        prev = r["id"]
        rows.append([f"[{r['id']}](#claim-{r['id']}-in-detail)" if first else "",
                     r["claim"] if first else "", r["reading"], f"**{r['verdict']}**",
                     r["name"] + (f" (min-max {fmt(r['spread'][0], 3)}-{fmt(r['spread'][1], 3)})" if r.get("spread") else ""),
                     fmt(r["value"], 3), fmt(r["threshold"], 3), _pct(r)])
    L.append(md_table(["#", "the paper's claim", "reading", "verdict", "deciding value", "value", "threshold",
                       "margin"], rows) + "\n")
    L.append("## Setup\n")
    L.append("* Plant: the two-link arm (25) with the true parameters m1 = 0.6 kg, m2 = 1.8 kg, l1 = 1 m, "
             "l2 = 0.8 m, J1 = J2 = 6 kg m^2; every controller uses the nominal model (m1 = 0.5, m2 = 1.5, "
             "J1 = J2 = 5).")
    L.append("* Disturbance (26), reference (27), Table 1 initial states (zero initial velocity), classic RK4 "
             f"at dt = 1 ms for {fmt(data['t_final'])} s, controller evaluated at every RK stage.")
    L.append(f"* Metrics (docs/paper-notes.md): RMS / max |e| over t in [{fmt(data['window'][0])}, {fmt(data['window'][1])}] s; "
             "t_c(tol): time after which |e_i| <= tol to the end; effort: integral of tau^2 over the run; TV: "
             "total variation of tau per second and HF: RMS of tau above "
             f"{fmt(data['cutoff'])} Hz, both over the window. Joint reducer: none, every number is per joint "
             "(reduce=\"joint\"); the claims compare joint by joint.")
    L.append("* Gains: Section 4 of the paper for FTNSM, CTC Kp = 200, Kd = 20 (form=standard), ANFTSMC as "
             "printed with epsilon = 0.01 (sign_convention=standard).")
    L.append("* The paper prints no tracking-error numbers: claim 1 compares against the orderings read from "
             "its Figs. 4-5, the other claims against the numbers it prints.\n")
    L.append("### Errata options (docs/paper-notes.md)\n")
    L.append(f"* **Default reading** (mathematically consistent): {opts['default']}.")
    L.append(f"* **Printed reading**: {PRINTED_READING}, everything else as the default. ANFTSMC with its "
             "printed signs (sign_convention=printed) is positive feedback; it is run and reported but the "
             "claims compare against its standard form.")
    L.append("* Every other reading that changes the results is run alone on case 1 (table 'Readings').\n")
    L.append("## Claims in detail\n")
    for c in data["claims"]:
        L.append(f"<!-- details -->\n### Claim {c['id']} in detail\n")
        L.append(f"{c['claim']}\n")
        L.append(f"Rule: {c['rule']}\n")
        mrows = []
        for rd in READINGS:
            v = c[rd]
            for m in v["margins"]:
                sp = f"{fmt(m['spread'][0], 3)}-{fmt(m['spread'][1], 3)}" if "spread" in m else ""
                mrows.append([rd, f"**{v['verdict']}**" + (f" (rule alone: {v['rule_verdict']})"
                                                            if v["verdict"] != v["rule_verdict"] else ""),
                              m["name"], fmt(m["value"], 4), sp, fmt(m["threshold"], 4), _pct(m),
                              "yes" if m["borderline"] else "no"])
        L.append(md_table(["reading", "verdict", "quantity", "value", "min-max", "threshold", "margin",
                           "borderline"], mrows) + "\n")
        for rd in READINGS:
            L.append(f"* **{rd} reading, measured**: {c[rd]['measured'].split('; margins: ')[0]}.")
        L.append("\n<!-- /details -->\n")
    L.append("## Computation time\n")
    w, mt = data["timing"]["wall_time"], data["timing"]["matlab"]
    n_rep = data["timing"]["repeats"]
    L.append(md_table(["controller", f"this machine, median of {n_rep} interleaved runs [ms]",
                       "min-max [ms]", "MATLAB (paper, 30 s) [s]"],
                      [[name, fmt(w[rid] * 1e3), f"{fmt(min(data['timing']['walls'][rid]) * 1e3)}-"
                        f"{fmt(max(data['timing']['walls'][rid]) * 1e3)}", fmt(mt[mk])]
                       for name, rid, mk in (("CTC", "ctc", "ctc"), ("ANFTSMC", "anftsmc", "anftsmc"),
                                             ("FTNSM", "ftnsm", "ftnsm"), ("FTNSM printed", "ftnsm_printed", "ftnsm"))]))
    L.append("")
    mat = {"FTNSM/CTC": mt["ftnsm"] / mt["ctc"], "ANFTSMC/CTC": mt["anftsmc"] / mt["ctc"],
           "FTNSM/ANFTSMC": mt["ftnsm"] / mt["anftsmc"]}
    rows = []
    for rd in READINGS:
        rat = timing_ratios(data["timing"]["walls"], READINGS[rd]["ftnsm"])
        for name, _, _ in TIMING_PAIRS:
            r = rat[name]
            rows.append([rd, name, fmt(r["median"], 3), f"{fmt(r['q1'], 3)}-{fmt(r['q3'], 3)}",
                         f"{fmt(r['min'], 3)}-{fmt(r['max'], 3)}", fmt(mat[name], 3)])
    L.append(md_table(["reading", "ratio", "median of the per-repeat ratios", "IQR", "min-max", "MATLAB"], rows))
    L.append(f"\nSimulated horizon here: {fmt(data['t_final'])} s (compiled kernel, compilation excluded). "
             f"Timings depend on the machine and its load (load average {fmt(about.get('load_average'), 3)} "
             "when the report was written).\n")
    L.append("## Metrics\n")
    L.append("Per-joint values (1, 2); e in rad, tau in N m, TV in N m/s, effort in N^2 m^2 s; "
             "'inf' = never settles; t_c = the time after which |e_i| <= 0.01 rad; HF = RMS of tau above "
             f"{fmt(data['cutoff'])} Hz, HF-d = the same without the 98-102 Hz band (the 100 Hz line of "
             "disturbance (26)). Every number is in metrics.json / metrics.csv.\n")
    for name, h, r in metrics_tables(data):
        L.append(f"### Metrics: {name.lower()}\n")
        L.append(md_table(h, r) + "\n")
    L.append("### Readings (case 1)\n")
    base = data["runs"]["ftnsm"]["metrics"]
    rws = []
    for rid, rr in data["runs"].items():
        if rr["scenario"] != "printed_readings" and rid != "ftnsm":
            continue
        m = rr["metrics"]
        if rr["spec"]["case"] != 1:
            continue
        ratio = "/".join(fmt(from_json_number(a) / from_json_number(b), 3) for a, b in zip(m["rms_error"], base["rms_error"]))
        rws.append([rid, rr["label"], m["status"], vec([from_json_number(x) for x in m["rms_error"]]), ratio,
                    vec([from_json_number(x) for x in m["hf_rms"]]), vec([from_json_number(x) for x in m["peak_tau"]])])
    L.append(md_table(["run", "reading", "status", "RMS e [rad]", "RMS / default FTNSM", "HF tau [N m]",
                     "peak tau [N m]"], rws) + "\n")
    L.append("## Bounds\n")
    th = bn["theorem1"]
    rm = bn["remark2"]
    L.append(md_table(["bound", "joint 1 [s]", "joint 2 [s]", "max [s]"], [
        ["Theorem 1 (15), T_sigma", fmt(th["per_joint"][0]), fmt(th["per_joint"][1]), fmt(th["overall"])],
        ["Remark 2 T_a (Huang-Jia)", fmt(rm["T_a_per_joint"][0]), fmt(rm["T_a_per_joint"][1]), fmt(rm["T_a"])],
        ["Remark 2 T_b as printed (alpha_2i)", fmt(rm["T_b_printed_per_joint"][0]),
         fmt(rm["T_b_printed_per_joint"][1]), fmt(rm["T_b_printed"])],
        ["Remark 2 T_b derived (alpha_1i)", fmt(rm["T_b_derived_per_joint"][0]),
         fmt(rm["T_b_derived_per_joint"][1]), fmt(rm["T_b_derived"])]]) + "\n")
    nrm = bn.get("theorem1_check_norm", "2")
    L.append("**Numerical check of Theorem 1.** The reduced sliding dynamics dz1/dt = -chi(z1)(a1 sig^Theta(z1) + "
             "a2 sig^(T3/T4)(z1)) are integrated (Dormand-Prince 5(4)) from ||z1(0)|| = 0.1 to 1e4 rad along "
             f"three directions; the table lists the time to ||z1|| <= 1e-6 rad, with ||.|| the "
             f"{'2-norm (as Theorem 1 is stated)' if nrm == '2' else 'max-norm'} of z1 "
             f"(`bounds.theorem1_check(norm=\"{nrm}\")`).\n")
    chk = bn["theorem1_check"]
    dirs = list(dict.fromkeys(tuple(r["direction"]) for r in chk))
    surfs = list(dict.fromkeys(r["surface"] for r in chk))
    starts = list(dict.fromkeys(r["start"] for r in chk))
    look = {(r["surface"], tuple(r["direction"]), r["start"]): r for r in chk}
    for su in surfs:
        hdr = [f"start s (z0 = s d), {su}"] + [f"d = ({', '.join(fmt(x, 3) for x in d)})" for d in dirs]
        rws = [[fmt(s)] + [fmt(look[(su, d, s)]["time"]) for d in dirs] for s in starts]
        rws.append(["bound"] + [fmt(look[(su, d, starts[0])]["bound"]) for d in dirs])
        L.append(md_table(hdr, rws) + "\n")
    n_in = sum(r["within"] for r in chk)
    L.append(f"{n_in} of {len(chk)} integrations reach the tolerance before their bound "
             "((15) for ftnsm, T_a for huang_jia, derived T_b for ni).\n")
    est = bn["settling_estimate"]
    L.append("**The paper's T ~ 21 s.** " + " ".join(est["assumptions"]) + "\n")
    L.append(md_table(["l_i", "varpi", "Pi1", "Pi2", "T_bar [s]", "T = T_bar + T_sigma [s]"],
                    [[fmt(r["l"]), fmt(r["varpi"]), fmt(r["Pi1"]), fmt(r["Pi2"]), fmt(r["T_bar"]), fmt(r["T"])]
                     for r in est["rows"]]) + "\n")
    lp = est.get("l_for_paper_T")
    L.append(f"Under these assumptions T runs from {fmt(est['T_min'])} s to {fmt(est['T_max'])} s with the free "
             f"constant l_i, so the printed formulas do not determine the paper's {fmt(PAPER_T)} s"
             + (f"; this reading gives {fmt(PAPER_T)} s for l_i = {fmt(lp)}, a value the paper does not state."
                if lp is not None else f"; no l_i gives {fmt(PAPER_T)} s.") + "\n")
    L.append("## Figures\n")
    figs = _figure_entries(figures)
    if figs:
        kinds = sorted({Path(f).suffix.lstrip(".") for e in figs for f in e["files"]})
        L.append("Every figure is drawn for a two-column journal page (7.2 in wide, text of at least 8 pt) "
                 f"and written as {', '.join(kinds)} (PNG at 300 dpi).\n")
    for e in figs:
        shown = next((f for f in e["files"] if f.endswith((".png", ".svg"))), None)
        others = ", ".join(f"[{Path(f).suffix.lstrip('.').upper()}]({f})" for f in e["files"] if f != shown)
        if shown:
            L.append(f"![{e['caption']}]({shown})\n")
        m = re.match(r"^(Fig\. \S+(?: \([^)]*\))?|[^.]+)\. (.+)$", e["caption"])   # "Fig. 4 (reading)." leads
        cap = f"**{m.group(1)}.** {m.group(2)}" if m else e["caption"]
        L.append(cap + (f" ({others})" if others else "") + "\n")
    return "\n".join(L) + "\n"


def _slug(text):
    """GitHub's heading anchor: lower case, punctuation dropped, spaces to hyphens."""
    t = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return t.replace(" ", "-")


def _inline(text):
    t = html.escape(text.replace("\\|", "|"), quote=False)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    t = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", lambda m: f"<a href='{html.escape(m.group(2))}'>{m.group(1)}</a>", t)
    return t


_VERDICT_CELL = re.compile(r"^\*\*(holds|partly|fails|borderline)\*\*(.*)$")

_CSS = (
    "body{font-family:system-ui,sans-serif;max-width:1200px;margin:1.5em auto;line-height:1.45;padding:0 1em;"
    "color:#1f2328}"
    "h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ddd}"
    ".table-wrap{max-width:100%;overflow-x:auto;margin:0.5em 0}"
    "table{border-collapse:collapse;font-size:0.85em}"
    "td,th{border:1px solid #bbb;padding:3px 6px;vertical-align:top}th{background:#eee;text-align:left}"
    "td.num{text-align:right;white-space:nowrap}td.id{white-space:nowrap;overflow-wrap:normal}"
    "td.verdict{font-weight:bold;white-space:nowrap;color:#fff}"
    + "".join(f"td.v-{k}{{background:{c}}}" for k, c in VERDICT_COLORS.items())
    + "details{border:1px solid #ddd;border-radius:4px;padding:0 0.8em;margin:0.6em 0}"
    "summary{cursor:pointer;font-weight:bold;padding:0.4em 0}"
    "figure{margin:1.2em 0}figure img{display:block;width:100%;height:auto;border:1px solid #ddd}"
    "figcaption{font-size:0.95em;margin-top:0.3em}"
    "code{background:#f3f3f3;overflow-wrap:anywhere}p,li,td{overflow-wrap:anywhere}"
    "@media (max-width:900px){body{padding:0 0.5em;margin:0.8em auto}table{font-size:0.8em}"
    "td,th{padding:2px 4px}}"
)

_OPEN_ON_HASH = ("<script>function openHash(){const e=location.hash&&document.getElementById("
                 "decodeURIComponent(location.hash.slice(1)));if(e){const d=e.closest('details');if(d)d.open=true;}}"
                 "window.addEventListener('hashchange',openHash);openHash();</script>")


def markdown_to_html(md, folder, title="fixedtime reproduction report", figures=None):
    """The small Markdown subset REPORT.md uses -> a standalone HTML page with the
    PNG / SVG figures inlined as base64. ``figures``: the entries of :func:`make_figures`
    ({name, width_in, min_text_pt}); each figure is shown at least at the width it was
    drawn for (7.2 in = 691 CSS px), so its text is never smaller than drawn. A
    ``<!-- details -->`` ... ``<!-- /details -->`` block becomes a collapsible
    ``<details>`` whose first heading is its summary; a cell ``**holds**`` (partly,
    fails, borderline) becomes a coloured verdict cell."""
    info = {}
    for e in figures or ():
        if isinstance(e, dict):
            for f in e.get("files", [e.get("name")]):
                info[f] = e
    # a wide table scrolls inside its own box (div.table-wrap), so the page itself never
    # runs past the window: REPORT.html fits a 1,280 px and an 800 px window alike
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
           "<meta name='viewport' content='width=device-width, initial-scale=1'>"
           f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"]
    lines = md.splitlines()
    i = 0
    in_list = None
    details = False
    want_summary = False
    pending_img = None
    while i < len(lines):
        ln = lines[i]
        if in_list and not (ln.startswith("* ") or re.match(r"^\d+\. ", ln)):
            out.append(f"</{in_list}>")
            in_list = None
        if ln.strip() == "<!-- details -->":
            out.append("<details>")
            details, want_summary = True, True
            i += 1
            continue
        if ln.strip() == "<!-- /details -->":
            if details:
                out.append("</details>")
            details = False
            i += 1
            continue
        if ln.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in re.split(r"(?<!\\)\|", lines[i].strip()[1:-1])])
                i += 1
            out.append("<div class='table-wrap'><table><tr>"
                       + "".join(f"<th>{_inline(c)}</th>" for c in rows[0]) + "</tr>")
            for r in rows[2:]:
                cells = []
                for c in r:
                    v = _VERDICT_CELL.match(c)
                    if v:
                        cells.append(f"<td class='verdict v-{v.group(1)}'>{v.group(1)}{_inline(v.group(2))}</td>")
                    elif re.fullmatch(r"[-+]?(\d[\d.]*(e[-+]?\d+)?|inf|n/a)( %)?", c):
                        cells.append(f"<td class='num'>{_inline(c)}</td>")
                    elif re.fullmatch(r"[a-z][a-z0-9_]*", c) and "_" in c:   # a run id: never broken
                        cells.append(f"<td class='id'>{_inline(c)}</td>")
                    else:
                        cells.append(f"<td>{_inline(c)}</td>")
                out.append("<tr>" + "".join(cells) + "</tr>")
            out.append("</table></div>")
            continue
        m = re.match(r"^(#+) (.*)", ln)
        img = re.match(r"^!\[(.*)\]\((.*)\)$", ln)
        if m:
            k = len(m.group(1))
            head = f"<h{k} id='{_slug(m.group(2))}'>{_inline(m.group(2))}</h{k}>"
            if want_summary:
                head = f"<summary id='{_slug(m.group(2))}'>{_inline(m.group(2))}</summary>"
                want_summary = False
            out.append(head)
        elif img:
            name = img.group(2)
            p = Path(folder) / name
            src = name
            if p.is_file():
                mime = "image/svg+xml" if name.endswith(".svg") else "image/png"
                src = f"data:{mime};base64," + base64.b64encode(p.read_bytes()).decode("ascii")
            e = info.get(name, {})
            attrs = ""
            if e.get("width_in"):
                px = round(96 * e["width_in"])
                attrs = (f" data-width-in='{e['width_in']:g}' data-min-text-pt='{e['min_text_pt']:.2f}'"
                         f" style='min-width:min({px}px,100%);max-width:{round(1.35 * px)}px'")
            pending_img = f"<img alt='{html.escape(img.group(1), quote=True)}' src='{src}'{attrs}>"
        elif pending_img is not None and ln.strip():
            out.append(f"<figure>{pending_img}<figcaption>{_inline(ln)}</figcaption></figure>")
            pending_img = None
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
    if pending_img is not None:
        out.append(f"<figure>{pending_img}</figure>")
    if in_list:
        out.append(f"</{in_list}>")
    if details:
        out.append("</details>")
    out.append(_OPEN_ON_HASH + "</body></html>")
    return "\n".join(out) + "\n"


def write_report(data, figures, out, elapsed=None, about=None):
    out = Path(out)
    md = markdown(data, figures, elapsed, about=about)
    write_text(out / "REPORT.md", md)
    write_text(out / "REPORT.html", markdown_to_html(md, out, figures=_figure_entries(figures)))
    return out / "REPORT.md", out / "REPORT.html"


# ---- figures ------------------------------------------------------------------------------
def make_figures(runs, data, out, progress=None, formats=None):
    """Write every figure in each of ``formats`` (default png, pdf); returns one entry per
    figure: {name (the first file), files, caption, width_in, min_text_pt}."""
    from ... import plotting as P

    progress = progress or (lambda msg: None)
    formats = parse_formats(formats)
    out = Path(out)
    R = {k: v["result"] for k, v in runs.items()}
    figs = []

    def save(name, figax, caption):
        fig = figax[0]
        width = float(fig.get_size_inches()[0])
        small = P.smallest_text(fig)
        paths = save_figures(fig, out / name, formats=formats)
        figs.append({"name": paths[0].name, "files": [p.name for p in paths], "caption": caption,
                     "width_in": width, "min_text_pt": small})
        progress(f"  figure {Path(name).stem} ({', '.join(formats)})")

    for rd, suffix, tag in (("default", "", "default reading"), ("printed", "_printed", "printed reading")):
        rs = READINGS[rd]
        trio = [("CTC", R[rs["ctc"]]), ("ANFTSMC", R[rs["anftsmc"]]),
                ("FTNSM" if rd == "default" else "FTNSM printed", R[rs["ftnsm"]])]
        save(f"fig04_tracking{suffix}", P.plot_tracking(trio, f"Fig. 4 ({tag})"),
             f"Fig. 4 ({tag}). Position tracking on case 1: q_i(t) of CTC, ANFTSMC and the adaptive FTNSM "
             "against the reference (dashed black); right: the first 3 s.")
        save(f"fig05_errors{suffix}", P.plot_errors(trio, f"Fig. 5 ({tag})"),
             f"Fig. 5 ({tag}). Tracking errors on case 1: e_i(t) (left) and |e_i(t)| on a log scale (right).")
        if rd == "default":
            for fig_no, rid, name in (("6", "ctc", "CTC"), ("7", "anftsmc", "ANFTSMC")):
                z = P.paper.largest_step_window(R[rid])
                save(f"fig0{fig_no}_control_{rid}", P.plot_control(R[rid], f"Fig. {fig_no}", label=name),
                     f"Fig. {fig_no}. Control input of {name}: tau_i(t) over the whole run (symmetric-log axis "
                     f"where the start dwarfs the rest, so the full range shows) and, right, "
                     f"{z[0]:.3g}-{z[1]:.3g} s around its largest one-step change after the first second (grey band).")
        z = P.paper.largest_step_window(R[rs["ftnsm"]])
        save(f"fig08_control_ftnsm{suffix}",
             P.plot_control(R[rs["ftnsm"]], f"Fig. 8 ({tag})", label="FTNSM" if rd == "default" else "FTNSM printed"),
             f"Fig. 8 ({tag}). Control input of the adaptive FTNSM: the whole run and, right, "
             f"{z[0]:.3g}-{z[1]:.3g} s around its largest one-step change after the first second (grey band).")
        cases = [(f"case {k + 1}: q(0) = {list(paper.CASES[k + 1])} rad", R[c]) for k, c in enumerate(rs["cases"])]
        save(f"fig09_tracking_cases{suffix}", P.plot_tracking(cases, f"Fig. 9 ({tag})"),
             f"Fig. 9 ({tag}). FTNSM position tracking from the three Table 1 initial states.")
        save(f"fig10_errors_cases{suffix}", P.plot_errors(cases, f"Fig. 10 ({tag})", separate=True),
             f"Fig. 10 ({tag}). FTNSM tracking errors |e_i(t)| for the Table 1 cases, one column per case "
             "on a shared log scale.")
    bad = R["anftsmc_printed"]
    save("fig07_anftsmc_printed_divergence",
         P.plot_errors([("ANFTSMC, sign_convention=printed", bad), ("ANFTSMC, standard", R["anftsmc"])],
                       "ANFTSMC as printed"),
         f"ANFTSMC with its printed sign convention is positive feedback: it stops at t = {bad.t_stop:.3g} s "
         f"({bad.status}); the standard signs for comparison.")
    variants = [("FTNSM", R["ftnsm"]), ("j_coeff=printed", R["ftnsm_jprinted"]),
                ("uv=printed", R["ftnsm_uvprinted"]), ("second_exponent=phi", R["ftnsm_phi"]),
                ("surface=huang_jia", R["ftnsm_huang_jia"]), ("surface=ni", R["ftnsm_ni"])]
    save("readings_errors", P.plot_errors(variants, "Readings"),
         "FTNSM tracking errors on case 1 under each reading of docs/paper-notes.md (FTNSM: the default).")
    save("theorem1_check",
         P.plot_bounds_check([r for r in data["bounds"]["theorem1_check"] if r["direction"] == [1.0, 1.0]],
                             "Theorem 1"),
         "Theorem 1: time of the reduced sliding dynamics from z1(0) = s (1, 1) to ||z1|| <= 1e-6 rad against "
         "the bound of each sliding variable.")
    return figs


def write(data, out_dir, *, elapsed=None, figures=True, progress=None, formats=None, _t_start=None):
    """Write everything of one reproduction (:class:`~.study.ReproduceData`)
    into ``out_dir``: metrics.json, metrics.csv, bounds.json, the figures in each of
    ``formats`` ("png", "pdf", "svg"; default png and pdf), REPORT.md and REPORT.html.
    Returns the paths written."""
    say = progress or (lambda msg: None)
    formats = parse_formats(formats)
    out = Path(out_dir)
    settings = getattr(data, "settings", None)
    settings = asdict(settings) if is_dataclass(settings) else settings
    with writing_folder(out, settings=settings, command="fixedtime reproduce") as files:
        write_metrics(data.metrics, out)
        files += [out / "metrics.json", out / "metrics.csv", out / "bounds.json"]
        figs = []
        if figures:
            say("[3/4] figures")
            figs = make_figures(data.runs, data.metrics, out, say, formats=formats)
            files += [out / f for e in figs for f in e["files"]]
        say("[4/4] report")
        if elapsed is None and _t_start is not None:
            import time

            elapsed = time.perf_counter() - _t_start
        md, ht = write_report(data.metrics, figs, out, elapsed)
        files += [md, ht]
    data.files = list(files)
    return list(files)
