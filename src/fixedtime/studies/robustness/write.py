"""Writing the robustness study: ROBUSTNESS.md, rows.csv and one figure per factor."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict, is_dataclass
from pathlib import Path


from ..._report import fmt, md_table, save_figures, write_text, writing_folder
from .study import DEGRADE_FACTOR, FACTORS, HF_CUTOFF, REDUCERS, RMS_FAIL, VARIANTS, SweepConfig
from .verdicts import _first, _range, aggregate, baseline, curves, thresholds, tolerated_range

METRICS = (("rms", "RMS error [rad]"), ("peak", "peak |tau| [N m]"), ("tv", "TV of tau [N m/s]"),
           ("hf", f"RMS of tau > {HF_CUTOFF:g} Hz [N m]"))
CSV_FIELDS = ("factor", "series", "value", "variant", "seed", "status", "t_stop", "rms", "rms_joints",
              "peak", "tv", "hf")


def _fmt(v):
    return fmt(v, 3, none="—", nan="fail", inf="fail", neg_inf="fail")


def inertia_repairs(cfg) -> list:
    """The robot's repaired link inertias (``--inertia balance|from-geometry``), one line each;
    [] on the paper's arm or when nothing was repaired."""
    if getattr(cfg, "robot", None) is None:
        return []
    from ...plants.pinocchio import PinocchioRobot

    return [str(r) for r in PinocchioRobot(cfg.robot, inertia=getattr(cfg, "inertia", "check")).inertia_repairs]


def summarize(rows, cfg: SweepConfig, wall_time: float | None = None, command: str = "fixedtime robustness") -> str:
    """Markdown summary (ROBUSTNESS.md) computed from ``rows``."""
    variants = [v[0] for v in VARIANTS]
    L = []
    robot = getattr(cfg, "robot", None)
    L.append("# Robustness of CTC, ANFTSMC and FTNSM on "
             + ("the paper's case 1\n" if robot is None else f"the robot {robot}\n"))
    setup_text = ("paper Section 4 (true plant 1.2 x nominal, disturbance (26), reference (27)), "
                  f"Table 1 case {cfg.case}" if robot is None else
                  f"robot {robot} (URDF plant, model masses and inertias 10 % low, per-joint disturbance, "
                  "0.2 rad sinusoid around home; robust gains scaled by kappa)")
    repaired = inertia_repairs(cfg)
    if repaired:
        setup_text += (f"; URDF link inertias repaired at load (inertia={cfg.inertia!r}): "
                       + "; ".join(repaired))
    L.append(f"Produced by `{command}`"
             + (f" in {wall_time:.0f} s" if wall_time is not None else "") + ". "
             f"Setup: {setup_text}, RK4 dt = {cfg.dt:g} s, horizon {cfg.t_final:g} s; metrics over "
             f"t in [{cfg.window[0]:g}, {cfg.window[1]:g}] s. Noise levels use {cfg.seeds} seeds "
             f"(medians shown).\n")
    L.append("Metrics (definitions: docs/paper-notes.md, `fixedtime.metrics`): **RMS** = norm over the joints "
             "of the per-joint RMS tracking error [rad]; **peak** = max over the joints of max |tau_i| over the run "
             "[N m]; **TV** = total variation of tau_i per second over the window, max over the joints [N m/s]; "
             f"**HF** = RMS of tau_i above {HF_CUTOFF:g} Hz over the window (straight line removed, Hann "
             "window), norm over the joints [N m]. Reducers over joints: "
             + ", ".join(f"{k} {v}" for k, v in REDUCERS.items()) + ".\n")
    L.append(f"A variant is **degraded** at a level where its RMS exceeds {DEGRADE_FACTOR:g} x its own "
             f"baseline RMS, and **fails** where a run ends with status diverged/non-finite or its RMS "
             f"exceeds {RMS_FAIL:g} rad. Levels are walked from the mildest to the harshest.\n")
    L.append("## Baseline (paper setup, no perturbation)\n")
    base = [baseline(rows, v) for v in variants]
    L.append(md_table(["variant", "status", "RMS [rad]", "peak [N m]", "TV [N m/s]", "HF [N m]"],
                      [[v, b["status"], f"{b['rms']:.3g}", f"{b['peak']:.3g}", f"{b['tv']:.3g}", f"{b['hf']:.3g}"]
                       for v, b in zip(variants, base)]))
    L.append("")
    for key in cfg.factors:
        fac = FACTORS[key]
        L.append(f"## {key}: {fac.label}\n")
        if fac.note:
            L.append(fac.note + ".\n")
        for series in fac.series:
            present = [r for r in rows if r["factor"] == key and r["series"] == series]
            if not present:
                continue
            if series:
                L.append(f"### {series}\n")
            vals = sorted({r["value"] for r in present})
            agg = [(v, *aggregate(rows, key, series, v)) for v in variants]
            agg = [(v, x, m) for v, x, m in agg if x.size]
            table = [[f"{v} RMS"] + [_fmt(r) for r in m["rms"]] for v, x, m in agg]
            table += [[f"{v} peak/TV"] + [f"{p:.3g}/{t:.3g}" for p, t in zip(m["peak"], m["tv"])] for v, x, m in agg]
            L.append(md_table(["variant"] + [f"{v:g}" for v in vals], table))
            L.append("")
            L.extend(_verdict(rows, key, series, variants))
            L.append("")
    return "\n".join(L) + "\n"


