"""``fixedtime robustness``: sweeps of saturation, noise, sampling and model error."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .._io import atomic_path, ensure_writable_dir, write_text
from .. import robustness as R

COLORS = {"CTC": "tab:blue", "ANFTSMC": "tab:orange", "FTNSM": "tab:green", "FTNSM printed": "tab:red"}
METRICS = (("rms", "RMS error [rad]"), ("peak", "peak |tau| [N m]"), ("tv", "TV of tau [N m/s]"),
           ("hf", f"RMS of tau > {R.HF_CUTOFF:g} Hz [N m]"))
CSV_FIELDS = ("factor", "series", "value", "variant", "seed", "status", "t_stop", "rms", "rms_joints",
              "peak", "tv", "hf")


def register(sub):
    p = sub.add_parser(
        "robustness", help="sweep torque limit, noise, control period and model error; write figures + ROBUSTNESS.md",
        description="On the paper's case 1, sweep one factor at a time (torque limit with and without "
                    "anti-windup, measurement noise on q and dq, encoder quantisation, control period with "
                    "and without a one-period delay, true-plant parameter scaling) for CTC, ANFTSMC, FTNSM "
                    "and FTNSM with j_coeff=printed; write one figure per factor (RMS error, peak torque, "
                    "chattering), rows.csv and a Markdown summary ROBUSTNESS.md.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("robustness"), help="output folder")
    p.add_argument("--quick", action="store_true", help="short horizon and few levels (seconds; for tests)")
    p.add_argument("--factor", action="append", choices=tuple(R.FACTORS), default=None,
                   help="run only this factor (repeatable); default: all")
    p.add_argument("--seeds", type=int, default=None, help="noise seeds per level (default 3, quick 2)")
    p.set_defaults(func=run)
    return p


def _say(msg):
    print(f"[robustness] {msg}", flush=True)


def run(args):
    out = ensure_writable_dir(args.out)  # fail before computing anything
    cfg = R.SweepConfig.quick() if args.quick else R.SweepConfig()
    changes = {}
    if args.factor:
        changes["factors"] = tuple(dict.fromkeys(args.factor))
    if args.seeds is not None:
        if args.seeds < 1:
            raise ValueError(f"--seeds must be a positive integer, got {args.seeds}")
        changes["seeds"] = args.seeds
    if changes:
        from dataclasses import replace

        cfg = replace(cfg, **changes)
    _say(f"writing to {out}; horizon {cfg.t_final:g} s, factors: {', '.join(cfg.factors)}")
    t0 = time.perf_counter()
    rows = R.run_sweeps(cfg, progress=lambda m: _say(f"{time.perf_counter() - t0:6.1f} s  {m}"))
    wall = time.perf_counter() - t0
    write_rows(out / "rows.csv", rows)
    files = []
    for key in cfg.factors:
        files.append(plot_factor(rows, key, out / f"robustness_{key}.png"))
        _say(f"figure {files[-1]}")
    cmd = "fixedtime robustness" + (" --quick" if args.quick else "") \
        + "".join(f" --factor {f}" for f in (args.factor or [])) \
        + (f" --seeds {args.seeds}" if args.seeds is not None else "")
    md = R.summarize(rows, cfg, wall_time=wall, command=cmd)
    md += "\n## Files\n\n" + "\n".join(f"- `{Path(f).name}`" for f in files) + "\n- `rows.csv`: one row per run\n"
    write_text(out / "ROBUSTNESS.md", md)
    _say(f"done in {time.perf_counter() - t0:.1f} s: {len(rows)} runs -> {out / 'ROBUSTNESS.md'}")
    return 0


def write_rows(path, rows):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        r = dict(r)
        r["rms_joints"] = json.dumps(r["rms_joints"])
        w.writerow(r)
    write_text(path, buf.getvalue())
    return path


def plot_factor(rows, key, path):
    """One figure: a row per series of the factor, columns RMS, peak, TV, HF."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fac = R.FACTORS[key]
    series = [s for s in fac.series if any(r["factor"] == key and r["series"] == s for r in rows)]
    fig, axes = plt.subplots(len(series), len(METRICS), figsize=(4.2 * len(METRICS), 3.3 * len(series)),
                             squeeze=False, constrained_layout=True)
    for i, s in enumerate(series):
        for j, (m, mlabel) in enumerate(METRICS):
            ax = axes[i, j]
            for vi, (label, *_) in enumerate(R.VARIANTS):
                x, agg = R.aggregate(rows, key, s, label)
                if x.size == 0:
                    continue
                y = agg[m]
                c = COLORS[label]
                fin = np.isfinite(y) & (y > 0)
                ax.plot(x[fin], y[fin], "o-", color=c, ms=3.5, lw=1.3, label=label)
                bad = agg["bad"] > 0
                if m == "rms":
                    bad = bad | ~np.isfinite(y)
                if bad.any():
                    # failed runs: a cross on the upper edge
                    # (staggered per variant so that coincident failures stay visible)
                    ax.plot(x[bad], np.full(bad.sum(), 1.0 - 0.05 * vi), "x", color=c, ms=8, mew=2,
                            transform=ax.get_xaxis_transform(), clip_on=False)
                b = R.baseline(rows, label)[m]
                if np.isfinite(b) and b > 0:
                    ax.axhline(b, color=c, ls=":", lw=1)
            if m == "rms":
                ax.axhline(R.RMS_FAIL, color="0.4", ls="--", lw=1)
            if fac.log:
                ax.set_xscale("log")
            ax.set_yscale("log")
            if fac.harder == "down":
                ax.invert_xaxis()
            if key == "param_scale":
                ax.axvline(1.2, color="0.6", lw=0.8)
                ticks = [v for v in (0.25, 0.5, 1.0, 2.0, 4.0) if x.size and x.min() <= v <= x.max()]
                ax.set_xticks(ticks)
                ax.set_xticklabels([f"{v:g}" for v in ticks])
                ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.grid(True, which="both", alpha=0.25)
            ax.set_xlabel(fac.label)
            ax.set_ylabel(mlabel)
            ttl = mlabel.split(" [")[0]
            ax.set_title(f"{ttl}" + (f" ({s})" if s else ""), fontsize=10)
    axes[0, 0].legend(fontsize=8, loc="best")
    fig.suptitle(f"{key} sweep, paper case 1 (dotted: {fac.baseline_label}; dashed: RMS failure threshold "
                 f"{R.RMS_FAIL:g} rad; x: diverged/non-finite)", fontsize=10)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------
