"""Metrics on hand-made signals with known answers (closed forms typed here)."""

import math

import numpy as np
import pytest

from fixedtime import metrics as M
from fixedtime.results import Result

DT = 1e-3


def make(t, e, tau=None, status="ok"):
    """A two-joint Result whose error is ``e`` (q_ref = 0) and torque ``tau``."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    if e.ndim == 1:
        e = np.stack([e, 0.5 * e], axis=1)
    tau = np.zeros_like(e) if tau is None else np.asarray(tau, float)
    if tau.ndim == 1:
        tau = np.stack([tau, -tau], axis=1)
    z = np.zeros_like(e)
    return Result(t=t, q=e, dq=z, q_ref=z, dq_ref=z, tau=tau, controller_state=np.zeros((t.size, 0)),
                  status=status, t_stop=float(t[-1]), wall_time=0.25)


def grid(T, t0=0.0):
    return t0 + DT * np.arange(int(round(T / DT)) + 1)


# ---- a step -------------------------------------------------------------------------
def step_result():
    t = grid(2.0)
    e = np.where(t < 1.0 - 1e-12, 0.2, 0.0)
    return t, make(t, e)


def test_step_rms_max_and_window_is_inclusive():
    t, r = step_result()
    # window [0, 2]: 2001 samples, the 1000 samples t = 0 .. 0.999 carry 0.2
    assert M.rms_error(r, (0.0, 2.0)) == pytest.approx([0.2 * math.sqrt(1000 / 2001), 0.1 * math.sqrt(1000 / 2001)])
    assert M.max_error(r, (0.0, 2.0)) == pytest.approx([0.2, 0.1])
    # window [0.999, 1.0] holds exactly two samples, one on each side of the step
    assert M.rms_error(r, (0.999, 1.0))[0] == pytest.approx(0.2 / math.sqrt(2))
    assert M.max_error(r, (1.0, 2.0)) == pytest.approx([0.0, 0.0])


def test_step_convergence_time_is_the_sample_after_the_last_violation():
    t, r = step_result()
    assert M.convergence_time(r, 0.1) == pytest.approx([1.0, 0.0])     # joint 2 sits at 0.1 = tol
    assert M.convergence_time(r, 0.2) == pytest.approx([0.0, 0.0])      # |e| <= tol counts as converged
    ct = M.convergence_time(r, [0.15, 0.05, 0.5])
    assert ct.shape == (3, 2)
    assert ct.tolist() == [[1.0, 0.0], [1.0, 1.0], [0.0, 0.0]]


def test_convergence_inf_when_violated_at_the_last_sample_or_failed():
    t = grid(1.0, t0=2.0)
    e = np.where(t > 2.5, 1.0, 0.0)
    r = make(t, e)
    assert np.isinf(M.convergence_time(r, 0.1)).all()
    assert M.convergence_time(make(t, np.zeros_like(t)), 0.1).tolist() == [2.0, 2.0]   # never: t0
    failed = make(t, np.zeros_like(t), status="diverged")
    assert np.isinf(M.convergence_time(failed, 0.1)).all()
    assert np.isinf(M.rms_error(failed, None)).all() and np.isinf(M.max_error(failed, None)).all()


def test_step_iae_ise_trapezoid():
    t, r = step_result()
    # trapezoid: 0.999 s at 0.2 plus one interval that ramps 0.2 -> 0
    assert M.iae(r)[0] == pytest.approx(0.2 * 0.999 + 0.5 * DT * 0.2)
    assert M.ise(r)[0] == pytest.approx(0.04 * 0.999 + 0.5 * DT * 0.04)
    assert M.iae(r, (1.0, 2.0)).tolist() == [0.0, 0.0]


# ---- a decaying exponential ---------------------------------------------------------
def test_decaying_exponential():
    A, tc, T = 0.3, 0.5, 10.0
    t = grid(T)
    r = make(t, A * np.exp(-t / tc))
    for tol in (0.1, 0.01, 1e-3):
        exact = tc * math.log(A / tol)
        got = M.convergence_time(r, tol)[0]
        assert exact < got <= exact + DT + 1e-12
    assert M.iae(r)[0] == pytest.approx(A * tc * (1 - math.exp(-T / tc)), rel=1e-5)
    assert M.ise(r)[0] == pytest.approx(A * A * tc / 2 * (1 - math.exp(-2 * T / tc)), rel=1e-5)
    w = (1.0, 3.0)
    a, b = w
    mean_sq = A * A * tc / 2 * (math.exp(-2 * a / tc) - math.exp(-2 * b / tc)) / (b - a)
    assert M.rms_error(r, w)[0] == pytest.approx(math.sqrt(mean_sq), rel=2e-3)
    assert M.max_error(r, w)[0] == pytest.approx(A * math.exp(-a / tc))


# ---- torques ------------------------------------------------------------------------
def test_effort_peak_and_total_variation_of_a_sine():
    T = 4.0
    t = grid(T)
    tau = 3.0 * np.sin(2 * np.pi * 1.0 * t)
    r = make(t, np.zeros_like(t), tau)
    assert M.control_effort(r) == pytest.approx([9.0 * T / 2] * 2, rel=1e-9)
    assert M.peak_torque(r) == pytest.approx([3.0, 3.0])
    # each period travels 4 amplitudes; the peaks fall on samples (t = 0.25 + k/2)
    assert M.total_variation_rate(r, (0.0, 2.0)) == pytest.approx([12.0, 12.0], rel=1e-9)
    const = make(t, np.zeros_like(t), np.full_like(t, -2.0))
    assert M.control_effort(const)[0] == pytest.approx(4.0 * T)
    assert M.total_variation_rate(const, None).tolist() == [0.0, 0.0]
    assert M.total_variation_rate(const, (1.0, 1.0)).tolist() == [0.0, 0.0]   # one sample


def test_high_frequency_rms_of_pure_tones():
    t = grid(30.0)
    hi = 0.3 * np.sin(2 * np.pi * 50.0 * t)
    lo = 2.0 * np.sin(2 * np.pi * 1.0 * t) + 5.0 + 1.5 * np.cos(2 * np.pi * 15.0 * t)
    r = make(t, np.zeros_like(t), np.stack([hi + lo, lo], axis=1))
    got = M.high_frequency_rms(r, 20.0, (5.0, 30.0))
    assert got[0] == pytest.approx(0.3 / math.sqrt(2), rel=2e-3)
    assert got[1] < 1e-3 * 0.3
    # the same tone is all "high" for a cut-off below it and absent above it
    assert M.high_frequency_rms(r, 60.0, (5.0, 30.0))[0] < 1e-3
    # a slow ramp (non-periodic window) does not leak into high frequencies
    ramp = make(t, np.zeros_like(t), 10.0 * t)
    assert M.high_frequency_rms(ramp, 20.0, (5.0, 30.0))[0] < 1e-9
    with pytest.raises(ValueError, match="cutoff"):
        M.high_frequency_rms(r, -1.0)


def test_summarize_and_wall_time():
    t = grid(6.0)
    r = make(t, 0.1 * np.exp(-t), np.sin(t))
    s = M.summarize(r)
    assert s["window"] == [5.0, 6.0]                 # clipped to the run
    assert s["rms_error"] == pytest.approx(M.rms_error(r, (5.0, 6.0)).tolist())
    assert s["convergence_time"]["0.01"] == pytest.approx(M.convergence_time(r, 0.01).tolist())
    assert s["wall_time"] == 0.25 and M.wall_time(r) == 0.25
    assert set(s) >= {"iae", "ise", "effort", "peak_tau", "tv_rate", "hf_rms", "max_error", "status", "t_stop"}
    short = M.summarize(make(grid(2.0), np.zeros(2001)))
    assert short["window"] is None and all(math.isnan(x) for x in short["rms_error"])


def test_bad_arguments_are_named():
    t, r = step_result()
    with pytest.raises(ValueError, match="window"):
        M.rms_error(r, (10.0, 20.0))
    with pytest.raises(ValueError, match="window"):
        M.rms_error(r, (2.0, 1.0))
    with pytest.raises(TypeError, match="window"):
        M.max_error(r, 5.0)
    with pytest.raises(ValueError, match="tol"):
        M.convergence_time(r, -0.1)


@pytest.mark.parametrize("window,exc", [((0.5,), TypeError), (5, TypeError), ("ab", TypeError),
                                        ((1.0, 0.5), ValueError), ((np.nan, 1.0), ValueError),
                                        (("a", 1.0), TypeError)])
def test_summarize_and_clip_window_follow_the_metrics_window_rule(window, exc):
    """summarize clips its window to the run; it must refuse the windows every windowed
    metric refuses (a reversed window used to pass, a 1-tuple raised IndexError)."""
    t, r = step_result()
    with pytest.raises(exc, match="window"):
        M.rms_error(r, window)
    with pytest.raises(exc, match="window"):
        M.summarize(r, window=window)
    with pytest.raises(exc, match="window"):
        M.clip_window(r, window)


def test_high_frequency_rms_can_leave_out_a_band():
    t = grid(30.0)
    tau = 0.5 * np.sin(2 * np.pi * 100.0 * t) + 0.2 * np.sin(2 * np.pi * 40.0 * t)
    r = make(t, np.zeros_like(t), tau)
    assert M.high_frequency_rms(r, 20.0, (5.0, 30.0))[0] == pytest.approx(math.sqrt(0.25 + 0.04) / math.sqrt(2),
                                                                          rel=2e-3)
    assert M.high_frequency_rms(r, 20.0, (5.0, 30.0), M.DISTURBANCE_BANDS)[0] == pytest.approx(
        0.2 / math.sqrt(2), rel=2e-3)


# --- reducers over joints --------------------------------------------------------------
def test_every_metric_takes_a_named_reducer():
    import math

    from fixedtime import metrics as M

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 2.0 + 1e-12, 1e-3)
    tau = rng.standard_normal((t.size, 2)) + np.array([3.0, -1.0])
    err = 0.1 * rng.standard_normal((t.size, 2))
    r = M.trace(t, tau, error=err)
    w = (0.5, 2.0)
    calls = [(M.rms_error, (w,)), (M.max_error, (w,)), (M.iae, ()), (M.ise, ()), (M.control_effort, ()),
             (M.peak_torque, ()), (M.torque_rms, (w,)), (M.total_variation_rate, (w,)),
             (M.high_frequency_rms, (20.0, w)), (M.convergence_time, (0.05,))]
    for fn, args in calls:
        per = fn(r, *args)
        assert per.shape == (2,), fn.__name__
        assert np.array_equal(fn(r, *args, reduce="joint"), per)
        assert fn(r, *args, reduce="max") == max(per)
        assert fn(r, *args, reduce="norm") == pytest.approx(math.hypot(*per), rel=1e-14)
        with pytest.raises(ValueError, match="reduce must be one of"):
            fn(r, *args, reduce="sum")
    # independent check of two definitions on the bare arrays
    m = (t >= 0.5 - 1e-12)
    assert M.rms_error(r, w) == pytest.approx(np.sqrt((err[m] ** 2).mean(axis=0)), rel=1e-12)
    tv = np.abs(np.diff(tau[m], axis=0)).sum(axis=0) / 1.5
    assert M.total_variation_rate(r, w, reduce="max") == pytest.approx(tv.max(), rel=1e-9)
