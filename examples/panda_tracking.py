"""Track a Franka Panda with the paper's adaptive FTNSM, ANFTSMC and computed torque.

The Panda comes from the URDF shipped by example-robot-data (fingers locked, 7 joints).
As in the paper's Section 4, the simulated robot is the "true" plant and every controller
uses a nominal model, here with every link mass and inertia 10 % low; a disturbance with
the shape of the paper's (26), sized to the same acceleration level per joint, acts on
the joints. The reference is a 0.2 rad, 1 rad/s sinusoid on every joint around the
Panda's ready pose.

Runs: FTNSM with the paper's gains; FTNSM and ANFTSMC with their robust terms scaled by
kappa (the Panda's lumped uncertainty in rad/s^2 over the paper's, see
``fixedtime.robots.scaled_gain_settings``); CTC (Kp = 200, Kd = 20 as in the
paper). Writes figures like the paper's Figs. 4-8 and a summary.json to the output folder.

    python examples/panda_tracking.py --out panda-figures --t-final 10
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fixedtime import simulate  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.plotting.style import TWO_COLUMN, journal, style_of  # noqa: E402
from fixedtime.robots import robot_case, robust_gain_scale, scaled_gain_settings  # noqa: E402

# the package's one look (colour-blind-safe colour and line style per controller, 7.2 in wide, text >= 8 pt)
_STYLE = {"FTNSM (paper gains)": style_of("ftnsm_printed"), "FTNSM (scaled)": style_of("ftnsm"),
          "ANFTSMC (scaled)": style_of("anftsmc"), "CTC": style_of("ctc")}
COLORS = {k: v[0] for k, v in _STYLE.items()}
LINES = {k: v[1] for k, v in _STYLE.items()}


def run_all(t_final, dt, mass_error):
    case = robot_case("panda", mass_error=mass_error, disturbance_scale=1.0)
    kappa = robust_gain_scale(case.plant, case.model, case.disturbance)
    runs = {
        "FTNSM (paper gains)": make_controller("ftnsm", case.model),
        "FTNSM (scaled)": make_controller("ftnsm", case.model, scaled_gain_settings("ftnsm", kappa)),
        "ANFTSMC (scaled)": make_controller("anftsmc", case.model, scaled_gain_settings("anftsmc", kappa)),
        "CTC": make_controller("ctc", case.model),
    }
    results = {}
    for label, ctrl in runs.items():
        t = time.perf_counter()
        res = simulate(case.plant, ctrl, case.reference, q0=case.q0, dq0=case.dq0, t_final=t_final, dt=dt,
                       disturbance=case.disturbance)
        print(f"{label:22s} {res.status:8s} loop {res.wall_time:6.2f} s (call {time.perf_counter() - t:6.2f} s) "
              f"for {t_final:g} s simulated")
        results[label] = res
    return case, kappa, results


def summarise(results, window):
    out = {}
    for label, r in results.items():
        m = (r.t >= window[0]) & (r.t <= window[1])
        e = r.error[m]
        dtau = np.abs(np.diff(r.tau[m], axis=0)).sum(axis=0) / (r.t[m][-1] - r.t[m][0])
        out[label] = {
            "status": r.status,
            "rms_error_rad": np.sqrt((e ** 2).mean(axis=0)).tolist(),
            "max_error_rad": np.abs(e).max(axis=0).tolist(),
            "peak_tau_Nm": np.abs(r.tau).max(axis=0).tolist(),
            "tv_tau_Nm_per_s": dtau.tolist(),
            "python_loop_s": r.wall_time,
            "steps": len(r.t) - 1,
        }
    return out


def joint_grid(n, title):
    """One panel per joint; ``title`` is kept as the figure's label (captions live in the docs)."""
    fig, axes = plt.subplots(n, 1, figsize=(TWO_COLUMN, 1.05 * n + 0.8), sharex=True)
    fig.set_label(title)
    return fig, axes


def figures(case, results, out: Path, effort_limits):
    with journal():
        return _figures(case, results, out, effort_limits)


