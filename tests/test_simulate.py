"""Tests of the fixed-step closed-loop driver ``fixedtime.simulate``.

The integrator is checked on a closed loop whose solution is known in closed
form: computed-torque control on an exact model with no disturbance gives
e'' = -Kd e' - Kp e per joint, so q(t) = q_d(t) + e(t) with e a damped
sinusoid. The engine's loop (C) is compared with the Python-object loop
(fixedtime._pyloop, the loop written again in Python, the plant's dynamics in NumPy).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import fixedtime as ft
from fixedtime import (ANFTSMC, AdaptiveFTNSM, CallableDisturbance, ComputedTorque, ConstantReference,
                       CTCGains, PaperDisturbance, PaperReference, Result, SinusoidalDisturbance,
                       TwoLinkArm)
from fixedtime.paper import paper_case
from fixedtime.references import CallableReference
from fixedtime.results import ARRAY_NAMES
from fixedtime.simulate import simulate

TRUE = TwoLinkArm.paper_true()
NOMINAL = TwoLinkArm.paper_nominal()
REF = PaperReference()
Q0 = np.array([0.5, 0.2])


def ctc_exact_solution(t, q0, dq0, Kp, Kd, ref=REF):
    """q(t) = q_d(t) + e(t), e'' + Kd e' + Kp e = 0 (underdamped, per joint)."""
    qd, dqd, _ = ref.evaluate(t)
    qd0, dqd0, _ = ref.evaluate(np.array([0.0]))
    e0 = q0 - qd0[0]
    de0 = dq0 - dqd0[0]
    e = np.empty_like(qd)
    for i in range(len(q0)):
        a = 0.5 * Kd[i]
        w = math.sqrt(Kp[i] - a * a)
        B = (de0[i] + a * e0[i]) / w
        e[:, i] = np.exp(-a * t) * (e0[i] * np.cos(w * t) + B * np.sin(w * t))
    return qd + e


# ---------------------------------------------------------------------------
# accuracy
# ---------------------------------------------------------------------------
def test_rk4_is_fourth_order():
    Kp = np.array([200.0, 120.0])
    Kd = np.array([20.0, 8.0])
    ctrl = ComputedTorque(model=TRUE, gains=CTCGains(Kp=tuple(Kp), Kd=tuple(Kd)))
    q0, dq0 = Q0, np.array([0.3, -0.4])
    errs = []
    for dt in (0.04, 0.02, 0.01, 0.005):
        res = ft.simulate(TRUE, ctrl, REF, q0=q0, dq0=dq0, t_final=2.0, dt=dt)
        assert res.status == "ok"
        assert res.t.shape == (int(round(2.0 / dt)) + 1,)
        errs.append(np.abs(res.q - ctc_exact_solution(res.t, q0, dq0, Kp, Kd)).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 14.0) & (ratios < 20.0)), ratios
    assert abs(ratios[-1] - 16.0) < 1.5, ratios


def test_time_grid_is_exact_multiples():
    res = ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, q0=Q0, t_final=0.3, dt=0.1, t0=0.7)
    assert res.t.tolist() == [0.7 + k * 0.1 for k in range(4)]


def test_ctc_exact_model_tracks_to_machine_precision():
    res = ft.simulate(TRUE, ComputedTorque(model=TRUE), REF, q0=Q0, t_final=10.0, dt=1e-3)
    assert res.status == "ok"
    late = res.t >= 5.0
    assert np.abs(res.error[late]).max() < 1e-11
    assert np.abs((res.dq - res.dq_ref)[late]).max() < 1e-10
    # and the transient really was there: the error starts at q0 - q_d(0)
    assert np.abs(res.error[0]).max() > 0.1
    # the recorded torque is the plant's inverse dynamics along the reference, to rounding
    k = np.searchsorted(res.t, 7.0)
    _, _, ddqd = REF(res.t[k])
    np.testing.assert_allclose(res.tau[k], TRUE.inverse_dynamics(res.q_ref[k], res.dq_ref[k], ddqd),
                               rtol=1e-9, atol=1e-9)


