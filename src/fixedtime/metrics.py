"""Metrics: pure functions of results (definitions in NOTES.md)."""

from __future__ import annotations

import numpy as np


def _window_mask(res, window):
    t = res.t
    if window is None:
        return np.ones(t.shape, dtype=bool)
    a, b = window
    dt = t[1] - t[0] if t.size > 1 else 1.0
    m = (t >= a - 1e-9 * dt) & (t <= b + 1e-9 * dt)
    if not m.any():
        raise ValueError(f"window {window} contains no samples of the run (t in [{t[0]}, {t[-1]}])")
    return m


def rms_error(res, window=(5.0, 30.0)) -> np.ndarray:
    """RMS of e = q - q_d per joint over the samples with t in ``window`` (inclusive)."""
    m = _window_mask(res, window)
    e = res.error[m]
    return np.sqrt(np.mean(e * e, axis=0))
