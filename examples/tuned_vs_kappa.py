"""The paper's gains with the robust terms scaled by kappa against tuned gains, on a robot.

For CTC, ANFTSMC and FTNSM this runs the robot's case (``fixedtime.robots.robot_case``:
the URDF robot as the true plant, a model with every link mass and inertia 10 % low, the
per-joint disturbance, a 0.2 rad, 1 rad/s sinusoid around home, starting at home) twice:

* with the kappa-scaled paper gains, exactly the set a ``fixedtime tune --robot`` study
  evaluates as its trial 0 (``fixedtime.robots.scaled_gain_settings`` of kappa =
  ``robust_gain_scale``, each per-joint pair of the paper tied into one value shared by
  every joint, as the tuning's search space does);
* with the tuned gains ``DIR/best_gains_<controller>.toml`` that ``fixedtime tune --robot
  NAME --controller all --out DIR`` writes (left out without ``--tuned``).

It writes ``summary.json`` (per controller and gain set: worst-joint RMS error over the
last half of the run and which joint, peak |tau_i| / effort limit_i, the largest torque
total variation per second over the same window, status, and the gains) and two
figures: the worst joint's error of each controller (log scale), kappa against tuned,
and the joint torques of the tuned gains (of the kappa gains without ``--tuned``).

    fixedtime tune --robot ur5 --controller all --trials 30 --ensemble 4 --t-final 4 \\
        --transient 2 --out tune-ur5
    python examples/tuned_vs_kappa.py --robot ur5 --tuned tune-ur5 --out ur5-figures --t-final 10
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fixedtime import metrics, simulate  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.controllers.gains_file import read_gains_toml  # noqa: E402
from fixedtime.controllers.spaces import robot_space  # noqa: E402
from fixedtime.plotting.style import PALETTE, TWO_COLUMN, journal  # noqa: E402
from fixedtime.robots import robot_case, robust_gain_scale, scaled_gain_settings  # noqa: E402

CONTROLLERS = ("ctc", "anftsmc", "ftnsm")
LABELS = {"ctc": "CTC", "anftsmc": "ANFTSMC", "ftnsm": "FTNSM"}
# the package's look: colour-blind-safe colours and a line style per gain set, 7.2 in wide, text >= 8 pt
COLORS = {"kappa": PALETTE["blue"], "tuned": PALETTE["vermillion"]}
LINES = {"kappa": "--", "tuned": "-"}


def kappa_gains(controller, kappa):
    """The tuning study's first trial on a robot: the paper's gains with the robust terms
    scaled by kappa, encoded in the robot search space (a per-joint pair of the paper,
    such as FTNSM's a1 = (1.6, 1.7), becomes its mean) and clipped into its box."""
    space = robot_space(controller)
    x = space.encode_fn(space.gains_class(**scaled_gain_settings(controller, kappa)))
    for p in space.params:
        v = min(max(x[p.name], p.low), p.high)
        x[p.name] = int(round(v)) if p.integer else float(v)
    return space.gain_settings(x)


def run_metrics(res, window, effort):
    """The table's numbers of one run."""
    out = {"status": str(res.status), "t_stop": float(res.t[-1])}
    if not res.ok:
        return {**out, "worst_rms_rad": None, "worst_joint": None, "peak_tau_over_effort": None,
                "max_tv_Nm_per_s": None}
    rms = metrics.rms_error(res, window)
    peak = metrics.peak_torque(res)
    tv = metrics.total_variation_rate(res, window)
    j = int(np.argmax(rms))
    return {**out, "worst_rms_rad": float(rms[j]), "worst_joint": j + 1, "rms_rad": rms.tolist(),
            "peak_tau_over_effort": float(np.max(peak / effort)), "peak_tau_Nm": peak.tolist(),
            "max_tv_Nm_per_s": float(np.max(tv)), "tv_Nm_per_s": tv.tolist()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", default="ur5", help="example-robot-data name (panda, ur5, ...) or a URDF path")
    ap.add_argument("--tuned", type=Path, default=None,
                    help="folder with best_gains_<controller>.toml from 'fixedtime tune --robot' (optional)")
    ap.add_argument("--out", type=Path, default=Path("tuned-vs-kappa"), help="output folder")
    ap.add_argument("--t-final", type=float, default=10.0, help="horizon [s]; metrics over its last half")
    ap.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s]")
    args = ap.parse_args(argv)
    if not (np.isfinite(args.t_final) and args.t_final > 0):
        ap.error(f"--t-final must be a positive number of seconds, got {args.t_final!r}")
    if not (np.isfinite(args.dt) and 0 < args.dt <= args.t_final / 4):
        ap.error(f"--dt must be a positive step of at most a quarter of --t-final, got {args.dt!r}")
    tuned = {}
    if args.tuned is not None:
        for c in CONTROLLERS:
            f = args.tuned / f"best_gains_{c}.toml"
            if not f.is_file():
                ap.error(f"--tuned {str(args.tuned)!r}: no {f.name} (write it with 'fixedtime tune --robot "
                         f"{args.robot} --controller all --out {args.tuned}')")
            try:
                tuned[c] = read_gains_toml(f, c)[1]
            except ValueError as exc:
                ap.error(f"--tuned: {exc}")
    try:
        case = robot_case(args.robot, disturbance_scale=1.0)
    except (ValueError, FileNotFoundError) as exc:
        ap.error(f"--robot: {exc}")
    args.out.mkdir(parents=True, exist_ok=True)
    kappa = robust_gain_scale(case.plant, case.model, case.disturbance)
    effort = np.asarray(case.plant.effort_limits, dtype=float)
    window = (args.t_final / 2, args.t_final)
    name = Path(args.robot).stem
    print(f"{name}: {case.plant.n_dof} joints, kappa = {kappa:.3g}, metrics over [{window[0]:g}, {window[1]:g}] s")

    runs, summary = {}, {}
    for c in CONTROLLERS:
        sets = {"kappa": kappa_gains(c, kappa)}
        if c in tuned:
            sets["tuned"] = tuned[c]
        summary[c] = {}
        for which, gains in sets.items():
            ctrl = make_controller(c, case.model, dict(gains))
            t0 = time.perf_counter()
            res = simulate(case.plant, ctrl, case.reference, q0=case.q0, dq0=case.dq0, t_final=args.t_final,
                           dt=args.dt, disturbance=case.disturbance)
            m = run_metrics(res, window, effort)
            summary[c][which] = {**m, "gains": gains}
            runs[c, which] = res
            rms = "n/a" if m["worst_rms_rad"] is None else f"{m['worst_rms_rad']:.2e} rad (joint {m['worst_joint']})"
            extra = "" if m["worst_rms_rad"] is None else (
                f", peak |tau|/effort {m['peak_tau_over_effort']:.2f}, max TV {m['max_tv_Nm_per_s']:.3g} N m/s")
            print(f"  {LABELS[c]:8s} {which:6s} {m['status']:8s} worst-joint RMS {rms}{extra} "
                  f"({time.perf_counter() - t0:.1f} s)")

    doc = {"robot": args.robot, "n_dof": case.plant.n_dof, "kappa": kappa, "t_final": args.t_final, "dt": args.dt,
           "window": list(window), "effort_limits_Nm": effort.tolist(), "tuned_folder": (
               None if args.tuned is None else str(args.tuned)), "controllers": summary}
    (args.out / "summary.json").write_text(json.dumps(doc, indent=1))
    print("wrote", args.out / "summary.json")
    for p in figures(name, case, runs, summary, window, effort, args.out):
        print("wrote", p)
    return 0


def figures(name, case, runs, summary, window, effort, out: Path):
    with journal():
        return _figures(name, case, runs, summary, window, effort, out)


def _figures(name, case, runs, summary, window, effort, out: Path):
    paths = []
    fig, axes = plt.subplots(len(CONTROLLERS), 1, figsize=(TWO_COLUMN, 6.0), sharex=True)
    vs = " against tuned" if any("tuned" in summary[c] for c in CONTROLLERS) else ""
    fig.set_label(f"{name}: worst joint's tracking error, paper gains x kappa{vs}")
    for ax, c in zip(axes, CONTROLLERS):
        for which, s in summary[c].items():
            r = runs[c, which]
            j = (s["worst_joint"] or 1) - 1
            step = max(1, len(r.t) // 2000)  # the curves are smooth at this resolution
            rms = "" if s["worst_rms_rad"] is None else f", RMS {s['worst_rms_rad']:.1e} rad"
            ax.semilogy(r.t[::step], np.maximum(np.abs(r.error[::step, j]), 1e-7), color=COLORS[which], ls=LINES[which], lw=0.9,
                        label=f"{which}: joint {j + 1}{rms}")
        ax.axvspan(*window, color="0.93", zorder=0)
        ax.set_ylim(1e-6, 1.0)
        ax.set_ylabel(f"{LABELS[c]}\n|e| [rad]")
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("t [s] (shaded: the RMS window)")
    paths.append(out / f"{name}_errors_kappa_vs_tuned.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)

    which = "tuned" if all("tuned" in summary[c] for c in CONTROLLERS) else "kappa"
    fig, axes = plt.subplots(len(CONTROLLERS), 1, figsize=(TWO_COLUMN, 6.0), sharex=True)
    fig.set_label(f"{name}: joint torques with the {which} gains")
    for ax, c in zip(axes, CONTROLLERS):
        r = runs[c, which]
        step = max(1, len(r.t) // 4000)
        for i in range(case.plant.n_dof):
            ax.plot(r.t[::step], r.tau[::step, i], lw=0.7, label=f"joint {i + 1}")
        s = summary[c][which]
        info = "" if s["peak_tau_over_effort"] is None else (
            f": peak |tau|/effort {s['peak_tau_over_effort']:.2f}, max TV {s['max_tv_Nm_per_s']:.3g} N m/s")
        ax.set_title(f"{LABELS[c]}, {which} gains{info}", loc="left")
        ax.set_ylabel("tau [N m]")
    axes[0].legend(loc="upper right", ncol=min(4, case.plant.n_dof))
    axes[-1].set_xlabel("t [s]")
    paths.append(out / f"{name}_torques_{which}.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)
    return paths


if __name__ == "__main__":
    sys.exit(main())
