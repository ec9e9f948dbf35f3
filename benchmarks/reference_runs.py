"""Reference runs of the engine, saved for a bit-for-bit comparison of two builds.

A change to the engine that should not move a single number (a refactoring of the law
contract, a new option with its default off) is checked by running the same set of
closed loops on the build before and after it and comparing every array:

    python benchmarks/reference_runs.py before.npz      # in the environment of the old build
    python benchmarks/reference_runs.py after.npz       # in the new one
    python benchmarks/reference_runs.py --compare before.npz after.npz

The set: every FTNSM option value in stage and zoh hold, the implicit discretisation,
ANFTSMC's three sign conventions, CTC's two forms, noise, saturation with anti-windup
and a 2-step control period, delay, quantisation, a batch of three initial states with
metrics, a 3-link planar arm under the three laws, the Panda (stage and zoh FTNSM, CTC,
ANFTSMC; skipped without Pinocchio) and 500 real-time ticks of each law, from the
simulator's own trajectories: 164 arrays with Pinocchio. --compare prints the keys that differ
(NaNs compare equal) and exits 1 if any does, or if the two files hold other keys.
"""

from __future__ import annotations

import sys

import numpy as np


def capture() -> dict:
    import fixedtime as ft
    from fixedtime.controllers.factory import make_controller

    out = {}
    s = ft.paper_case(1)

    def keep(key, r):
        out[key + ":q"], out[key + ":tau"] = r.q, r.tau
        if r.controller_state is not None:
            out[key + ":xc"] = r.controller_state

    def run(key, ctrl, t_final=3.0, **kw):
        keep(key, ft.simulate(s.plant, ctrl, s.reference, q0=s.q0, disturbance=s.disturbance, t_final=t_final, **kw))

    ftnsm = make_controller("ftnsm", s.model, {})
    for name, values in ftnsm.OPTIONS.items():
        for v in values:
            if (name, v) != ("discretization", "implicit"):
                for hold in ("stage", "zoh"):
                    run(f"ftnsm-{name}={v}-{hold}", make_controller("ftnsm", s.model, {name: v}), hold=hold)
    run("ftnsm-implicit", make_controller("ftnsm", s.model, {"discretization": "implicit"}), hold="zoh")
    for v in ("standard", "printed", "outside"):
        run(f"anftsmc-{v}", make_controller("anftsmc", s.model, {"sign_convention": v}))
    for v in ("standard", "torque_pd"):
        run(f"ctc-{v}", make_controller("ctc", s.model, {"form": v}))
    run("opts-noise", ftnsm, noise_q=[1e-4, 1e-4], noise_dq=[1e-3, 1e-3], seed=3)
    run("opts-sat", ftnsm, torque_limit=[60.0, 20.0], anti_windup="freeze", hold="zoh", control_period=2e-3)
    run("opts-delay", ftnsm, hold="zoh", delay=True)
    run("opts-quant", ftnsm, quantization=1e-4)
    b = ft.simulate_batch(s.plant, ftnsm, s.reference, q0=np.array([s.q0, s.q0 * 0.5, s.q0 * 1.5]),
                          disturbance=s.disturbance, t_final=6.0, window=(1.0, 6.0), save_every=5)
    out["batch:q"], out["batch:tau"] = b.q, b.tau
    arm = ft.NLinkPlanarArm(masses=[1.0, 0.8, 0.5], lengths=[0.5, 0.4, 0.3])
    ref3 = ft.SinusoidReference(amplitude=[0.2, 0.2, 0.2], omega=[1.0, 1.5, 2.0], offset=[0.0, 0.1, 0.0])
    for name in ("ctc", "ftnsm", "anftsmc"):
        keep(f"nlink-{name}", ft.simulate(arm, make_controller(name, arm, {}), ref3, q0=[0.1, 0.0, -0.1], t_final=2.0))
    try:
        from fixedtime.robots import robot_case

        pc = robot_case("panda")
    except ImportError:
        pc = None  # no Pinocchio: the robot runs are left out of both files alike
    if pc is not None:
        for name, hold in (("ftnsm", "stage"), ("ftnsm", "zoh"), ("ctc", "stage"), ("anftsmc", "stage")):
            keep(f"panda-{name}-{hold}", ft.simulate(pc.plant, make_controller(name, pc.model, {}), pc.reference,
                                                     q0=pc.q0, dq0=pc.dq0, disturbance=pc.disturbance, t_final=1.0,
                                                     hold=hold))
    for name in ("ctc", "ftnsm", "anftsmc"):
        ctrl = make_controller(name, s.model, {})
        rt = ft.RealTimeController(ctrl, s.reference, 1e-3, torque_limit=[60.0, 20.0], anti_windup="freeze")
        rr = ft.simulate(s.plant, ctrl, s.reference, q0=s.q0, t_final=0.5, disturbance=s.disturbance, hold="zoh")
        out[f"rt-{name}"] = np.array([np.array(rt.step(t, q, dq)) for t, q, dq in zip(rr.t, rr.q, rr.dq)])
    return out


def compare(a_path, b_path) -> list:
    """Keys whose arrays differ (or exist in one file only)."""
    a, b = np.load(a_path), np.load(b_path)
    differ = sorted(set(a.files) ^ set(b.files))
    for k in sorted(set(a.files) & set(b.files)):
        x, y = a[k], b[k]
        same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" and y.dtype.kind == "f" else \
            np.array_equal(x, y)
        if not same:
            differ.append(k)
    return differ


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 3 and argv[0] == "--compare":
        differ = compare(argv[1], argv[2])
        n = len(np.load(argv[1]).files)
        print(f"{n} arrays compared; differ: {differ}")
        return 1 if differ else 0
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: reference_runs.py OUT.npz | --compare A.npz B.npz", file=sys.stderr)
        return 2
    out = capture()
    np.savez(argv[0], **out)
    print(f"{len(out)} arrays -> {argv[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
