"""The implicit against the explicit discretisation of the sampled FTNSM on the paper's cases.

Runs the paper's FTNSM (default gains and readings) on Table 1 case 1 and 2 with a
1 ms sampled controller (``hold="zoh"``, control period = step = 1 ms) and 30 s
horizon, once with ``discretization="explicit"`` and once with ``"implicit"``, and
prints per joint:

* the steady error: RMS of q - q_ref over [5, 30] s;
* the chattering, as the reproduce study's claim 2 rule measures it: the RMS of tau
  above 20 Hz over [5, 30] s with the 98-102 Hz line of disturbance (26) left out
  (``fixedtime.metrics.high_frequency_rms``), its ratio to the CTC baseline (the rule's
  threshold is 2), and the ratio of the largest one-step |d tau| at 0.5 ms to that
  at 1 ms (threshold 0.75: a continuous torque gives about 0.5, a jump about 1);
* the total variation rate of tau over [5, 30] s [N m / s];
* the peak |tau| over the whole run, transient included;
* the adaptive estimates h1_hat, h2_hat at the end.

A second table probes large initial errors: starts at the reference plus R (1, -0.5)/||(1, -0.5)||
for a few radii R [rad], 2 s runs at the same 1 ms sampling, status, the final error and the
peak torque of each discretisation (a probe along one direction, not a certified radius).

    python benchmarks/implicit_vs_explicit.py            # cases 1 and 2, 30 s, radii 1..100 rad
    python benchmarks/implicit_vs_explicit.py --cases 1 --t-final 10 --radii 1,10 --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import fixedtime as ft
from fixedtime import metrics as M
from fixedtime.controllers.factory import make_controller
from fixedtime.paper import paper_case
from fixedtime.studies.reproduce.claims import chatter_numbers

WINDOW = (5.0, 30.0)
BAND = ((98.0, 102.0),)


def _run(setup, controller, dt, t_final):
    return ft.simulate(setup.plant, controller, setup.reference, q0=setup.q0, dq0=setup.dq0,
                       disturbance=setup.disturbance, t_final=t_final, dt=dt, hold="zoh")


def compare(case, t_final=30.0, dt=1e-3):
    """{discretization: {metric: per-joint list}} for one Table 1 case."""
    S = paper_case(case)
    window = (min(WINDOW[0], t_final / 6.0), min(WINDOW[1], t_final))
    ctc = _run(S, make_controller("ctc", S.model, {}), dt, t_final)
    out = {}
    for disc in ("explicit", "implicit"):
        c = make_controller("ftnsm", S.model, {"discretization": disc})
        r = _run(S, c, dt, t_final)
        half = _run(S, c, dt / 2, t_final)
        ch = chatter_numbers(r, half, ctc, window[0], window)
        out[disc] = {
            "status": r.status,
            "rms_error": M.rms_error(r, window=window).tolist(),
            "hf_rms": M.high_frequency_rms(r, window=window, exclude=BAND).tolist(),
            "hf_ratio_ctc": ch["hf_ratio"],
            "step_ratio": ch["step_ratio"],
            "tv_rate": M.total_variation_rate(r, window=window).tolist(),
            "peak_torque": M.peak_torque(r).tolist(),
            "h_end": r.controller_state[-1].tolist(),
            "wall": r.wall_time,
        }
    return out


def large_starts(radii, t_final=2.0, dt=1e-3, direction=(1.0, -0.5)):
    """[(R, discretization, status, final max |e|, peak |tau|)] from q_ref(0) + R d."""
    S = paper_case(1)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    rows = []
    for R in radii:
        for disc in ("explicit", "implicit"):
            c = make_controller("ftnsm", S.model, {"discretization": disc})
            r = ft.simulate(S.plant, c, S.reference, q0=S.reference(0.0)[0] + R * d, disturbance=S.disturbance,
                            t_final=t_final, dt=dt, hold="zoh")
            rows.append({"radius": R, "discretization": disc, "status": r.status, "t_stop": r.t_stop,
                         "final_error": float(np.abs(r.error[-1]).max()), "peak_torque": float(np.abs(r.tau).max())})
    return rows


def radius_table(rows):
    lines = ["| R [rad] | explicit | implicit |", "| --- | --- | --- |"]
    for k in range(0, len(rows), 2):
        cells = []
        for r in rows[k:k + 2]:
            end = f"max abs(e(2 s)) {r['final_error']:.2g} rad" if r["status"] == "ok" else \
                f"at {r['t_stop']:.3g} s"
            cells.append(f"{r['status']}, {end}, peak abs(tau) {r['peak_torque']:.2g} N m")
        lines.append(f"| {rows[k]['radius']:g} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def table(results):
    def v(x):
        return ", ".join(f"{a:.3g}" for a in x)

    rows = [("steady RMS error [5, 30] s [rad]", "rms_error"), ("HF RMS of tau > 20 Hz [N m]", "hf_rms"),
            ("HF RMS / CTC (rule < 2)", "hf_ratio_ctc"), ("step ratio dt/2 : dt (rule < 0.75)", "step_ratio"),
            ("TV rate of tau [N m/s]", "tv_rate"), ("peak |tau| [N m]", "peak_torque"),
            ("h1_hat, h2_hat at the end", "h_end")]
    lines = []
    for case, res in results.items():
        lines.append(f"case {case}: explicit {res['explicit']['status']}, implicit {res['implicit']['status']}")
        lines.append("| quantity (joint 1, joint 2) | explicit | implicit |")
        lines.append("| --- | --- | --- |")
        for label, key in rows:
            lines.append(f"| {label} | {v(res['explicit'][key])} | {v(res['implicit'][key])} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="1,2", help="Table 1 cases, comma separated (default 1,2)")
    p.add_argument("--t-final", type=float, default=30.0, help="horizon [s] (default 30)")
    p.add_argument("--radii", default="1,2,3,5,10,20,50,100",
                   help="initial-error radii [rad] of the large-start probe, comma separated ('' for none)")
    p.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    a = p.parse_args(argv)
    try:
        cases = [int(c) for c in a.cases.split(",") if c]
        radii = [float(r) for r in a.radii.split(",") if r]
    except ValueError:
        p.error(f"--cases and --radii must be numbers separated by commas, got {a.cases!r}, {a.radii!r}")
    if not a.t_final > 0:
        p.error(f"--t-final must be > 0, got {a.t_final}")
    results = {c: compare(c, a.t_final) for c in cases}
    print(table(results))
    rows = large_starts(radii)
    if rows:
        print("large starts, 2 s at 1 ms (zoh):")
        print(radius_table(rows))
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump({"cases": results, "large_starts": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
