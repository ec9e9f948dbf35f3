"""Paper versus tuned gains: the comparison (data), its verdicts and its files
(comparison.md, comparison.json, comparison.png, SUMMARY.md)."""

from __future__ import annotations

import json
import math

import numpy as np

from ... import paper
from ..._io import input_path, write_text, writing_folder
from ..._report import fmt, md_table, save_figures
from ..._validate import integer
from ...controllers.gains_file import read_gains_toml
from ...controllers.registry import tunable_names
from .objective import (REDUCERS, Ensemble, ObjectiveSpec, build_controller, evaluate, heldout_ensemble,
                        objective_ensemble)
from .study import _print

#: Two tuned controllers whose errors differ by less than this factor are called "on par" in SUMMARY.md:
#: the objective and held-out ensembles (same distribution, other seeds) already differ by ~2-30 %.
#: the paper's proposed controller: the verdict compares its tuned gains with the others'
PROPOSED = "ftnsm"
ON_PAR = 1.25


def _case1(controller, gains, limits):
    """Paper case 1 for 30 s: (metrics dict, trajectory Result)."""
    from ...simulate import simulate

    setup = paper.paper_case(1)
    ctrl = build_controller(controller, gains)
    res = simulate(setup.plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0, t_final=paper.T_FINAL,
                   dt=paper.DT, disturbance=setup.disturbance)
    ens = Ensemble(q0=setup.q0[None].copy(), plant_params=setup.plant.kernel_spec()[1][None].copy(), seed=-1)
    ev = evaluate(controller, gains, ens, t_final=paper.T_FINAL, dt=paper.DT, window=(5.0, paper.T_FINAL),
                  limits=limits)
    return ev, res


def compare(out, *, heldout_size: int = 32, heldout_seed_: int | None = None, progress=_print,
            formats=None) -> dict:
    """Paper vs tuned gains for every ``best_gains_<c>.toml`` in ``out``; writes
    ``comparison.md``, ``comparison.json``, ``comparison.png`` and ``SUMMARY.md``."""
    out = input_path(out, "tuning folder")
    heldout_size = integer("heldout_size (held-out runs)", heldout_size, minimum=1)
    if not out.is_dir():
        raise FileNotFoundError(f"tuning folder {str(out)!r} does not exist")
    found = [c for c in tunable_names() if (out / f"best_gains_{c}.toml").is_file() and (out / f"study_{c}.json").is_file()]
    if not found:
        raise FileNotFoundError(f"no best_gains_<controller>.toml with its study_<controller>.json in {str(out)!r}; "
                                "run fixedtime tune first")
    metas = {c: json.loads((out / f"study_{c}.json").read_text()) for c in found}
    specs = {c: ObjectiveSpec.from_dict(m["objective"]) for c, m in metas.items()}
    spec = specs[found[0]]
    unfair = [c for c in found if specs[c] != spec]
    if unfair:
        raise ValueError(f"studies in {str(out)!r} used different objectives ({', '.join(unfair)} differ from "
                         f"{found[0]}); a fair comparison needs the same ensemble, horizon and limits")
    held = heldout_ensemble(spec, heldout_size, heldout_seed_)
    rows = {}
    for c in found:
        tuned = read_gains_toml(out / f"best_gains_{c}.toml", c)[1]
        for label, g in (("paper", {}), ("tuned", tuned)):
            if progress:
                progress(f"[compare] {c} {label}: case 1 and held-out ensemble ({held.size} runs, seed {held.seed})")
            e1, res = _case1(c, g, spec.limits)
            eh = evaluate(c, g, held, t_final=spec.t_final, dt=spec.dt, window=spec.window, limits=spec.limits)
            eo = evaluate(c, g, objective_ensemble(spec), t_final=spec.t_final, dt=spec.dt, window=spec.window,
                          limits=spec.limits)
            rows[(c, label)] = dict(case1=e1, heldout=eh, objective=eo, result=res, gains=g)
    table = _comparison_table(rows, found, spec, held)
    data = {f"{c}/{label}": {
        "gains": r["gains"],
        "case1": {"rms": r["case1"].worst_rms, "peak": float(r["case1"].peak[0]), "tv": float(r["case1"].tv[0]),
                  "feasible": r["case1"].feasible, "status": str(r["case1"].status[0])},
        "heldout": {"worst_rms": r["heldout"].worst_rms, "median_rms": r["heldout"].median_rms,
                    "peak": float(np.max(r["heldout"].peak)), "tv": float(np.max(r["heldout"].tv)),
                    "feasible": r["heldout"].feasible, "violations": r["heldout"].violations(spec.limits)},
        "objective": {"score": r["objective"].score, "feasible": r["objective"].feasible}}
        for (c, label), r in rows.items()}
    data["_settings"] = {"objective": spec.as_dict(), "heldout_seed": held.seed, "heldout_size": held.size,
                         "n_trials": {c: metas[c]["n_complete"] for c in found}}
    from ...plotting import plot_comparison

    with writing_folder(out, settings=data["_settings"], command="fixedtime tune --compare"):
        write_text(out / "comparison.json", json.dumps(data, indent=2, default=float) + "\n")
        write_text(out / "comparison.md", table)
        fig, _ = plot_comparison(rows, found, spec)
        save_figures(fig, out / "comparison", formats=formats)
        summary = _summary(rows, found, spec, held, metas, table)
        write_text(out / "SUMMARY.md", summary)
    return data