def _verdict(rows, key, series, variants):
    fac = FACTORS[key]
    out = []
    if fac.harder == "both":
        for v in variants:
            if not any(r["factor"] == key and r["series"] == series and r["variant"] == v for r in rows):
                continue
            within = tolerated_range(rows, key, series, v, lambda b: DEGRADE_FACTOR * b)
            alive = tolerated_range(rows, key, series, v, lambda b: RMS_FAIL)
            out.append(f"- {v}: within {DEGRADE_FACTOR:g} x baseline RMS for scale in "
                       f"{_range(within)}; not failed for scale in {_range(alive)}.")
        return out
    res = {}
    for v in variants:
        if not any(r["factor"] == key and r["series"] == series and r["variant"] == v for r in rows):
            continue
        res[v] = thresholds(rows, key, series, v)
    for v, (deg, fail, why) in res.items():
        d = "never degraded" if deg is None else f"degraded from {deg:g} {fac.unit}"
        f = "never fails" if fail is None else f"fails from {fail:g} {fac.unit} ({why})"
        out.append(f"- {v}: {d}; {f}.")
    first = _first(res, fac.harder)
    if first and len(first.split(", ")) == len(res) > 1:
        out.append("- Degrades first: no difference, every variant degrades at the same level.")
    elif first:
        out.append(f"- Degrades first: **{first}**.")
    return out


def write_rows(path, rows):
    """rows.csv: one line per run."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        r = dict(r)
        r["rms_joints"] = json.dumps(r["rms_joints"])
        w.writerow(r)
    write_text(path, buf.getvalue())
    return path


def plot_factor(rows, key, path, formats=None):
    """Write the figure of one factor (:func:`fixedtime.plotting.plot_factor`) to ``path``
    (its suffix replaced) in each of ``formats``; returns the paths."""
    from ...plotting import plot_factor as _plot

    base = {label: baseline(rows, label) for label, *_ in VARIANTS}
    fig, _ = _plot(FACTORS[key], curves(rows, key), base, METRICS, RMS_FAIL)
    return save_figures(fig, path, formats=formats)


def write(data, out_dir, *, command="fixedtime robustness", progress=None, formats=None):
    """Write rows.csv, robustness_<factor>.png / .pdf (``formats``) and ROBUSTNESS.md into ``out_dir``;
    returns the paths written."""
    say = progress or (lambda msg: None)
    out = Path(out_dir)
    rows, cfg = data.rows, data.settings
    settings = asdict(cfg) if is_dataclass(cfg) else cfg
    repaired = inertia_repairs(cfg)
    if repaired:  # the manifest says which links of the robot file were changed
        settings = dict(settings, inertia_repairs=repaired)
    with writing_folder(out, settings=settings, command=command) as files:
        files.append(write_rows(out / "rows.csv", rows))
        figs = []
        for key in cfg.factors:
            paths = plot_factor(rows, key, out / f"robustness_{key}", formats=formats)
            figs += paths
            files += paths
            say("figure " + ", ".join(str(p) for p in paths))
        md = summarize(rows, cfg, wall_time=data.wall_time, command=command)
        md += "\n## Files\n\n" + "\n".join(f"- `{Path(f).name}`" for f in figs) + "\n- `rows.csv`: one row per run\n"
        write_text(out / "ROBUSTNESS.md", md)
        files.append(out / "ROBUSTNESS.md")
    return list(files)
