"""Metrics: the one definition of every published quantity (docs/paper-notes.md).

Every function takes a :class:`~fixedtime.results.Result` (anything with
``t``, ``tau``, ``error``, ``status``; :func:`trace` wraps bare arrays) and
returns one value per joint, or one number per run when the keyword ``reduce``
names a reducer over the joints (:func:`reduce_joints`): ``"joint"`` (the
default: per joint, no reduction), ``"max"`` (the largest joint) or ``"norm"``
(the 2-norm over the joints). Each study states which reducer its tables use. The
definitions are exactly those the engine's batch loop accumulates
(``ft_run`` in ``src/fixedtime/c/ft_loop.c``, :class:`fixedtime.batch.BatchResult`), so metrics
computed here from full trajectories equal the in-kernel ones:

* a ``window`` (a, b) selects the samples with a <= t <= b (inclusive, with a
  1e-9 dt slack); ``None`` means the whole run; the end is clipped to the run;
* a run whose status is not "ok" has infinite RMS / max error / convergence
  time (its error is not defined past the failure); effort, peak |tau| and the
  total variation are taken over the samples it kept;
* convergence time for a tolerance: the time of the sample after the last one
  with |e_i| > tol (|e_i| <= tol counts as converged), the run's start time if
  |e_i| never exceeds tol, and inf if it exceeds tol at the last sample;
* effort: trapezoid of tau_i^2 over the whole run [N^2 m^2 s];
* total variation rate: sum of |tau_i[k] - tau_i[k-1]| over consecutive samples
  inside the window, divided by the window's length in time [N m / s];
* high-frequency RMS (HF): RMS of tau_i above ``cutoff`` (default 20 Hz) over
  the window (default 5-30 s), after removing the straight line through the
  window's end samples and tapering with a Hann window; ``exclude`` bands are
  left out (none for ``hf_rms``; 98-102 Hz, the 100 Hz line of disturbance
  (26), for ``hf_rms_no_dist``); see :func:`high_frequency_rms`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ._validate import result_like

__all__ = ["REDUCERS", "reduce_joints", "trace", "rms_error", "max_error", "iae", "ise", "control_effort", "peak_torque",
           "total_variation_rate", "high_frequency_rms", "torque_rms", "convergence_time", "wall_time",
           "summarize", "DEFAULT_WINDOW", "DEFAULT_TOLERANCES", "DEFAULT_CUTOFF"]

DEFAULT_WINDOW = (5.0, 30.0)
DEFAULT_TOLERANCES = (0.1, 0.01, 0.001)
DEFAULT_CUTOFF = 20.0
#: the 100 Hz line of the paper's disturbance (26), left out of ``hf_rms_no_dist``
DISTURBANCE_BANDS = ((98.0, 102.0),)


#: the reducers over joints every metric accepts as ``reduce=``
REDUCERS = ("joint", "max", "norm")


def reduce_joints(values, reduce="joint"):
    """Reduce per-joint values (last axis) by ``reduce``: "joint" returns them
    unchanged, "max" the largest, "norm" the 2-norm over the joints."""
    if reduce not in REDUCERS:
        raise ValueError(f"reduce must be one of {', '.join(map(repr, REDUCERS))}, got {reduce!r}")
    a = np.asarray(values, dtype=np.float64)
    if reduce == "joint":
        return a
    if reduce == "max":
        return np.max(a, axis=-1)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.sqrt(np.sum(a * a, axis=-1))


def _reducible(fn):
    """Give a per-joint metric the keyword ``reduce`` (see :func:`reduce_joints`)."""
    @functools.wraps(fn)
    def metric(*args, reduce="joint", **kwargs):
        result_like("res", args[0] if args else kwargs.get("res"))
        if reduce not in REDUCERS:
            raise ValueError(f"reduce must be one of {', '.join(map(repr, REDUCERS))}, got {reduce!r}")
        return reduce_joints(fn(*args, **kwargs), reduce)

    metric.__doc__ = (fn.__doc__ or "") + ("\n\n    ``reduce``: \"joint\" (per joint, the default), \"max\" or "
                                          "\"norm\" over the joints.")
    return metric


class _Trace:
    __slots__ = ("t", "tau", "error", "q", "status")

    def __init__(self, t, tau, error, status):
        self.t = t
        self.tau = tau
        self.error = error
        self.q = tau if error is None else error
        self.status = status


def trace(t, tau, error=None, status="ok"):
    """Bare arrays (t (S,), tau (S, n), optionally error (S, n)) as an object
    the metric functions accept, e.g. one run of a BatchResult saved with
    ``save_every=1``. The error metrics need ``error``."""
    t = np.asarray(t, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64)
    if t.ndim != 1 or tau.ndim != 2 or tau.shape[0] != t.shape[0]:
        raise ValueError(f"t must be (S,) and tau (S, n) with the same S, got {t.shape} and {tau.shape}")
    if error is not None:
        error = np.asarray(error, dtype=np.float64)
        if error.shape != tau.shape:
            raise ValueError(f"error must have the shape of tau {tau.shape}, got {error.shape}")
    return _Trace(t, tau, error, str(status))


def _dt(res):
    t = res.t
    return float(t[1] - t[0]) if t.size > 1 else 1.0


def _window_pair(window):
    """(start, end) of a metrics window: a pair of numbers, the start finite, the end not NaN
    (inf: to the end of the run), start <= end. The one rule of every windowed metric."""
    if isinstance(window, (str, bytes)) or not hasattr(window, "__len__") or len(window) != 2:
        raise TypeError(f"window must be a pair (start, end) in seconds or None, got {window!r}")
    try:
        a, b = (float(window[0]), float(window[1]))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"window must be a pair (start, end) in seconds or None, got {window!r}") from exc
    if not (math.isfinite(a) and not math.isnan(b)) or not a <= b:
        raise ValueError(f"window must be (start, end) with start <= end, got {window!r}")
    return a, b


def _window_mask(res, window):
    t = res.t
    if t.size == 0:
        raise ValueError("the result holds no samples")
    if window is None:
        return np.ones(t.shape, dtype=bool)
    a, b = _window_pair(window)
    dt = _dt(res)
    m = (t >= a - 1e-9 * dt) & (t <= b + 1e-9 * dt)
    if not m.any():
        raise ValueError(f"window {tuple(window)} contains no samples of the run (t in [{t[0]}, {t[-1]}])")
    return m


def _failed(res):
    return getattr(res, "status", "ok") != "ok"


def _inf(res):
    return np.full(res.q.shape[1], np.inf)


@_reducible
def rms_error(res, window=DEFAULT_WINDOW) -> np.ndarray:
    """RMS of e = q - q_d per joint over the samples with t in ``window`` (inclusive) [rad]."""
    m = _window_mask(res, window)
    if _failed(res):
        return _inf(res)
    e = res.error[m]
    return np.sqrt(np.mean(e * e, axis=0))


@_reducible
def max_error(res, window=DEFAULT_WINDOW) -> np.ndarray:
    """max |e_i| over the samples in ``window`` [rad]."""
    m = _window_mask(res, window)
    if _failed(res):
        return _inf(res)
    return np.max(np.abs(res.error[m]), axis=0)


def _trapz(y, t):
    if y.shape[0] < 2:
        return np.zeros(y.shape[1:])
    return np.trapezoid(y, t, axis=0)


@_reducible
def iae(res, window=None) -> np.ndarray:
    """Integral of |e_i| dt over ``window`` (default: the whole run), trapezoid [rad s]."""
    m = _window_mask(res, window)
    if _failed(res):
        return _inf(res)
    return _trapz(np.abs(res.error[m]), res.t[m])


@_reducible
def ise(res, window=None) -> np.ndarray:
    """Integral of e_i^2 dt over ``window`` (default: the whole run), trapezoid [rad^2 s]."""
    m = _window_mask(res, window)
    if _failed(res):
        return _inf(res)
    e = res.error[m]
    return _trapz(e * e, res.t[m])


@_reducible
def control_effort(res, window=None) -> np.ndarray:
    """Integral of tau_i^2 dt, trapezoid over the kept samples [N^2 m^2 s]."""
    m = _window_mask(res, window)
    tau = np.asarray(res.tau)[m]
    return _trapz(tau * tau, res.t[m])


@_reducible
def peak_torque(res, window=None) -> np.ndarray:
    """max |tau_i| over the kept samples (whole run by default) [N m]."""
    m = _window_mask(res, window)
    return np.max(np.abs(np.asarray(res.tau)[m]), axis=0)


@_reducible
def torque_rms(res, window=DEFAULT_WINDOW) -> np.ndarray:
    """RMS of tau_i over ``window`` [N m] (the scale chattering is compared with)."""
    m = _window_mask(res, window)
    tau = np.asarray(res.tau)[m]
    return np.sqrt(np.mean(tau * tau, axis=0))


@_reducible
def total_variation_rate(res, window=DEFAULT_WINDOW) -> np.ndarray:
    """Total variation of tau_i over ``window`` per second [N m / s]: the sum
    of |tau_i[k] - tau_i[k-1]| over consecutive window samples divided by the
    time between the first and the last window sample (0 for one sample)."""
    m = _window_mask(res, window)
    idx = np.nonzero(m)[0]
    tau = np.asarray(res.tau)[idx]
    if idx.size < 2:
        return np.zeros(tau.shape[1])
    span = (idx[-1] - idx[0]) * _dt(res)
    return np.sum(np.abs(np.diff(tau, axis=0)), axis=0) / span


@_reducible
def high_frequency_rms(res, cutoff=DEFAULT_CUTOFF, window=DEFAULT_WINDOW, exclude=()) -> np.ndarray:
    """RMS of tau_i above ``cutoff`` Hz over ``window`` [N m], a chattering measure.

    Published settings: window (5, 30) s (clipped to the run; the reproduce
    study scales it into shorter horizons), cutoff 20 Hz, no excluded band for
    ``hf_rms`` and the band (98, 102) Hz for ``hf_rms_no_dist``. This is the
    only HF definition of the package (the robustness study uses it too).

    The straight line through the window's first and last samples is removed,
    the rest is tapered with a Hann window (so the slow, large trajectory
    torques do not leak into high frequencies) and goes through a real FFT.
    By Parseval, with the window's energy normalisation, the RMS above the
    cut-off is sqrt(sum_k c_k |X_k|^2 / (N sum w^2)) over the bins with
    frequency > cutoff (c_k = 2 except at DC and Nyquist, where it is 1). A
    tone A sin(2 pi f t) with f above the cut-off gives A / sqrt(2); one well
    below gives ~0 (the Hann main lobe is 2 bins, 2/T Hz, wide). ``exclude``:
    frequency bands (lo, hi) [Hz] left out, e.g. ((98, 102),) for the 100 Hz
    line of disturbance (26).
    """
    cutoff = float(cutoff)
    if not cutoff >= 0.0:
        raise ValueError(f"cutoff must be a frequency >= 0 Hz, got {cutoff!r}")
    m = _window_mask(res, window)
    x = np.asarray(res.tau, dtype=np.float64)[m]
    N = x.shape[0]
    if N < 3:
        return np.zeros(x.shape[1])
    ramp = np.linspace(0.0, 1.0, N)[:, None]
    x = x - (x[0] + (x[-1] - x[0]) * ramp)
    win = np.hanning(N)[:, None]
    X = np.fft.rfft(x * win, axis=0)
    f = np.fft.rfftfreq(N, d=_dt(res))
    c = np.full(f.shape, 2.0)
    c[0] = 1.0
    if N % 2 == 0:
        c[-1] = 1.0
    sel = f > cutoff
    for band in exclude:
        lo, hi = float(band[0]), float(band[1])
        sel &= ~((f >= lo) & (f <= hi))
    power = np.sum(c[sel, None] * np.abs(X[sel]) ** 2, axis=0)
    return np.sqrt(power / (N * np.sum(win * win)))


@_reducible
def convergence_time(res, tol) -> np.ndarray:
    """Settling time per joint for tolerance ``tol`` [s]: the first time after
    which |e_i| <= tol until the end of the run (``res.t[0]`` if it never
    exceeds tol, inf if it still exceeds tol at the last sample or the run
    failed). A sequence of K tolerances gives an array (K, n)."""
    tols = np.asarray(tol, dtype=np.float64)
    scalar = tols.ndim == 0
    tols = tols.reshape(-1)
    if tols.size == 0 or not np.isfinite(tols).all() or not (tols > 0).all():
        raise ValueError(f"tol must be a positive finite number (or a sequence of them), got {tol!r}")
    ae = np.abs(res.error)
    t = res.t
    n = ae.shape[1]
    out = np.empty((tols.size, n))
    for k, tl in enumerate(tols):
        for i in range(n):
            bad = np.nonzero(ae[:, i] > tl)[0]
            if _failed(res) or (bad.size and bad[-1] == t.size - 1):
                out[k, i] = np.inf
            elif bad.size == 0:
                out[k, i] = t[0]
            else:
                out[k, i] = t[bad[-1] + 1]
    return out[0] if scalar else out


def wall_time(res) -> float:
    """Wall-clock time the simulation took [s] (as measured by simulate)."""
    return float(getattr(res, "wall_time", float("nan")))


def clip_window(res, window):
    """``window`` with its end clipped to the run; None if no sample is in it."""
    result_like("res", res)
    if window is None:
        return None
    a, b = _window_pair(window)
    b = min(b, float(res.t[-1]))
    if a > b + 1e-9 * _dt(res):
        return None
    return (a, b)


def summarize(res, window=DEFAULT_WINDOW, tolerances=DEFAULT_TOLERANCES, cutoff=DEFAULT_CUTOFF) -> dict:
    """Every metric of one run as a plain dict of floats / lists (per joint).

    Keys: status, t_stop, wall_time, window, rms_error, max_error, iae, ise
    (whole run), effort, peak_tau, tv_rate, tau_rms (windowed), hf_rms (above ``cutoff``),
    hf_rms_no_dist (the same without the 98-102 Hz band of disturbance (26)), cutoff,
    tolerances and convergence_time ({str(tol): [per joint]}). Windowed
    metrics are NaN when the window holds no sample of the run.
    """
    n = result_like("res", res).q.shape[1]
    w = clip_window(res, window)
    nan = [float("nan")] * n

    def wm(fn, *a):
        return nan if w is None else [float(v) for v in fn(res, *a)]

    conv = convergence_time(res, list(tolerances))
    return {
        "status": res.status,
        "t_stop": float(getattr(res, "t_stop", res.t[-1])),
        "wall_time": wall_time(res),
        "window": None if w is None else [w[0], w[1]],
        "rms_error": wm(rms_error, w),
        "max_error": wm(max_error, w),
        "iae": [float(v) for v in iae(res)],
        "ise": [float(v) for v in ise(res)],
        "effort": [float(v) for v in control_effort(res)],
        "peak_tau": [float(v) for v in peak_torque(res)],
        "tv_rate": wm(total_variation_rate, w),
        "tau_rms": wm(torque_rms, w),
        "hf_rms": nan if w is None else [float(v) for v in high_frequency_rms(res, cutoff, w)],
        "hf_rms_no_dist": nan if w is None else [float(v) for v in high_frequency_rms(res, cutoff, w,
                                                                                      DISTURBANCE_BANDS)],
        "cutoff": float(cutoff),
        "tolerances": [float(x) for x in tolerances],
        "convergence_time": {repr(float(tl)): [float(v) for v in conv[k]] for k, tl in enumerate(tolerances)},
    }