def _fmt(x, f="{:.3e}"):
    """SUMMARY.md's numbers: "{:.3e}" or "{:.1f}"; "inf" for a non-finite value."""
    digits, spec = (1, "f") if f == "{:.1f}" else (3, "e")
    return fmt(x, digits, spec=spec, nan="inf", inf="inf", neg_inf="inf")


def _comparison_table(rows, found, spec, held):
    lim = spec.limits
    header = ["controller", "gains", "case 1 RMS [rad]", "case 1 peak tau [N m]", "case 1 TV [N m/s]",
              "case 1 within limits", "held-out worst RMS [rad]", "held-out median RMS [rad]",
              "held-out max peak [N m]", "held-out max TV [N m/s]", "held-out runs breaking limits/failing"]
    table = []
    for c in found:
        for label in ("paper", "tuned"):
            r = rows[(c, label)]
            e1, eh = r["case1"], r["heldout"]
            v = eh.violations(lim)
            nbad = int(np.sum((eh.status != "ok") | (eh.peak > lim.peak_torque) | (eh.tv > lim.chattering)))
            table.append([c, label, _fmt(e1.worst_rms), _fmt(float(e1.peak[0]), "{:.1f}"),
                          _fmt(float(e1.tv[0]), "{:.1f}"), "yes" if e1.feasible else "no", _fmt(eh.worst_rms),
                          _fmt(eh.median_rms), _fmt(float(np.max(eh.peak)), "{:.1f}"),
                          _fmt(float(np.max(eh.tv)), "{:.1f}"),
                          f"{nbad}/{eh.size} (fail {v['failed']}, peak {v['peak_torque']}, TV {v['chattering']})"])
    reducers = ", ".join(f"{k} {v}" for k, v in REDUCERS.items())
    note = (f"\nRMS = sqrt(rms_1^2 + rms_2^2) of e = q - q_d (norm over the joints); peak |tau| and TV: max over "
            f"the joints (reducers: {reducers}). Case 1: Table 1 case 1, paper true plant, 30 s at 1 ms, "
            f"window [5, 30] s. Held-out: {held.size} runs drawn with seed {held.seed} (objective: "
            f"{spec.ensemble_size} runs, seed {spec.seed}), {spec.t_final:g} s at dt={spec.dt:g} s, window "
            f"[{spec.transient:g}, {spec.t_final:g}] s. Limits: peak |tau_i| <= {lim.peak_torque:g} N m, "
            f"TV(tau_i)/s <= {lim.chattering:g} N m/s.\n")
    return md_table(header, table) + "\n" + note