def test_reference_arrays_are_the_reference():
    res = ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, q0=Q0, t_final=1.0, dt=0.01)
    qd, dqd, _ = REF.evaluate(res.t)
    np.testing.assert_array_equal(res.q_ref, qd)
    np.testing.assert_array_equal(res.dq_ref, dqd)
    np.testing.assert_array_equal(res.error, res.q - qd)


# ---------------------------------------------------------------------------
# the engine's loop versus the Python-object loop
# ---------------------------------------------------------------------------
def equivalence_runs():
    """Short closed loops with every controller in both hold modes (shared with
    the plain-Python subprocess, so both sides run exactly the same setups)."""
    runs = []
    for name, ctrl in (("ctc", ComputedTorque(model=NOMINAL)),
                       ("ftnsm", AdaptiveFTNSM(model=NOMINAL)),
                       ("ftnsm-printed", AdaptiveFTNSM(model=NOMINAL, j_coeff="printed", uv="printed",
                                                       theta_switch="element")),
                       ("anftsmc", ANFTSMC(model=NOMINAL))):
        for hold in ("stage", "zoh"):
            runs.append((f"{name}-{hold}", dict(plant=TRUE, controller=ctrl, reference=REF, q0=Q0,
                                                 dq0=np.array([0.1, -0.2]), t_final=0.25, dt=1e-3,
                                                 disturbance=PaperDisturbance(), hold=hold)))
    return runs


def test_engine_loop_matches_python_object_loop():
    """The same closed loops through the engine and through the Python-object loop
    (the plant seen only through its Python methods, solved by NumPy)."""
    from python_loop import NoKernel

    for key, kwargs in equivalence_runs():
        res = ft.simulate(**kwargs)
        py = ft.simulate(**dict(kwargs, plant=NoKernel(kwargs["plant"])))
        assert res.status == "ok" and py.status == "ok", key
        for name in ("q", "dq", "tau", "controller_state"):
            a = getattr(res, name)
            b = getattr(py, name)
            assert a.shape == b.shape, (key, name)
            if b.size:
                scale = max(1.0, np.abs(b).max())
                assert np.abs(a - b).max() <= 1e-12 * scale, (key, name, np.abs(a - b).max())


# ---------------------------------------------------------------------------
# unstable loops end with a status, keep their samples, raise nothing
# ---------------------------------------------------------------------------
def _check_stopped(res, t_final, dt, statuses):
    assert res.status in statuses, (res.status, res.message)
    assert not res.ok
    n = res.t.size
    assert 1 <= n < int(round(t_final / dt)) + 1
    for name in ARRAY_NAMES:
        arr = getattr(res, name)
        assert arr.shape[0] == n, name
        assert np.isfinite(arr).all(), name
    assert res.t_stop == pytest.approx(res.t[-1])
    assert res.status in res.message and f"kept {n} samples" in res.message


def test_printed_anftsmc_diverges_with_status():
    res = ft.simulate(TRUE, ANFTSMC(model=NOMINAL, sign_convention="printed"), REF, q0=Q0, t_final=5.0,
                      dt=1e-3, disturbance=PaperDisturbance(), bound=50.0)
    _check_stopped(res, 5.0, 1e-3, ("diverged", "non-finite"))
    assert res.t_stop < 1.0  # docs/paper-notes.md: it diverges in well under a second
    last = max(np.abs(res.q[-1]).max(), np.abs(res.dq[-1]).max())
    assert last <= 50.0  # the kept samples are the ones inside the bound


def test_bound_exceeded_is_diverged():
    # a constant 4e5 N m disturbance pushes CTC's equilibrium error to ~M0^-1 d / Kp ~ 200 rad
    res = ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, q0=Q0, t_final=20.0, dt=1e-3,
                      disturbance=SinusoidalDisturbance(amplitude=(0.0, 0.0), offset=(4e5, -4e5)),
                      bound=100.0)
    _check_stopped(res, 20.0, 1e-3, ("diverged",))
    assert "bound=100" in res.message


def test_overflow_is_non_finite():
    res = ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, q0=Q0, t_final=1.0, dt=1e-3,
                      disturbance=CallableDisturbance(lambda t: np.array([1e307, -1e307]), 2),
                      bound=1e300)
    _check_stopped(res, 1.0, 1e-3, ("non-finite",))