def _figures(case, results, out: Path, effort_limits):
    n = case.plant.n_dof
    names = [f"joint {i + 1}" for i in range(n)]
    paths = []

    # Figs. 4-5: tracking of every joint
    fig, axes = joint_grid(n, "Panda joint tracking (10 % mass error, disturbance)")
    first = next(iter(results.values()))
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.q_ref[:, i], "k--", lw=1.2, label="reference")
        for label, r in results.items():
            ax.plot(r.t, r.q[:, i], color=COLORS[label], ls=LINES[label], lw=0.9, label=label)
        ax.set_ylabel(f"q{i + 1} [rad]")
    axes[0].legend(loc="upper right", ncol=3)
    axes[-1].set_xlabel("t [s]")
    paths.append(out / "panda_tracking.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)

    # Figs. 6-7: tracking errors (log scale shows the steady level)
    fig, axes = joint_grid(n, "Panda tracking error |q - q_d|")
    for i, ax in enumerate(axes):
        for label, r in results.items():
            ax.semilogy(r.t, np.maximum(np.abs(r.error[:, i]), 1e-7), color=COLORS[label], ls=LINES[label], lw=0.8, label=label)
        ax.set_ylabel(f"|e{i + 1}|")
        ax.set_ylim(1e-6, 1.0)
    axes[0].legend(loc="upper right", ncol=2)
    axes[-1].set_xlabel("t [s]")
    paths.append(out / "panda_errors.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)

    # Fig. 8: control inputs of each controller (all joints), with the Panda's effort limits
    fig, axes = plt.subplots(len(results), 1, figsize=(TWO_COLUMN, 1.5 * len(results) + 0.6), sharex=True)
    fig.set_label("Panda joint torques")
    for ax, (label, r) in zip(axes, results.items()):
        for i in range(n):
            ax.plot(r.t, r.tau[:, i], lw=0.7, label=names[i])
        ax.set_title(label, loc="left")
        ax.set_ylabel("tau [N m]")
    axes[0].legend(loc="upper right", ncol=4)
    axes[-1].set_xlabel("t [s]")
    paths.append(out / "panda_torques.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)

    # zoom on the first second of the torques: chattering shows here
    fig, axes = plt.subplots(len(results), 1, figsize=(TWO_COLUMN, 1.4 * len(results) + 0.6), sharex=True)
    fig.set_label("Panda joint torques, first 1 s, joints 4 and 6")
    for ax, (label, r) in zip(axes, results.items()):
        m = r.t <= 1.0
        for i in (3, 5):
            ax.plot(r.t[m], r.tau[m, i], lw=0.8, label=names[i])
        ax.set_title(label, loc="left")
        ax.set_ylabel("tau [N m]")
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("t [s]")
    paths.append(out / "panda_torques_zoom.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)

    # the FTNSM's adaptive estimates and ||sigma||
    fig, axes = plt.subplots(2, 1, figsize=(TWO_COLUMN, 3.6), sharex=True)
    for label, r in results.items():
        if not label.startswith("FTNSM"):
            continue
        axes[0].plot(r.t, r.controller_state[:, 0], color=COLORS[label], lw=1, label=f"h1, {label}")
        axes[0].plot(r.t, r.controller_state[:, 1], color=COLORS[label], lw=1, ls=":", label=f"h2, {label}")
        axes[1].semilogy(r.t, np.maximum(r.sigma_norm, 1e-8), color=COLORS[label], ls=LINES[label], lw=0.8, label=label)
    axes[0].set_ylabel("adaptive gains")
    axes[0].legend()
    axes[1].set_ylabel("||sigma||")
    axes[1].set_xlabel("t [s]")
    axes[1].legend()
    paths.append(out / "panda_adaptation.png")
    fig.savefig(paths[-1], dpi=300)
    plt.close(fig)
    return paths


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("panda-figures"), help="output folder")
    ap.add_argument("--t-final", type=float, default=10.0, help="horizon [s]")
    ap.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s]")
    ap.add_argument("--mass-error", type=float, default=0.1, help="nominal masses/inertias are 1 - this")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    case, kappa, results = run_all(args.t_final, args.dt, args.mass_error)
    window = (min(5.0, args.t_final / 2), args.t_final)
    summary = {"robot": repr(case.plant), "model": repr(case.model), "kappa": kappa,
               "reference": repr(case.reference), "disturbance": repr(case.disturbance),
               "t_final": args.t_final, "dt": args.dt, "window": window,
               "runs": summarise(results, window)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"kappa = {kappa:.3g}; metrics over t in [{window[0]:g}, {window[1]:g}] s:")
    for label, s in summary["runs"].items():
        print(f"  {label:22s} max|e| = {max(s['max_error_rad']):.2e} rad "
              f"(worst joint {int(np.argmax(s['max_error_rad'])) + 1}), rms (all joints) = "
              f"{np.sqrt(np.mean(np.square(s['rms_error_rad']))):.2e} rad, peak |tau| = {max(s['peak_tau_Nm']):.1f} N m")
    for p in figures(case, results, args.out, case.plant.effort_limits):
        print("wrote", p)


if __name__ == "__main__":
    main()