def _summary(rows, found, spec, held, metas, table):
    lim = spec.limits
    L = ["# Gain tuning: summary", ""]
    L.append(f"Every controller was tuned by the same objective: worst-case RMS tracking error over a seeded "
             f"ensemble of {spec.ensemble_size} runs (seed {spec.seed}; Table 1 initial states +- {spec.q0_spread:g} rad, "
             f"true m1, m2, J1, J2 = nominal x U(1.2 +- {spec.param_spread:g}), disturbance (26), "
             f"{spec.t_final:g} s at {spec.dt:g} s, window [{spec.transient:g}, {spec.t_final:g}] s), under the same "
             f"limits: peak |tau_i| <= {lim.peak_torque:g} N m and torque total variation <= {lim.chattering:g} N m/s.")
    L.append("")
    L.append("Trials per study: " + ", ".join(f"{c} {metas[c]['n_complete']}" for c in found) + ".")
    L.append("")
    L.append("## Verdict")
    L.append("")

    def tuned(c, key):
        return rows[(c, "tuned")][key]

    if PROPOSED in found and len(found) > 1:
        f_h = tuned(PROPOSED, "heldout")
        f_1 = tuned(PROPOSED, "case1")
        for c in found:
            if c == PROPOSED:
                continue
            o_h, o_1 = tuned(c, "heldout"), tuned(c, "case1")
            for what, a, b in (("held-out ensemble (worst-case RMS)", f_h, o_h), ("paper case 1 (RMS)", f_1, o_1)):
                if not a.feasible and b.feasible:
                    L.append(f"- On the {what}, tuned FTNSM breaks a limit while tuned {c.upper()} does not: "
                             f"FTNSM does **not** beat {c.upper()} ({a.worst_rms:.3e} vs {b.worst_rms:.3e} rad).")
                    continue
                if a.feasible and not b.feasible:
                    if a.worst_rms <= b.worst_rms:
                        how = f"{b.worst_rms / a.worst_rms:.3g}x lower error"
                    else:  # the other's lower error is bought by breaking the limit
                        how = (f"FTNSM's error is {a.worst_rms / b.worst_rms:.3g}x {c.upper()}'s, which gets its lower "
                               "error only by breaking the limit")
                    L.append(f"- On the {what}, tuned {c.upper()} breaks a limit while tuned FTNSM does not: "
                             f"FTNSM beats {c.upper()} within the limits ({a.worst_rms:.3e} vs {b.worst_rms:.3e} rad, "
                             f"{how}).")
                    continue
                ra, rb = a.worst_rms, b.worst_rms
                if 1.0 / ON_PAR < rb / ra < ON_PAR:
                    L.append(f"- On the {what}, tuned FTNSM and tuned {c.upper()} are **on par**: {ra:.3e} vs "
                             f"{rb:.3e} rad (ratio {rb / ra:.2f}, within {ON_PAR:g}x either way).")
                elif ra < rb:
                    L.append(f"- On the {what}, tuned FTNSM **beats** tuned {c.upper()}: {ra:.3e} vs {rb:.3e} rad, "
                             f"{rb / ra:.2f}x lower error.")
                else:
                    L.append(f"- On the {what}, tuned FTNSM does **not** beat tuned {c.upper()}: {ra:.3e} vs "
                             f"{rb:.3e} rad ({c.upper()} is {ra / rb:.2f}x lower).")
        L.append("")
    L.append("Tuning versus the paper's gains (held-out worst-case RMS):")
    L.append("")
    def nbad(e):
        return int(np.sum((e.status != "ok") | (e.peak > lim.peak_torque) | (e.tv > lim.chattering)))

    for c in found:
        p, t = rows[(c, "paper")]["heldout"], tuned(c, "heldout")
        ratio = p.worst_rms / t.worst_rms if math.isfinite(p.worst_rms) and t.worst_rms > 0 else float("nan")
        L.append(f"- {c}: paper {_fmt(p.worst_rms)} (runs breaking a limit: {nbad(p)}/{p.size}) -> tuned "
                 f"{_fmt(t.worst_rms)} ({nbad(t)}/{t.size}); error ratio paper/tuned {ratio:.3g}.")
    L.append("")
    L.append("## Table")
    L.append("")
    L.append(table)
    L.append("Figures: comparison.png, history_<controller>.png. Numbers: comparison.json.")
    return "\n".join(L) + "\n"