def test_diverged_result_round_trips(tmp_path):
    res = ft.simulate(TRUE, ANFTSMC(model=NOMINAL, sign_convention="printed"), REF, q0=Q0, t_final=3.0,
                      dt=1e-3, bound=50.0)
    back = Result.load(res.save(tmp_path / "div.npz"))
    assert back.status == res.status and back.message == res.message and back.t_stop == res.t_stop
    np.testing.assert_array_equal(back.q, res.q)


# ---------------------------------------------------------------------------
# results on disk
# ---------------------------------------------------------------------------
def test_result_save_load_round_trip(tmp_path):
    res = ft.simulate(TRUE, AdaptiveFTNSM(model=NOMINAL, uv="corless"), REF, q0=Q0, t_final=0.5, dt=1e-3,
                      disturbance=PaperDisturbance())
    path = res.save(tmp_path / "run.npz")
    with np.load(path, allow_pickle=False) as data:
        assert set(data.files) == {"t", "q", "dq", "q_ref", "dq_ref", "tau", "controller_state", "metadata"}
        meta = json.loads(str(data["metadata"]))
    assert meta["status"] == "ok"
    assert meta["settings"]["options"]["uv"] == "corless"
    assert meta["settings"]["dt"] == 1e-3 and meta["settings"]["hold"] == "stage"
    back = Result.load(path)
    for name in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.q.shape == (501, 2) and back.controller_state.shape == (501, 2)
    assert back.status == "ok" and back.t_stop == res.t_stop
    assert back.settings["controller"] == "ftnsm"
    assert back.settings["gains"]["Gamma"] == 0.01


def test_load_rejects_other_files(tmp_path):
    p = tmp_path / "other.npz"
    np.savez(p, t=np.zeros(3))
    with pytest.raises(ValueError, match="not a fixedtime result file"):
        Result.load(p)


def test_result_arrays_are_read_only():
    res = ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, q0=Q0, t_final=0.01, dt=1e-3)
    with pytest.raises(ValueError):
        res.q[0, 0] = 1.0


# ---------------------------------------------------------------------------
# argument validation
# ---------------------------------------------------------------------------
def _run(**kw):
    base = dict(q0=Q0, t_final=0.1, dt=1e-3)
    base.update(kw)
    return ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, **base)


@pytest.mark.parametrize("kw,exc,pattern", [
    (dict(dt=0.0), ValueError, r"dt must be > 0, got 0\.0"),
    (dict(dt=-1e-3), ValueError, r"dt must be > 0"),
    (dict(dt=math.nan), ValueError, r"dt must be finite"),
    (dict(dt="1e-3"), TypeError, r"dt must be a real number"),
    (dict(t_final=5e-4), ValueError, r"t_final must be >= dt"),
    (dict(t_final=-1.0), ValueError, r"t_final must be >= dt"),
    (dict(t_final=0.1005), ValueError, r"t_final .* must be a whole number of steps dt"),
    (dict(q0=np.zeros(3)), ValueError, r"q0 must have length 2 \(one entry per joint\), got shape \(3,\)"),
    (dict(q0=np.zeros((2, 1))), ValueError, r"q0 must have length 2"),
    (dict(q0=[0.0, math.nan]), ValueError, r"q0 must be finite"),
    (dict(dq0=[0.0]), ValueError, r"dq0 must have length 2"),
    (dict(hold="foh"), ValueError, r"hold must be one of 'stage', 'zoh'; got 'foh'"),
    (dict(anti_windup="clamp"), ValueError, r"anti_windup must be one of 'none', 'freeze'"),
    (dict(bound=0.0), ValueError, r"bound must be > 0"),
    (dict(control_period=1.5e-3), ValueError, r"control_period .* must be a positive whole multiple of dt"),
    (dict(delay=True), ValueError, r"delay needs a sampled controller"),
    (dict(torque_limit=[10.0, -1.0]), ValueError, r"torque_limit must be > 0 for every joint"),
    (dict(seed=-1), ValueError, r"seed must be .*integer.*got -1"),
    (dict(xc0=[1.0]), ValueError, r"xc0 must have length 0"),
    (dict(tfinal=1.0), TypeError, r"unexpected keyword argument 'tfinal'"),
    (dict(solver="rk45"), TypeError, r"unexpected keyword argument 'solver'"),
])
def test_simulate_validation(kw, exc, pattern):
    with pytest.raises(exc, match=pattern):
        _run(**kw)


