"""Desired trajectories ``t -> (q_ref, dq_ref, ddq_ref)`` with analytic derivatives.

A reference is evaluated on a whole time grid at once (``evaluate(t)`` with
``t`` of shape (K,) returns three (K, n) arrays): the simulator evaluates it
once per run on the RK4 stage grid and hands the arrays to the compiled loop,
so the time-only terms are computed once for a whole batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ._validate import finite_float, vector


def _times(t) -> np.ndarray:
    """Times as a finite float64 array (a reference is evaluated on a time grid)."""
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"t must be a number or an array of times [s], got {t!r}") from exc
    if not np.isfinite(arr).all():
        raise ValueError(f"t must be finite times [s], got {arr.ravel()[~np.isfinite(arr.ravel())][:3].tolist()}")
    return arr


class Reference:
    """Base class: subclasses define ``n_dof`` and ``evaluate``."""

    n_dof: int

    def evaluate(self, t):
        raise NotImplementedError

    def __call__(self, t: float):
        """(q_ref, dq_ref, ddq_ref) at one time, each of shape (n,)."""
        q_ref, dq_ref, ddq_ref = self.evaluate(np.array([finite_float("t", t)]))
        return q_ref[0], dq_ref[0], ddq_ref[0]


@dataclass(frozen=True)
class PaperReference(Reference):
    """Eq. (27): q_d1 = 0.2 cos(0.7t) + 0.2 cos(0.5t - 0.2),
    q_d2 = 0.2 cos(0.5t - 0.2) - 0.2 cos(0.7t) [rad]."""

    n_dof = 2

    #: the constants of (27), one definition for :meth:`evaluate` and the compiled
    #: closed form of the continuous-time certificate: with a = A cos(W1 t) and
    #: b = A cos(W2 t - P2), q_d1 = a + b, q_d2 = b - a; DA = A W1, DB = A W2,
    #: DDA = A W1^2, DDB = A W2^2 are the derivative amplitudes, as written.
    CONSTANTS = {"A": 0.2, "W1": 0.7, "W2": 0.5, "P2": 0.2, "DA": 0.14, "DB": 0.1, "DDA": 0.098, "DDB": 0.05}

    def evaluate(self, t):
        t = _times(t)
        c = self.CONSTANTS
        w1, w2 = c["W1"] * t, c["W2"] * t - c["P2"]
        cos1, cos2 = np.cos(w1), np.cos(w2)  # each cosine once: q_d and ddq_d share it
        a = c["A"] * cos1
        b = c["A"] * cos2
        da = -c["DA"] * np.sin(w1)
        db = -c["DB"] * np.sin(w2)
        dda = -c["DDA"] * cos1
        ddb = -c["DDB"] * cos2
        # written into the (N, 2) arrays column by column (np.stack copies twice as long)
        q_ref, dq_ref, ddq_ref = (np.empty(t.shape + (2,)) for _ in range(3))
        for out, u, v in ((q_ref, a, b), (dq_ref, da, db), (ddq_ref, dda, ddb)):
            np.add(u, v, out=out[..., 0])
            np.subtract(v, u, out=out[..., 1])
        return q_ref, dq_ref, ddq_ref


@dataclass(frozen=True)
class ConstantReference(Reference):
    """Hold a fixed joint position (set-point regulation)."""

    q: tuple

    def __post_init__(self):
        q = np.asarray(self.q, dtype=np.float64).ravel()
        object.__setattr__(self, "q", tuple(vector("q", q, q.size)))

    @property
    def n_dof(self):
        return len(self.q)

    def evaluate(self, t):
        t = _times(t)
        q_ref = np.broadcast_to(np.asarray(self.q), (t.size, self.n_dof)).copy()
        z = np.zeros_like(q_ref)
        return q_ref, z, z.copy()


@dataclass(frozen=True)
class SinusoidReference(Reference):
    """Per joint: q_ref = offset + amplitude sin(omega t + phase).

    ``offset`` is the home posture [rad]; ``amplitude`` [rad], ``omega``
    [rad/s] and ``phase`` [rad] broadcast from scalars to every joint.
    """

    offset: tuple
    amplitude: object = 0.2
    omega: object = 1.0
    phase: object = 0.0

    def __post_init__(self):
        off = np.asarray(self.offset, dtype=np.float64).ravel()
        n = off.size
        object.__setattr__(self, "offset", tuple(vector("offset", off, n)))
        object.__setattr__(self, "amplitude", tuple(vector("amplitude", self.amplitude, n)))
        object.__setattr__(self, "omega", tuple(vector("omega", self.omega, n)))
        object.__setattr__(self, "phase", tuple(vector("phase", self.phase, n)))
        A, w = np.abs(self.amplitude), np.abs(self.omega)
        with np.errstate(over="ignore"):
            peak = A * w * w
        if not np.isfinite(peak).all():
            i = int(np.flatnonzero(~np.isfinite(peak))[0])
            raise ValueError(f"amplitude x omega^2 (the peak reference acceleration) overflows at joint {i + 1}: "
                             f"amplitude {float(A[i])!r} rad, omega {float(w[i])!r} rad/s; give a smaller amplitude or omega")

    @property
    def n_dof(self):
        return len(self.offset)

    def evaluate(self, t):
        t = _times(t)[:, None]
        A = np.asarray(self.amplitude)
        w = np.asarray(self.omega)
        arg = w * t + np.asarray(self.phase)
        q_ref = np.asarray(self.offset) + A * np.sin(arg)
        dq_ref = A * w * np.cos(arg)
        ddq_ref = -A * w * w * np.sin(arg)
        return q_ref, dq_ref, ddq_ref


@dataclass(frozen=True)
class QuinticReference(Reference):
    """Point-to-point move from ``q_start`` to ``q_end`` along the quintic
    s(x) = 10x^3 - 15x^4 + 6x^5, x = (t - t_start)/duration, which starts and
    ends at rest with zero acceleration; constant outside [t_start, t_start + duration]."""

    q_start: tuple
    q_end: tuple
    duration: float = 2.0
    t_start: float = 0.0

    def __post_init__(self):
        a = np.asarray(self.q_start, dtype=np.float64).ravel()
        object.__setattr__(self, "q_start", tuple(vector("q_start", a, a.size)))
        object.__setattr__(self, "q_end", tuple(vector("q_end", self.q_end, a.size)))
        object.__setattr__(self, "duration", finite_float("duration", self.duration, positive=True))
        object.__setattr__(self, "t_start", finite_float("t_start", self.t_start))
        if not np.isfinite(self.t_start + self.duration):
            raise ValueError(f"t_start + duration overflows: {self.t_start!r} + {self.duration!r}")
        T = self.duration
        with np.errstate(over="ignore", invalid="ignore"):
            d = np.abs(np.asarray(self.q_end) - np.asarray(self.q_start))
            # the quintic's peaks: velocity 15/8 |d| / T at mid-move, acceleration 10/sqrt(3) |d| / T^2
            peaks = np.concatenate([d, 1.875 * d / T, 5.773502691896258 * d / T / T])
        if not np.isfinite(peaks).all():
            raise ValueError(f"the move from q_start to q_end over duration={T!r} s has a non-finite step, peak "
                             f"velocity or peak acceleration (step {d.tolist()} rad); give a longer duration or a "
                             "shorter move")

    @property
    def n_dof(self):
        return len(self.q_start)

    def evaluate(self, t):
        t = _times(t)
        T = self.duration
        x = np.clip((t - self.t_start) / T, 0.0, 1.0)[:, None]
        inside = ((t > self.t_start) & (t < self.t_start + T))[:, None]
        s = x**3 * (10 - 15 * x + 6 * x * x)
        ds = np.where(inside, 30 * x * x * (1 - x) ** 2 / T, 0.0)
        dds = np.where(inside, 60 * x * (1 - x) * (1 - 2 * x) / T / T, 0.0)
        d = np.asarray(self.q_end) - np.asarray(self.q_start)
        return np.asarray(self.q_start) + s * d, ds * d, dds * d


@dataclass(frozen=True)
class CallableReference(Reference):
    """A user function ``fn(t) -> (q_ref, dq_ref, ddq_ref)`` for scalar ``t``."""

    fn: Callable
    n_dof: int

    def evaluate(self, t):
        t = _times(t)
        out = np.empty((3, t.size, self.n_dof))
        for k, tk in enumerate(t):
            vals = self.fn(float(tk))
            if len(vals) != 3:
                raise ValueError("a reference function must return (q_ref, dq_ref, ddq_ref)")
            for j in range(3):
                v = np.asarray(vals[j], dtype=np.float64)
                if v.shape != (self.n_dof,):
                    raise ValueError(f"reference function returned shape {v.shape}, expected ({self.n_dof},)")
                out[j, k] = v
        if not np.isfinite(out).all():
            raise ValueError("reference function returned a non-finite value")
        return out[0], out[1], out[2]
