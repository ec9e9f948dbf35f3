"""Property tests (hypothesis): over valid random gains, initial states of
several radians, noise, saturation and sampling, every run ends "ok" or with a
divergence status, and never hides a NaN in its arrays (issue 7)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fixedtime as ft
from fixedtime import paper
from fixedtime.results import STATUSES

SETUP = paper.paper_case(1)
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

pos = st.floats(0.05, 50.0, allow_nan=False, allow_infinity=False)
odd_pair = st.tuples(st.integers(1, 8), st.integers(1, 8)).map(
    lambda p: (2 * max(p) + 1, 2 * min(p) - 1) if p[0] != p[1] else (2 * p[0] + 1, 2 * p[0] - 1))


@st.composite
def controllers(draw):
    kind = draw(st.sampled_from(["ctc", "anftsmc", "ftnsm"]))
    m = SETUP.model
    if kind == "ctc":
        return ft.ComputedTorque(model=m, gains=ft.CTCGains(Kp=draw(st.floats(1.0, 2000.0)),
                                                            Kd=draw(st.floats(0.5, 200.0))),
                                 form=draw(st.sampled_from(ft.ComputedTorque.OPTIONS["form"])))
    if kind == "anftsmc":
        beta = draw(st.floats(1.05, 1.95))
        gains = ft.ANFTSMCGains(
            alpha=beta + draw(st.floats(0.05, 2.0)), beta=beta, alpha1=(draw(pos), draw(pos)),
            alpha2=draw(pos), k=(draw(st.floats(1.0, 200.0)), draw(st.floats(1.0, 200.0))), xi=draw(pos),
            lambda0=draw(st.floats(1e-3, 1.0)), lambda1=draw(st.floats(1e-3, 1.0)),
            lambda2=draw(st.floats(1e-3, 1.0)), epsilon=draw(st.floats(1e-3, 1.0)))
        return ft.ANFTSMC(model=m, gains=gains,
                          sign_convention=draw(st.sampled_from(ft.ANFTSMC.OPTIONS["sign_convention"])))
    t1, t2 = draw(odd_pair)
    t4, t3 = draw(odd_pair)
    p1, p2 = draw(odd_pair)
    gains = ft.FTNSMGains(
        Theta1=t1, Theta2=t2, Theta3=t3, Theta4=t4, phi1=p1, phi2=p2,
        a1=(draw(pos), draw(pos)), a2=(draw(pos), draw(pos)), alpha3=draw(pos), alpha4=draw(pos),
        alpha5=draw(pos), varphi=draw(st.floats(0.05, 0.95)), Gamma=draw(st.floats(1e-4, 1.0)),
        ell1=draw(pos), ell2=draw(pos), d1=draw(pos), d2=draw(pos))
    opts = {k: draw(st.sampled_from(v)) for k, v in ft.AdaptiveFTNSM.OPTIONS.items()}
    if opts["discretization"] == "implicit" and opts["uv"] == "printed":
        opts["uv"] = "linear"  # refused with the implicit law (tests/controllers/test_implicit.py)
    return ft.AdaptiveFTNSM(model=m, gains=gains, **opts)


angle = st.floats(-4.0, 4.0, allow_nan=False)
rate = st.floats(-5.0, 5.0, allow_nan=False)


@st.composite
def run_options(draw):
    opts = {}
    if draw(st.booleans()):
        opts["torque_limit"] = (draw(st.floats(0.5, 500.0)), draw(st.floats(0.5, 500.0)))
        opts["anti_windup"] = draw(st.sampled_from(["none", "freeze"]))
    if draw(st.booleans()):
        opts["noise_q"] = draw(st.floats(0.0, 0.1))
        opts["noise_dq"] = (draw(st.floats(0.0, 1.0)), draw(st.floats(0.0, 1.0)))
        opts["quantization"] = draw(st.sampled_from([0.0, 1e-4, 1e-2]))
        opts["seed"] = draw(st.integers(0, 2**40))
    if draw(st.booleans()):
        opts["control_period"] = draw(st.sampled_from([1e-3, 2e-3, 5e-3, 20e-3]))
        opts["delay"] = draw(st.booleans())
    opts["bound"] = draw(st.sampled_from([1e4, 50.0]))
    return opts


def check_result(res):
    assert res.status in STATUSES
    for name in ("t", "q", "dq", "tau", "controller_state", "q_ref", "dq_ref"):
        arr = getattr(res, name)
        assert np.isfinite(arr).all(), f"{name} holds a non-finite value with status {res.status}"
    if res.status == "ok":
        assert res.t_stop == res.t[-1] and abs(res.t[-1] - 1.0) < 1e-12
        assert res.message == ""
    else:
        assert res.message and res.t[-1] <= res.t_stop
    if "torque_limit" in res.settings and res.tau.size:
        assert (np.abs(res.tau) <= np.asarray(res.settings["torque_limit"])).all()


@SETTINGS
@given(ctrl=controllers(), q0=st.tuples(angle, angle), dq0=st.tuples(rate, rate), opts=run_options())
def test_any_valid_run_ends_ok_or_with_a_status_and_no_silent_nan(ctrl, q0, dq0, opts):
    if opts.get("delay") and "control_period" not in opts:
        opts.pop("delay")
    if getattr(ctrl, "discretization", "explicit") == "implicit" and "control_period" not in opts:
        opts["hold"] = "zoh"  # the implicit law is a sampled one
    res = ft.simulate(SETUP.plant, ctrl, SETUP.reference, q0=q0, dq0=dq0, t_final=1.0, dt=1e-3,
                      disturbance=SETUP.disturbance, **opts)
    check_result(res)


@settings(max_examples=10, deadline=None)
@given(q0=st.lists(st.tuples(angle, angle), min_size=2, max_size=4),
       scale=st.floats(0.2, 5.0), noise=st.floats(0.0, 0.05), lim=st.floats(1.0, 300.0))
def test_batch_metrics_are_finite_or_inf_for_failed_runs_never_nan(q0, scale, noise, lim):
    ctrl = ft.AdaptiveFTNSM(model=SETUP.model)
    plants = [SETUP.model.scaled(m1=scale, m2=scale, J1=scale, J2=scale)] * len(q0)
    br = ft.simulate_batch(plants, ctrl, SETUP.reference, q0=np.array(q0), t_final=1.0,
                           disturbance=SETUP.disturbance, noise_q=noise, torque_limit=lim, window=(0.5, 1.0),
                           bound=100.0)
    assert set(br.status) <= set(STATUSES)
    for name in ("rms_error", "max_error", "effort", "peak_tau", "tv_tau", "t_stop"):
        arr = getattr(br, name)
        assert not np.isnan(arr).any(), name
    ok = br.status == "ok"
    assert np.isfinite(br.rms_error[ok]).all()
    assert np.isinf(br.rms_error[~ok]).all()
    assert (br.peak_tau <= lim * (1 + 1e-12)).all()