def test_simulate_positional_and_part_checks():
    with pytest.raises(TypeError, match="positional"):
        ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, Q0, t_final=0.1)
    with pytest.raises(TypeError, match="controller must be a fixedtime controller"):
        ft.simulate(TRUE, object(), REF, q0=Q0, t_final=0.1)
    with pytest.raises(TypeError, match="reference must be a fixedtime Reference"):
        ft.simulate(TRUE, ComputedTorque(model=NOMINAL), lambda t: t, q0=Q0, t_final=0.1)
    with pytest.raises(ValueError, match="reference has 3 degrees of freedom but the plant has 2"):
        ft.simulate(TRUE, ComputedTorque(model=NOMINAL), ConstantReference((0.0, 0.0, 0.0)), q0=Q0,
                    t_final=0.1)
    with pytest.raises(TypeError, match="missing .* required keyword-only argument"):
        ft.simulate(TRUE, ComputedTorque(model=NOMINAL), REF, t_final=0.1)


# ---------------------------------------------------------------------------
# hold modes
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("ctrl", [ComputedTorque(model=NOMINAL), AdaptiveFTNSM(model=NOMINAL),
                                  ANFTSMC(model=NOMINAL)], ids=["ctc", "ftnsm", "anftsmc"])
def test_stage_and_zoh_both_run(ctrl):
    kw = dict(q0=Q0, t_final=2.0, dt=1e-3, disturbance=PaperDisturbance())
    stage = ft.simulate(TRUE, ctrl, REF, hold="stage", **kw)
    zoh = ft.simulate(TRUE, ctrl, REF, hold="zoh", **kw)
    assert stage.ok and zoh.ok
    assert stage.settings["hold"] == "stage" and zoh.settings["hold"] == "zoh"
    assert not np.array_equal(stage.q, zoh.q)  # holding the torque over a step changes the motion...
    assert np.abs(stage.q - zoh.q).max() < 1e-2  # ...by little at 1 ms
    # the first sample uses the same initial torque in both modes
    np.testing.assert_array_equal(stage.tau[0], zoh.tau[0])


def test_zoh_holds_the_torque_over_the_control_period():
    ctrl = AdaptiveFTNSM(model=NOMINAL)
    res = ft.simulate(TRUE, ctrl, REF, q0=Q0, t_final=0.2, dt=1e-3, control_period=5e-3,
                      disturbance=PaperDisturbance())
    assert res.settings["hold"] == "zoh"
    tau = res.tau[:200].reshape(40, 5, 2)
    assert np.all(tau == tau[:, :1, :])  # constant within each period
    assert np.all(np.abs(np.diff(tau[:, 0, :], axis=0)).max(axis=1) > 0)  # and updated each period
    # the torque at each tick is the law evaluated at the sampled state
    for k in (0, 35, 100, 175):
        kk = k - k % 5
        ref = REF(res.t[kk])
        tau_k, _ = ctrl.output(res.t[kk], res.q[kk], res.dq[kk], ref, res.controller_state[kk])
        np.testing.assert_allclose(res.tau[k], tau_k, rtol=1e-12, atol=1e-12)


def test_stage_torque_is_the_law_at_each_sample():
    ctrl = ANFTSMC(model=NOMINAL)
    res = ft.simulate(TRUE, ctrl, REF, q0=Q0, t_final=0.5, dt=1e-3, disturbance=PaperDisturbance())
    for k in (0, 1, 123, 499):
        tau_k, _ = ctrl.output(res.t[k], res.q[k], res.dq[k], REF(res.t[k]), res.controller_state[k])
        np.testing.assert_allclose(res.tau[k], tau_k, rtol=1e-12, atol=1e-12)