# robustness flags of ``fixedtime simulate``
# ---------------------------------------------------------------------------

def _numbers(flag, text, *, positive=False, nonnegative=False, allow_inf=False):
    """'5' -> 5.0, '5,3' -> [5.0, 3.0]; a bad entry is an error naming the flag and the range."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{flag} expects a number or comma-separated numbers (one per joint), got {text!r}") \
            from None
    rule = "> 0" if positive else (">= 0" if nonnegative else "finite")
    for v in vals:
        if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)) \
                or (positive and not v > 0) or (nonnegative and not v >= 0):
            raise ValueError(f"{flag} values must be {rule}"
                             + (" (inf = no limit)" if allow_inf else "") + f", got {text!r}")
    return vals[0] if len(vals) == 1 else vals


def add_simulation_options(p):
    """Add the actuator / sensor / sampling / model-error flags to a parser."""
    g = p.add_argument_group("robustness (docs/robustness.md)")
    g.add_argument("--torque-limit", metavar="L[,L2,...]", default=None,
                   help="actuator limit |tau_i| <= L_i [N m] applied to what reaches the plant (default: none)")
    g.add_argument("--anti-windup", choices=("none", "freeze"), default="none",
                   help="none: the controller never sees the saturation; freeze: its adaptive state stops "
                        "while any joint saturates")
    g.add_argument("--noise-q", metavar="STD[,STD2]", default="0",
                   help="std of Gaussian noise on the measured q, per joint [rad]")
    g.add_argument("--noise-dq", metavar="STD[,STD2]", default="0",
                   help="std of Gaussian noise on the measured dq, per joint [rad/s]")
    g.add_argument("--quantization", metavar="RES", default="0",
                   help="encoder resolution of the measured q [rad] (0: none)")
    g.add_argument("--seed", type=int, default=0, help="seed of the measurement-noise generator")
    g.add_argument("--control-period", metavar="T", default=None,
                   help="sampled-data control period [s], a whole multiple of --dt (implies zero-order hold)")
    g.add_argument("--delay", action="store_true", help="apply each command one control period late")
    g.add_argument("--scale", action="append", metavar="NAME=FACTOR", default=[],
                   help="true-plant parameter NAME = FACTOR x the nominal model's NAME "
                        "(m1, m2, l1, l2, J1, J2, g; repeatable; paper arm only)")
    return g


def simulation_options(args) -> dict:
    """The simulate() keywords of the flags added by :func:`add_simulation_options`."""
    opts = {"anti_windup": args.anti_windup, "delay": bool(args.delay)}
    if args.torque_limit is not None:
        opts["torque_limit"] = _numbers("--torque-limit", args.torque_limit, positive=True, allow_inf=True)
    opts["noise_q"] = _numbers("--noise-q", args.noise_q, nonnegative=True)
    opts["noise_dq"] = _numbers("--noise-dq", args.noise_dq, nonnegative=True)
    q = _numbers("--quantization", args.quantization, nonnegative=True)
    if isinstance(q, list):
        raise ValueError(f"--quantization takes one resolution for every joint, got {args.quantization!r}")
    opts["quantization"] = q
    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    opts["seed"] = args.seed
    if args.control_period is not None:
        cp = _numbers("--control-period", args.control_period, positive=True)
        if isinstance(cp, list):
            raise ValueError(f"--control-period takes one period, got {args.control_period!r}")
        n = round(cp / args.dt)
        if n < 1 or abs(n * args.dt - cp) > 1e-9 * cp:
            raise ValueError(f"--control-period ({cp:g} s) must be a positive whole multiple of --dt "
                             f"({args.dt:g} s), e.g. {max(n, 1) * args.dt:g}")
        opts["control_period"] = cp
    if args.delay and args.control_period is None and args.hold != "zoh":
        raise ValueError("--delay needs sampled control: give --control-period (or --hold zoh)")
    return opts


def parse_scale(items) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--scale expects NAME=FACTOR (e.g. m2=1.5), got {item!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        f = _numbers(f"--scale {k}", v, positive=True)
        if isinstance(f, list):
            raise ValueError(f"--scale {k} takes one factor, got {v!r}")
        out[k] = f
    return out


def scaled_true_plant(plant, model, items):
    """``plant`` with each named parameter set to FACTOR x ``model``'s value."""
    factors = parse_scale(items)
    if not factors:
        return plant
    from dataclasses import fields, replace

    from ..plants import TwoLinkArm

    if not isinstance(plant, TwoLinkArm) or not isinstance(model, TwoLinkArm):
        raise ValueError("--scale applies to the paper's two-link arm only (not to --robot plants)")
    allowed = [f.name for f in fields(model.params)]
    bad = sorted(set(factors) - set(allowed))
    if bad:
        raise ValueError(f"--scale: unknown parameter(s) {bad}; allowed: {', '.join(allowed)}")
    return TwoLinkArm(replace(plant.params, **{k: getattr(model.params, k) * f for k, f in factors.items()}))


def reject_with_scenario(args):
    """The robustness flags are per-run settings; with --scenario they belong in the file."""
    if not getattr(args, "scenario", None):
        return
    given = [flag for flag, val, default in (
        ("--torque-limit", args.torque_limit, None), ("--anti-windup", args.anti_windup, "none"),
        ("--noise-q", args.noise_q, "0"), ("--noise-dq", args.noise_dq, "0"),
        ("--quantization", args.quantization, "0"), ("--seed", args.seed, 0),
        ("--control-period", args.control_period, None), ("--delay", args.delay, False),
        ("--scale", args.scale, [])) if val != default]
    if given:
        raise ValueError(f"{', '.join(given)} cannot be combined with --scenario: put the settings in the "
                         "scenario file")
