"""External torque disturbances ``tau_d(t)`` added to the plant input.

Like references they are functions of time only and are evaluated once per run
on the RK4 stage grid (``evaluate(t)`` -> (K, n)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ._validate import finite_float, vector
from .references import _times


class Disturbance:
    n_dof: int

    def evaluate(self, t):
        raise NotImplementedError

    def __call__(self, t: float):
        return self.evaluate(np.array([finite_float("t", t)]))[0]


@dataclass(frozen=True)
class PaperDisturbance(Disturbance):
    """Eq. (26): [2 sin t + 0.5 sin(200 pi t), cos 2t + 0.5 sin(200 pi t)] N m.

    The 100 Hz term has 10 samples a period at dt = 1 ms (docs/paper-notes.md: keep it)."""

    n_dof = 2

    #: the constants of (26), one definition for :meth:`evaluate` and the compiled
    #: closed form of the continuous-time certificate:
    #: [S1 sin(t) + hf, C2 cos(W2 t) + hf] with hf = HF sin(HW pi t)
    CONSTANTS = {"S1": 2.0, "C2": 1.0, "W2": 2.0, "HF": 0.5, "HW": 200.0}

    def evaluate(self, t):
        t = _times(t)
        c = self.CONSTANTS
        hf = c["HF"] * np.sin(c["HW"] * np.pi * t)
        out = np.empty(t.shape + (2,))  # column by column: np.stack copies twice as long
        np.add(c["S1"] * np.sin(t), hf, out=out[..., 0])
        np.add(c["C2"] * np.cos(c["W2"] * t), hf, out=out[..., 1])
        return out


@dataclass(frozen=True)
class ZeroDisturbance(Disturbance):
    n_dof: int = 2

    def evaluate(self, t):
        return np.zeros((np.asarray(t).size, self.n_dof))


@dataclass(frozen=True)
class SinusoidalDisturbance(Disturbance):
    """Per joint: amplitude sin(omega t + phase) + offset [N m]."""

    amplitude: tuple
    omega: object = 1.0
    phase: object = 0.0
    offset: object = 0.0

    def __post_init__(self):
        a = np.asarray(self.amplitude, dtype=np.float64).ravel()
        n = a.size
        object.__setattr__(self, "amplitude", tuple(vector("amplitude", a, n)))
        for name in ("omega", "phase", "offset"):
            object.__setattr__(self, name, tuple(vector(name, getattr(self, name), n)))

    @property
    def n_dof(self):
        return len(self.amplitude)

    def evaluate(self, t):
        t = _times(t)[:, None]
        return (np.asarray(self.amplitude) * np.sin(np.asarray(self.omega) * t + np.asarray(self.phase))
                + np.asarray(self.offset))


@dataclass(frozen=True)
class ScaledDisturbance(Disturbance):
    """``scale * base(t)``: e.g. the paper's disturbance made stronger."""

    base: Disturbance
    scale: float = 1.0

    def __post_init__(self):
        if not isinstance(self.base, Disturbance):
            raise TypeError(f"ScaledDisturbance.base must be a Disturbance, got {type(self.base).__name__}")
        object.__setattr__(self, "scale", finite_float("ScaledDisturbance.scale", self.scale))

    @property
    def n_dof(self):
        return self.base.n_dof

    def evaluate(self, t):
        return float(self.scale) * self.base.evaluate(t)


@dataclass(frozen=True)
class CallableDisturbance(Disturbance):
    """A user function ``fn(t) -> tau_d`` of shape (n,)."""

    fn: Callable
    n_dof: int

    def evaluate(self, t):
        t = _times(t)
        out = np.empty((t.size, self.n_dof))
        for k, tk in enumerate(t):
            v = np.asarray(self.fn(float(tk)), dtype=np.float64)
            if v.shape != (self.n_dof,):
                raise ValueError(f"disturbance function returned shape {v.shape}, expected ({self.n_dof},)")
            out[k] = v
        if not np.isfinite(out).all():
            raise ValueError("disturbance function returned a non-finite value")
        return out


@dataclass(frozen=True)
class JointDisturbance(Disturbance):
    """d_i(t) = amplitude_i * s_i(t), with s_i the columns of the paper's (26) taken in
    turn: s_i = 2 sin t + 0.5 sin(200 pi t) for joints 1, 3, 5, ... and
    cos 2t + 0.5 sin(200 pi t) for joints 2, 4, ... [N m per unit amplitude].
    ``JointDisturbance((1, 1))`` is (26) itself."""

    amplitude: tuple

    def __post_init__(self):
        a = np.asarray(self.amplitude, dtype=np.float64).ravel()
        object.__setattr__(self, "amplitude", tuple(vector("amplitude", a, a.size).tolist()))

    @property
    def n_dof(self):
        return len(self.amplitude)

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)
        hf = 0.5 * np.sin(200.0 * np.pi * t)
        cols = [(2.0 * np.sin(t) if i % 2 == 0 else np.cos(2.0 * t)) + hf for i in range(self.n_dof)]
        return np.asarray(self.amplitude) * np.stack(cols, axis=-1)