def test_zoh_controller_state_is_forward_euler():
    """A sampled controller advances its state by dt * dxc(sample k) between ticks."""
    ctrl = AdaptiveFTNSM(model=NOMINAL)
    res = ft.simulate(TRUE, ctrl, REF, q0=Q0, t_final=0.3, dt=1e-3, hold="zoh", disturbance=PaperDisturbance())
    for k in (0, 17, 150, 298):
        _, dxc = ctrl.output(res.t[k], res.q[k], res.dq[k], REF(res.t[k]), res.controller_state[k])
        np.testing.assert_allclose(res.controller_state[k + 1], res.controller_state[k] + 1e-3 * dxc,
                                   rtol=1e-13, atol=1e-16)


def test_stage_controller_state_follows_its_derivative():
    """With hold='stage' the adaptive estimates are RK4-integrated with the plant: a central
    difference of the recorded state equals the law's dxc at the sample."""
    ctrl = AdaptiveFTNSM(model=NOMINAL)
    res = ft.simulate(TRUE, ctrl, REF, q0=Q0, t_final=0.5, dt=1e-3)
    x = res.controller_state
    for k in (50, 200, 450):
        _, dxc = ctrl.output(res.t[k], res.q[k], res.dq[k], REF(res.t[k]), x[k])
        fd = (x[k + 1] - x[k - 1]) / 2e-3
        np.testing.assert_allclose(fd, dxc, rtol=1e-4, atol=1e-8)


# ---- the time grid kept between runs ----------------------------------------------------------
def test_the_closed_forms_grid_is_kept_for_the_next_run_and_nothing_else_is():
    """Two runs of the paper's reference on one grid share its arrays (read-only, the same
    values a new evaluation gives); another grid, a subclass and a user's function are
    evaluated afresh, so a function whose values change between runs is seen changing."""
    from fixedtime.simulate import prepare

    s = paper_case(1)
    c = ComputedTorque(s.model)
    a = prepare(s.plant, c, s.reference, disturbance=s.disturbance, t_final=0.2)
    b = prepare(s.plant, c, s.reference, disturbance=s.disturbance, t_final=0.2)
    assert a.ref_q is b.ref_q and a.dist is b.dist and not a.ref_q.flags.writeable
    tg = 0.5 * 1e-3 * np.arange(2 * a.N + 1)
    assert np.array_equal(a.ref_q, s.reference.evaluate(tg)[0]) and np.array_equal(a.dist, s.disturbance.evaluate(tg))
    other = prepare(s.plant, c, s.reference, disturbance=s.disturbance, t_final=0.2, dt=5e-4)
    assert other.ref_q is not a.ref_q and other.N == 2 * a.N

    class Shifted(type(s.reference)):  # a subclass may evaluate otherwise: never kept
        def evaluate(self, t):
            q, dq, ddq = super().evaluate(t)
            return q + 1.0, dq, ddq

    sub = prepare(s.plant, c, Shifted(), disturbance=s.disturbance, t_final=0.2)
    assert np.array_equal(sub.ref_q, a.ref_q + 1.0)

    calls = []

    def fn(t):
        calls.append(t)
        return ([0.1 * len(calls), 0.0], [0.0, 0.0], [0.0, 0.0])

    ref = CallableReference(fn, n_dof=2)
    r1 = simulate(s.plant, c, ref, q0=s.q0, t_final=0.01)
    r2 = simulate(s.plant, c, ref, q0=s.q0, t_final=0.01)
    assert r2.q_ref[0, 0] > r1.q_ref[-1, 0]  # evaluated again: the function's new values


def test_a_result_owns_arrays_no_later_run_writes():
    s = paper_case(1)
    c = ComputedTorque(s.model)
    r1 = simulate(s.plant, c, s.reference, q0=s.q0, t_final=0.1, disturbance=s.disturbance)
    q1, ref1 = r1.q.copy(), r1.q_ref.copy()
    simulate(s.plant, c, s.reference, q0=s.q0 + 0.1, t_final=0.1, disturbance=s.disturbance)
    assert np.array_equal(r1.q, q1) and np.array_equal(r1.q_ref, ref1)
    assert not r1.q.flags.writeable and not r1.q_ref.flags.writeable
