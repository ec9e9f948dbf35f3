"""The continuous-time verdict: the adaptive Dormand-Prince integrator of the C
engine (fixedtime._dopri) against closed forms (a scalar fixed-time system, the
harmonic oscillator, the dense output on a quartic), its min-step and
divergence outcomes, the compiled closed loop against the plant's and
controller's Python APIs, and case 1 against a fine fixed-step RK4 run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixedtime import paper, simulate
from fixedtime import _dopri as A
from fixedtime.disturbances import PaperDisturbance
from fixedtime.references import PaperReference
from fixedtime.studies.certify import continuous as C


def _reach_time(x0, m, tol):
    """Closed form: x' = -(sig^(1-m) + sig^(1+m)) reaches |x| = tol at
    (atan(|x0|^m) - atan(tol^m)) / m (y = |x|^m obeys y' = -m (1 + y^2))."""
    return (math.atan(abs(x0) ** m) - math.atan(tol ** m)) / m


@pytest.mark.parametrize("m", [0.5, 0.25])
def test_scalar_fixed_time_settling_times_match_the_closed_form(m):
    tol = 1e-3
    starts = [1e-2, -1.0, 1e2, 1e4]
    for x0 in starts:
        T = _reach_time(x0, m, tol)
        r = C.scalar_fixed_time_certificate([x0], m, t_final=T + 0.02, tol=tol, bound_time=math.pi / (2 * m))
        assert r["status"][0] == "settled"
        assert r["settle_time"][0] == pytest.approx(T, rel=1e-6), (x0, m)
        assert r["verdict"][0] == "holds"  # T(x0) < pi / (2m) for every x0
        assert C.aggregate(r["verdict"]) == ("holds", {"holds": 1, "fails": 0, "inconclusive": 0})
        # a bound below the settling time: fails
        r2 = C.scalar_fixed_time_certificate([x0], m, t_final=T + 0.02, tol=tol, bound_time=0.95 * T)
        assert r2["verdict"][0] == "fails" and r2["status"][0] == "settled"
        # never reaching tol within the horizon: not settled, fails
        r3 = C.scalar_fixed_time_certificate([x0], m, t_final=0.9 * T, tol=tol, bound_time=math.pi / (2 * m))
        assert r3["status"][0] == "not_settled" and r3["verdict"][0] == "fails"
        assert r3["settle_time"][0] == math.inf


def test_crossing_located_on_the_dense_output_at_loose_tolerance():
    # at rtol 1e-6 the steps are long; the crossing inside a step comes from the
    # 4th-order dense output and must still match the closed form closely
    m, tol, x0 = 0.5, 0.3, 50.0
    T = _reach_time(x0, m, tol)
    r = C.scalar_fixed_time_certificate([x0], m, t_final=T + 0.5, tol=tol, bound_time=10.0, rtol=1e-6, atol=1e-9)
    assert r["max_step"][0] > 1e-3
    assert r["settle_time"][0] == pytest.approx(T, rel=1e-5)


def _oscillator(h, t1, w=2.0):
    x0 = np.array([1.0, 0.0])
    # rtol, atol huge: every step passes the error test, h_min = h_max pins the step
    res, x, _ = A.integrate(A.SYS_OSCILLATOR, np.array([w]), np.zeros(1, np.int64), np.zeros(1), 0.0, t1, x0,
                            1e3, 1e3, h, h, 10 ** 7, 1e9, 2, 0.5, 0, 0)
    exact = np.array([math.cos(w * t1), -w * math.sin(w * t1)])
    return res, np.abs(x - exact).max()


def test_fifth_order_on_the_harmonic_oscillator():
    errs = []
    for h in (0.04, 0.02, 0.01):
        res, e = _oscillator(h, 4.0)
        assert res[0] == A.ADAPT_OK and res[1] == 4.0
        assert int(res[2]) == round(4.0 / h)
        errs.append(e)
    ratios = [errs[i] / errs[i + 1] for i in range(2)]
    assert all(26.0 < q < 38.0 for q in ratios), ratios  # 2^5 = 32


def test_error_control_meets_the_tolerance_on_the_oscillator():
    w, t1 = 2.0, 5.0
    prev = None
    for rtol in (1e-6, 1e-8, 1e-10):
        res, x, _ = A.integrate(A.SYS_OSCILLATOR, np.array([w]), np.zeros(1, np.int64), np.zeros(1), 0.0, t1,
                                np.array([1.0, 0.0]), rtol, rtol * 1e-3, 1e-12, 1.0, 10 ** 7, 1e9, 2, 0.5, 0, 0)
        exact = np.array([math.cos(w * t1), -w * math.sin(w * t1)])
        err = np.abs(x - exact).max()
        assert res[0] == A.ADAPT_OK
        assert err < 200 * rtol, (rtol, err)
        if prev is not None:  # steps grow like rtol^(-1/5): 100x tighter ~ 2.5x the steps
            assert 1.8 < res[2] / prev < 3.5
        prev = res[2]


def test_min_step_is_inconclusive_never_a_pass():
    # stiff start of the scalar system with a minimum step far too large
    r = C.scalar_fixed_time_certificate([1e4], 0.5, t_final=4.0, tol=1e-3, bound_time=math.pi, h_min=1e-2)
    assert r["status"][0] == "min_step" and r["verdict"][0] == "inconclusive"
    assert r["settle_time"][0] == math.inf
    # the closed loop from 20 rad: the explicit pair needs steps below 1e-10 s within milliseconds
    e0 = np.array([[20 / math.sqrt(2), -20 / math.sqrt(2)]])
    r = C.continuous_certificate(e0, np.zeros((1, 2)), tol=0.1, t_final=1.0)
    assert r["status"][0] == "min_step" and r["verdict"][0] == "inconclusive"
    assert r["t_end"][0] < 1.0 and r["min_step"][0] == pytest.approx(C.CONTINUOUS_H_MIN)
    v, counts = C.aggregate(np.array(["holds", "inconclusive", "holds"]))
    assert v == "inconclusive" and counts == {"holds": 2, "fails": 0, "inconclusive": 1}
    assert C.aggregate(["inconclusive", "fails"])[0] == "fails"


def test_max_steps_is_inconclusive_and_divergence_fails():
    r = C.scalar_fixed_time_certificate([1e2], 0.5, t_final=4.0, tol=1e-3, bound_time=math.pi, max_steps=50)
    assert r["status"][0] == "max_steps" and r["verdict"][0] == "inconclusive"
    # |q| above the divergence bound: diverged, fails
    e0 = np.array([[3.0, 0.0]])
    r = C.continuous_certificate(e0, np.zeros((1, 2)), tol=0.1, t_final=0.5, bound=2.0)
    assert r["status"][0] == "diverged" and r["verdict"][0] == "fails"


def test_compiled_reference_and_disturbance_equal_evaluate():
    # the monitor's reference (27): max_i |q_i - q_ref,i(t)| at q = PaperReference.evaluate
    p, ip, size, ctrl, setup = C.closed_loop_system(norm="max")
    t = np.concatenate([np.linspace(0.0, 30.0, 1201), [1e-7, 0.0125, 123.456, 1e3]])
    qr, dqr, ddqr = PaperReference().evaluate(t)
    d = PaperDisturbance().evaluate(t)
    w = np.zeros(size)
    xc = ctrl.initial_state()
    for k, tk in enumerate(t):
        x = np.concatenate([qr[k], dqr[k], xc])
        assert A.monitor(A.SYS_CLOSED_LOOP, tk, x, p, ip, w) <= 1e-14, tk
    # the right-hand side's reference and disturbance (26): on the reference with zero
    # state, dq' is M^-1 (tau + d - C dq - G) with the controller's tau at that time
    rng = np.random.default_rng(3)
    for k in list(range(0, t.size, 60)) + list(range(t.size - 4, t.size)):
        tk = t[k]
        q = qr[k] + rng.normal(scale=0.1, size=2)
        x = np.concatenate([q, dqr[k], xc])
        ok, dx, _ = A.rhs_once(A.SYS_CLOSED_LOOP, tk, x, p, ip, w)
        assert ok
        tau, _ = ctrl.output(tk, q, dqr[k], (qr[k], dqr[k], ddqr[k]), xc)
        want = setup.plant.forward_dynamics(q, dqr[k], tau + d[k])
        assert np.allclose(dx[2:4], want, rtol=1e-12, atol=1e-12), (tk, dx[2:4], want)


def test_dense_output_is_exact_for_quartic_solutions():
    # y' = f(t) with y a quartic: the stage slopes are f at the stage times, the
    # 5th-order step is exact, and the 4th-order continuous extension is exact too
    def y(t):
        return np.array([t ** 4 - 2 * t ** 3 + t, 3 * t ** 2 - t])

    def f(t):
        return np.array([4 * t ** 3 - 6 * t ** 2 + 1, 6 * t - 1])

    c = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
    for t0, h in ((0.0, 0.5), (0.3, 0.1), (-1.0, 2.0)):
        K = np.array([f(t0 + ci * h) for ci in c])
        for theta in (0.0, 0.1, 0.5, 0.77, 1.0):
            got = A.dense_once(y(t0), y(t0 + h), h, K, theta)
            assert np.allclose(got, y(t0 + theta * h), rtol=1e-13, atol=1e-13), (t0, h, theta)
    # a cubic dense output would miss a quartic: perturbing the last slope changes the result
    K[6, 0] += 1.0
    assert abs(A.dense_once(y(t0), y(t0 + h), h, K, 0.5)[0] - y(t0 + 0.5 * h)[0]) > 1e-3


def test_engine_refuses_bad_arrays_by_name():
    p, ip, size, ctrl, setup = C.closed_loop_system()
    x = np.concatenate([setup.q0, setup.dq0, ctrl.initial_state()])
    with pytest.raises(ValueError, match="w: system 2 needs"):
        A.rhs_once(A.SYS_CLOSED_LOOP, 0.0, x, p, ip, np.zeros(size - 1))
    with pytest.raises(ValueError, match="dimension"):
        A.rhs_once(A.SYS_CLOSED_LOOP, 0.0, x[:-1], p, ip, np.zeros(size))
    with pytest.raises(ValueError, match="p is shorter"):
        A.rhs_once(A.SYS_CLOSED_LOOP, 0.0, x, p[:-1], ip, np.zeros(size))
    with pytest.raises(ValueError, match="unknown system"):
        A.rhs_once(7, 0.0, x, p, ip, np.zeros(size))
    with pytest.raises(ValueError, match="h_min"):
        A.integrate(A.SYS_OSCILLATOR, np.array([1.0]), np.zeros(1, np.int64), np.zeros(1), 0.0, 1.0,
                    np.array([1.0, 0.0]), 1e-6, 1e-9, 1e-2, 1e-3, 100, 1e9, 2, 0.5)
    with pytest.raises(TypeError, match="w must be a float64"):
        A.rhs_once(A.SYS_OSCILLATOR, 0.0, np.array([1.0, 0.0]), np.array([1.0]), np.zeros(1, np.int64),
                   np.zeros(1, np.int32))


@pytest.mark.parametrize("config", ["ftnsm", "ni", "anftsmc", "ctc"])
def test_closed_loop_rhs_equals_plant_and_controller_apis(config):
    p, ip, size, ctrl, setup = C.closed_loop_system(config)
    rng = np.random.default_rng(1)
    for t in (0.0, 0.37, 2.5):
        q = setup.reference(t)[0] + rng.normal(scale=0.5, size=2)
        dq = rng.normal(scale=0.5, size=2)
        xc = np.abs(rng.normal(size=ctrl.n_state)) if t else ctrl.initial_state()
        x = np.concatenate([q, dq, xc])
        ok, dx, peak = A.rhs_once(A.SYS_CLOSED_LOOP, t, x, p, ip, np.zeros(size))
        assert ok
        tau, dxc = ctrl.output(t, q, dq, setup.reference(t), xc)
        ddq = setup.plant.forward_dynamics(q, dq, tau + setup.disturbance(t))
        want = np.concatenate([dq, ddq, dxc])
        assert np.allclose(dx, want, rtol=1e-12, atol=1e-12), (config, t, dx, want)
        assert peak == pytest.approx(np.abs(tau).max(), rel=1e-13)


def test_case1_holds_and_settles_as_a_fine_fixed_step_run():
    setup = paper.paper_case(1)
    qd, dqd, _ = setup.reference(0.0)
    e0, de0 = (setup.q0 - qd)[None], (setup.dq0 - dqd)[None]
    tol, t_final, dt = 0.1, 2.0, 1e-4
    r = C.continuous_certificate(e0, de0, tol=tol, t_final=t_final)
    assert r["verdict"][0] == "holds" and r["status"][0] == "settled"
    assert r["bound_time"] == pytest.approx(C.theorem1_bound_time())
    from fixedtime.controllers.factory import make_controller

    ctrl = make_controller("ftnsm", setup.model, {"surface": "ftnsm"})
    run = simulate(setup.plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0, t_final=t_final, dt=dt,
                   disturbance=setup.disturbance, hold="stage")
    err = np.linalg.norm(run.q - run.q_ref, axis=1)
    bad = np.nonzero(err > tol)[0]
    T_fixed = run.t[bad[-1] + 1]
    assert abs(r["settle_time"][0] - T_fixed) <= 3 * dt, (r["settle_time"][0], T_fixed)
    assert r["peak_torque"][0] == pytest.approx(np.abs(run.tau).max(), rel=1e-2)
    # the max norm (the fixed-step certificate's reducer) settles no later than the 2-norm
    rm = C.continuous_certificate(e0, de0, tol=tol, t_final=t_final, norm="max")
    assert rm["settle_time"][0] <= r["settle_time"][0]


def test_bad_inputs_are_named():
    z = np.zeros((1, 2))
    with pytest.raises(ValueError, match="config"):
        C.continuous_certificate(z, z, config="pid")
    with pytest.raises(ValueError, match="e0"):
        C.continuous_certificate(np.zeros((1, 3)), z)
    with pytest.raises(ValueError, match="same shape"):
        C.continuous_certificate(np.zeros((2, 2)), z)
    with pytest.raises(ValueError, match="h_min"):
        C.continuous_certificate(z, z, h_min=1.0, h_max=0.1)
    with pytest.raises(ValueError, match="tol"):
        C.continuous_certificate(z, z, tol=0.0)
    with pytest.raises(ValueError, match="max_steps"):
        C.continuous_certificate(z, z, max_steps=0)
    with pytest.raises(ValueError, match="norm"):
        C.continuous_certificate(z, z, norm="inf")
    with pytest.raises(ValueError, match="verdict"):
        C.aggregate(["holds", "maybe"])
    with pytest.raises(ValueError, match="at least one"):
        C.aggregate([])
