"""One figure per drive and sensor stage: what goes in and what comes out.

``python -m fixedtime.plotting.actuators OUT`` writes ``actuators_<stage>.png`` into OUT
(docs/actuators.md shows them). Every curve comes from the engine's own stages
(:func:`fixedtime.drive.trace`), on short synthetic inputs.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ..drive import drive_row, trace
from ..options import RunOptions

T = 1e-3


def _row(n=1, **fields):
    return drive_row(RunOptions(control_period=T, **fields), n)


def _fig(ncols=1, width=6.4, height=2.6):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width, height), squeeze=False)
    return fig, axes[0]


def _steps(ax, t, y, **kw):
    ax.step(t, y, where="post", **kw)


def _step_response(row, step, label, title):
    """A command step of ``step`` N m at the fifth tick through the stage ``row`` sets."""
    t = np.arange(40) * T
    cmd = np.where(t >= 5 * T, step, 0.0)[:, None]
    out = trace(row, T, np.zeros_like(cmd), cmd=cmd)["app"]
    fig, (ax,) = _fig()
    _steps(ax, t * 1e3, cmd[:, 0], label="command", color="0.5")
    _steps(ax, t * 1e3, out[:, 0], label=label)
    ax.set(xlabel="t [ms]", ylabel="tau [N m]", title=title)
    ax.legend(fontsize=8)
    return fig


def figure_filter():
    return _step_response(_row(command_filter_hz=100.0), 10.0, "after the 100 Hz filter (1 kHz)",
                          "Command low-pass (libfranka's): 1 - 0.6141^k of a step")


def figure_rate_limit():
    return _step_response(_row(rate_limit=1000.0), 24.0, "after the 1000 N m/s limit",
                          "Torque-rate limit: a 24 N m step becomes a 1 N m per tick ramp")


def figure_packets():
    t = np.arange(120) * T
    cmd = (5.0 * np.sin(2 * math.pi * 10.0 * t))[:, None]
    fig, (ax,) = _fig()
    ax.plot(t * 1e3, cmd[:, 0], color="0.5", lw=1, label="command")
    for mode in ("hold", "extrapolate"):
        r = _row(packet_loss=0.3, packet_loss_mode=mode, packet_loss_stop=1000)
        out = trace(r, T, np.zeros_like(cmd), cmd=cmd, seed=4)["app"]
        _steps(ax, t * 1e3, out[:, 0], lw=1, label=f"received, {mode} (30 % lost)")
    ax.set(xlabel="t [ms]", ylabel="tau [N m]", title="Missed packets: the drive holds or extrapolates")
    ax.legend(fontsize=8)
    return fig


def figure_envelope():
    dq = np.linspace(0.0, 5.0, 200)[:, None]
    out = trace(_row(stall_torque=40.0, no_load_speed=4.0), T, np.zeros_like(dq), dq=dq,
                cmd=np.full_like(dq, 60.0))["app"]
    fig, (ax,) = _fig()
    ax.plot(dq[:, 0], np.full(len(dq), 60.0), color="0.5", label="command 60 N m")
    ax.plot(dq[:, 0], out[:, 0], label="applied: stall 40 N m, no-load 4 rad/s")
    ax.set(xlabel="|dq| [rad/s]", ylabel="tau [N m]", title="Torque-speed envelope")
    ax.legend(fontsize=8)
    return fig


def figure_gravity():
    t = np.arange(60) * T
    G0 = (20.0 + 2.0 * np.sin(2 * math.pi * 5.0 * t))[:, None]
    cmd = G0 + np.where(t >= 10 * T, 3.0, 0.0)[:, None]
    plain = trace(_row(rate_limit=1000.0), T, np.zeros_like(cmd), cmd=cmd, G0=G0)["app"]
    drive = trace(_row(rate_limit=1000.0, drive_gravity=True), T, np.zeros_like(cmd), cmd=cmd, G0=G0)["app"]
    fig, (ax,) = _fig()
    ax.plot(t * 1e3, cmd[:, 0], color="0.5", label="law's command (gravity 20 N m + 3 N m step)")
    _steps(ax, t * 1e3, plain[:, 0], label="rate limit on all of it")
    _steps(ax, t * 1e3, drive[:, 0], label="gravity left to the drive: limit on the rest")
    ax.set(xlabel="t [ms]", ylabel="tau [N m]", title="Gravity added by the drive (with a 1000 N m/s limit)")
    ax.legend(fontsize=8)
    return fig


def figure_friction():
    dq = np.linspace(-1.0, 1.0, 801)[:, None]
    cvs = trace(_row(friction_coulomb=0.8, friction_viscous=0.5, friction_static=1.2,
                     friction_stribeck_velocity=0.05), T, np.zeros_like(dq), dq=dq)["friction"]
    from ..actuators import load_preset

    p = load_preset("franka").values
    gaz = trace(_row(7, gaz_phi1=p["gaz_phi1"], gaz_phi2=p["gaz_phi2"], gaz_phi3=p["gaz_phi3"]), T,
                np.zeros((len(dq), 7)), dq=np.repeat(dq, 7, axis=1))["friction"]
    fig, (a, b) = _fig(2, width=8.0)
    a.plot(dq[:, 0], cvs[:, 0])
    a.set(xlabel="dq [rad/s]", ylabel="tau_f [N m]", title="Coulomb + viscous + Stribeck")
    for j in (0, 3, 6):
        b.plot(dq[:, 0], gaz[:, j], label=f"joint {j + 1}")
    b.set(xlabel="dq [rad/s]", title="Gaz et al. (2019), Panda")
    b.legend(fontsize=8)
    return fig


def figure_backlash():
    t = np.arange(4000) * T
    q = (0.01 * np.sin(2 * math.pi * 0.5 * t))[:, None]
    m = trace(_row(backlash=2e-3), T, q)["qm"]
    fig, (ax,) = _fig(width=4.6, height=3.4)
    ax.plot(q[:, 0] * 1e3, m[:, 0] * 1e3)
    ax.set(xlabel="link q [mrad]", ylabel="motor-side reading [mrad]", title="Backlash 2 mrad: the play loop")
    return fig


def figure_encoder():
    t = np.arange(200) * T
    q = (0.002 * np.sin(2 * math.pi * 3.0 * t))[:, None]
    dq = (0.002 * 2 * math.pi * 3.0 * np.cos(2 * math.pi * 3.0 * t))[:, None]
    diff = trace(_row(encoder_bits=14, velocity="difference"), T, q, dq=dq)
    filt = trace(_row(encoder_bits=14, velocity="filtered", velocity_filter_hz=50.0), T, q, dq=dq)
    fig, (a, b) = _fig(2, width=8.0)
    a.plot(t * 1e3, q[:, 0] * 1e3, color="0.5", label="q")
    _steps(a, t * 1e3, diff["qm"][:, 0] * 1e3, label="14-bit encoder")
    a.set(xlabel="t [ms]", ylabel="[mrad]", title="Position")
    a.legend(fontsize=8)
    b.plot(t * 1e3, dq[:, 0], color="0.5", label="dq")
    b.plot(t * 1e3, diff["dqm"][:, 0], lw=0.7, label="backward difference")
    b.plot(t * 1e3, filt["dqm"][:, 0], label="filtered difference (50 Hz)")
    b.set(xlabel="t [ms]", ylabel="[rad/s]", title="Velocity the controller sees")
    b.legend(fontsize=8)
    return fig


FIGURES = {"filter": figure_filter, "rate_limit": figure_rate_limit, "packets": figure_packets,
           "envelope": figure_envelope, "gravity": figure_gravity, "friction": figure_friction,
           "backlash": figure_backlash, "encoder": figure_encoder}


def write_all(out) -> list:
    from .._report import save_figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fn in FIGURES.items():
        fig = fn()
        fig.tight_layout()
        paths += save_figures(fig, out / f"actuators_{name}", ("png",), dpi=110)
    return paths


if __name__ == "__main__":  # pragma: no cover - the docs' figures
    for p in write_all(sys.argv[1] if len(sys.argv) > 1 else "."):
        print(p)
