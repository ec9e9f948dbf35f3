"""simulate_batch against single runs and against metrics recomputed with numpy
from full trajectories (definitions of BatchResult's docstring)."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import fixedtime as ft
from fixedtime.controllers.factory import make_controller
from fixedtime.paper import paper_case

S = paper_case(1)
T = 2.0
WINDOW = (0.5, 2.0)
TOLS = (0.1, 0.01, 0.001)
BAND = 0.05


def _ctrl(name):
    return make_controller(name, S.model, {})


def _fields(b):
    names = ["status", "t_stop", "rms_error", "max_error", "convergence_time", "effort", "peak_tau", "tv_tau",
             "sigma_time", "t", "q", "dq", "tau", "controller_state", "q_ref", "dq_ref", "sigma_norm"]
    return {k: getattr(b, k) for k in names}


def _assert_same(a, b):
    fa, fb = _fields(a), _fields(b)
    for k in fa:
        if fa[k] is None:
            assert fb[k] is None, k
        else:
            assert np.array_equal(fa[k], fb[k], equal_nan=fa[k].dtype.kind == "f"), k


@pytest.mark.parametrize("name", ["ctc", "anftsmc", "ftnsm"])
@pytest.mark.parametrize("kw", [dict(), dict(hold="zoh", control_period=2e-3, torque_limit=[40.0, 15.0],
                                             anti_windup="freeze", noise_q=1e-4, noise_dq=1e-3, seed=7)])
def test_batch_of_one_equals_simulate_bit_for_bit(name, kw):
    c = _ctrl(name)
    r = ft.simulate(S.plant, c, S.reference, q0=S.q0, t_final=T, disturbance=S.disturbance, **kw)
    b = ft.simulate_batch(S.plant, c, S.reference, q0=S.q0[None], t_final=T, disturbance=S.disturbance,
                          window=WINDOW, save_every=1, **kw)
    rb = b.run(0)
    assert rb.status == r.status == "ok"
    for f in ("t", "q", "dq", "tau", "controller_state", "q_ref", "dq_ref", "sigma_norm"):
        assert np.array_equal(getattr(rb, f), getattr(r, f)), f


def _numpy_metrics(r, window, tols, band):
    """The BatchResult definitions, written out with numpy on one full trajectory."""
    t, e, tau = r.t, r.q - r.q_ref, r.tau
    dt = t[1] - t[0]
    ok = r.status == "ok"
    w = (t >= window[0] - 1e-9 * dt) & (t <= min(window[1], t[-1]) + 1e-9 * dt)
    out = {}
    out["rms_error"] = np.sqrt(np.mean(e[w] ** 2, axis=0)) if ok else np.full(2, np.inf)
    out["max_error"] = np.abs(e[w]).max(axis=0) if ok else np.full(2, np.inf)
    conv = np.empty((len(tols), 2))
    for m, tol in enumerate(tols):
        for i in range(2):
            bad = np.flatnonzero(np.abs(e[:, i]) > tol)
            if not ok or (bad.size and bad[-1] == len(t) - 1):
                conv[m, i] = np.inf
            elif bad.size == 0:
                conv[m, i] = t[0]
            else:
                conv[m, i] = t[bad[-1] + 1]
    out["convergence_time"] = conv
    out["effort"] = np.array([np.sum(0.5 * dt * (tau[1:, i] ** 2 + tau[:-1, i] ** 2)) for i in range(2)])
    out["peak_tau"] = np.abs(tau).max(axis=0)
    idx = np.flatnonzero(w)
    out["tv_tau"] = np.abs(np.diff(tau[idx], axis=0)).sum(axis=0) / ((idx[-1] - idx[0]) * dt)
    sig = r.sigma_norm
    if (sig < 0).all():
        out["sigma_time"] = np.nan
    else:
        bad = np.flatnonzero(sig > band)
        out["sigma_time"] = (np.inf if not ok or (bad.size and bad[-1] == len(t) - 1)
                             else t[0] if bad.size == 0 else t[bad[-1] + 1])
    return out


@pytest.mark.parametrize("name", ["ctc", "ftnsm"])
def test_batch_metrics_equal_numpy_metrics_of_each_full_trajectory(name):
    c = _ctrl(name)
    rng = np.random.default_rng(1)
    B = 3
    q0 = S.q0 + rng.uniform(-0.3, 0.3, (B, 2))
    _, g, _ = c.kernel_spec()
    gains = np.tile(g, (B, 1)) * rng.uniform(0.8, 1.2, (B, g.size))
    # perturbed exponents are not valid FTNSM gains: hand them to the kernel unchecked
    b = ft.simulate_batch(S.plant, c, S.reference, q0=q0, t_final=T, disturbance=S.disturbance, gains=gains,
                          check_gains=False,
                          window=WINDOW, tolerances=TOLS, sigma_band=BAND)
    assert b.q is None and b.size == B
    assert np.isfinite(b.convergence_time[:, 0]).all()  # the 0.1 rad band is reached: a real check
    for k in range(B):
        single = ft.simulate_batch(S.plant, c, S.reference, q0=q0[k:k + 1], t_final=T, disturbance=S.disturbance,
                                   gains=gains[k], window=WINDOW, tolerances=TOLS, sigma_band=BAND, save_every=1,
                                   check_gains=False)
        r = single.run(0)
        ref = _numpy_metrics(r, WINDOW, TOLS, BAND)
        for f in ("max_error", "convergence_time", "peak_tau"):
            assert np.array_equal(getattr(b, f)[k], ref[f]), f
        for f in ("rms_error", "effort", "tv_tau"):
            np.testing.assert_allclose(getattr(b, f)[k], ref[f], rtol=1e-12, err_msg=f)
        if name == "ctc":
            assert np.isnan(b.sigma_time[k]) and np.isnan(ref["sigma_time"])
        else:
            assert b.sigma_time[k] == ref["sigma_time"]
        assert b.t_stop[k] == T and b.status[k] == "ok"
        # and the library's own metric functions agree
        from fixedtime import metrics

        np.testing.assert_allclose(metrics.rms_error(r, window=WINDOW), b.rms_error[k], rtol=1e-12)
        np.testing.assert_allclose(metrics.max_error(r, window=WINDOW), b.max_error[k], rtol=0)
        np.testing.assert_allclose(metrics.peak_torque(r), b.peak_tau[k], rtol=0)


def test_diverging_runs_get_their_status_and_the_others_are_unharmed():
    c = _ctrl("ctc")
    _, g, _ = c.kernel_spec()  # [Kp1, Kp2, Kd1, Kd2]
    B = 5
    q0 = np.tile(S.q0, (B, 1)) + 0.05 * np.arange(B)[:, None]
    dq0 = np.zeros((B, 2))
    dq0[3] = [200.0, 0.0]  # beyond bound at once
    gains = np.tile(g, (B, 1))
    gains[1] = [-200.0, -200.0, 20.0, 20.0]  # positive feedback: leaves bound within the horizon
    kw = dict(t_final=T, disturbance=S.disturbance, window=WINDOW, bound=50.0)
    b = ft.simulate_batch(S.plant, c, S.reference, q0=q0, dq0=dq0, gains=gains, save_every=1, check_gains=False, **kw)
    assert b.status.tolist() == ["ok", "diverged", "ok", "diverged", "ok"]
    assert b.t_stop[3] == 0.0 and 0.0 < b.t_stop[1] < T
    for k in (1, 3):
        assert np.isinf(b.rms_error[k]).all() and np.isinf(b.convergence_time[k]).all()
        assert b.run(k).status == "diverged" and b.run(k).t[-1] == b.t_stop[k]
    for k in (0, 2, 4):
        one = ft.simulate_batch(S.plant, c, S.reference, q0=q0[k:k + 1], dq0=dq0[k], gains=gains[k],
                                save_every=1, check_gains=False, **kw)
        for f, v in _fields(one).items():
            if f in ("t", "q_ref", "dq_ref"):
                assert np.array_equal(getattr(b, f), v), f
            elif f == "status":
                assert b.status[k] == v[0]
            else:
                assert np.array_equal(getattr(b, f)[k], v[0], equal_nan=True), f


def _chunk_case():
    c = _ctrl("ftnsm")
    rng = np.random.default_rng(3)
    B = 7
    q0 = S.q0 + rng.uniform(-0.2, 0.2, (B, 2))
    return c, dict(q0=q0, t_final=0.5, disturbance=S.disturbance, window=(0.0, 0.5), save_every=10,
                   noise_q=1e-4, seed=11)


def test_process_pool_chunks_equal_in_process_bit_for_bit():
    c, kw = _chunk_case()
    ref = ft.simulate_batch(S.plant, c, S.reference, **kw)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        got = ft.simulate_batch(S.plant, c, S.reference, executor=ex, chunk_size=2, **kw)
    _assert_same(ref, got)


def test_fork_process_pool_after_an_in_process_batch_works():
    # The in-process batch may run on a pool of threads (fixedtime.set_threads); a
    # forked worker copies the process without them. A chunk on an executor runs the
    # engine on one thread, which this checks with "fork" after an in-process batch.
    c, kw = _chunk_case()
    ref = ft.simulate_batch(S.plant, c, S.reference, **kw)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as ex:
        got = ft.simulate_batch(S.plant, c, S.reference, executor=ex, chunk_size=2, **kw)
    _assert_same(ref, got)


def test_thread_pool_chunks_equal_in_process_bit_for_bit():
    c, kw = _chunk_case()
    ref = ft.simulate_batch(S.plant, c, S.reference, **kw)
    with ThreadPoolExecutor(2) as ex:
        got = ft.simulate_batch(S.plant, c, S.reference, executor=ex, chunk_size=3, **kw)
    _assert_same(ref, got)


def test_metrics_mode_keeps_no_trajectories_and_says_how_to_get_them():
    b = ft.simulate_batch(S.plant, _ctrl("ctc"), S.reference, q0=S.q0[None], t_final=0.1, window=(0.0, 0.1))
    assert b.q is None and b.tau is None
    with pytest.raises(ValueError, match="save_every"):
        b.run(0)


@pytest.mark.parametrize("kw, match", [(dict(save_every=-1), "save_every"), (dict(chunk_size=0), "chunk_size"),
                                       (dict(tolerances=()), "tolerances"), (dict(window=(0.5, 0.2)), "window")])
def test_bad_batch_settings_raise_value_error_naming_them(kw, match):
    with pytest.raises(ValueError, match=match):
        ft.simulate_batch(S.plant, _ctrl("ctc"), S.reference, q0=S.q0[None], t_final=0.1,
                          **({"window": (0.0, 0.1)} | kw))


def test_raw_gain_rows_obey_the_gains_dataclass_rules():
    # Theta1 = 8 is not odd: the same rule FTNSMGains(Theta1=8) enforces
    c = _ctrl("ftnsm")
    g = np.tile(c.kernel_spec()[1], (3, 1))
    g[2, 3 * 2 + 3] = 8.0
    with pytest.raises(ValueError, match=r"gains row 2: Theta1 must be a positive odd integer"):
        ft.simulate_batch(S.plant, c, S.reference, q0=np.tile(S.q0, (3, 1)), t_final=0.1, window=None, gains=g)
    ctc = _ctrl("ctc")
    g = np.tile(ctc.kernel_spec()[1], (2, 1))
    g[1, 0] = -1.0
    with pytest.raises(ValueError, match=r"gains row 1: CTC gain Kp must be positive"):
        ft.simulate_batch(S.plant, ctc, S.reference, q0=np.tile(S.q0, (2, 1)), t_final=0.1, window=None, gains=g)


@pytest.mark.parametrize("gains, n", [(ft.FTNSMGains(), 2), (ft.FTNSMGains(a1=(1.0, 2.0, 3.0), a2=0.5), 3),
                                      (ft.ANFTSMCGains(k=(40.0, 60.0)), 2), (ft.CTCGains(Kp=(100.0, 300.0)), 2)])
def test_gains_from_array_inverts_the_kernel_layout(gains, n):
    arr = gains.as_array(n) if hasattr(gains, "as_array") else np.concatenate(gains.per_joint(n))
    back = type(gains).from_array(arr, n)
    arr2 = back.as_array(n) if hasattr(back, "as_array") else np.concatenate(back.per_joint(n))
    assert np.array_equal(arr, arr2)


@pytest.mark.parametrize("key", ["q0", "dq0"])
def test_rows_of_strings_name_their_argument(key):
    """A batch's initial state given as strings is a ValueError naming the argument and the
    shape it must have, not NumPy's conversion message."""
    s = ft.paper_case(1)
    kw = dict(q0=[[0.1, 0.2], [0.3, 0.4]])
    kw[key] = [["a", "b"], ["c", "d"]]
    with pytest.raises(ValueError, match=rf"{key} must be numbers of shape \(.*2\)"):
        ft.simulate_batch(s.plant, ft.AdaptiveFTNSM(model=s.model), s.reference, t_final=0.01, **kw)
