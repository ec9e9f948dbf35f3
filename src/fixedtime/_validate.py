"""Small input checks shared by the public API.

Every check raises ``ValueError`` (or ``TypeError`` for a wrong kind of object)
with a message that names the argument, the value it got and what is allowed.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np


def finite_float(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a float, checking that it is a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")
    if positive and not x > 0.0:
        raise ValueError(f"{name} must be > 0, got {x!r}")
    if nonnegative and not x >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {x!r}")
    return x


#: the most steps a count taken from the ratio of two user floats may hold (a float
#: holds every integer exactly below 2**53; the kernels count in int64)
MAX_STEPS = 2**53


def whole_steps(span_name: str, span: float, step_name: str, step: float) -> int:
    """``round(span / step)`` as an int, for two finite floats, step > 0: an error naming both
    when the ratio overflows or passes :data:`MAX_STEPS` (e.g. dt = 1e-320)."""
    ratio = span / step
    if not abs(ratio) <= MAX_STEPS:  # also inf and nan
        raise ValueError(f"{span_name} / {step_name} = {span!r} / {step!r} is {ratio:.3g} steps, more than "
                         f"{float(MAX_STEPS):.3g}: give a larger {step_name} or a shorter {span_name}")
    return int(round(ratio))


#: the largest count any setting may hold: every count reaches the kernels as int64
MAX_COUNT = 2**62 - 1


def integer(name: str, value, *, minimum: int = 0, maximum: int = MAX_COUNT) -> int:
    """Return ``value`` as an int, checking that it is an integer (not a bool, not a
    float) in [minimum, maximum]; ValueError otherwise, whatever the kind of ``value`` (the
    rule every count of the library has always followed). The default maximum keeps every
    count a valid int64, so no setting can overflow where it reaches compiled code or NumPy."""
    if maximum < MAX_COUNT:
        desc = f"an integer in [{minimum}, {maximum}]"
    else:
        kind = {0: "a non-negative integer", 1: "a positive integer"}.get(minimum, "an integer")
        desc = f"{kind} in [{minimum}, 2**62)"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be {desc}, got {value!r} ({type(value).__name__})")
    v = int(value)
    if not minimum <= v <= maximum:
        raise ValueError(f"{name} must be {desc}, got {v!r}")
    return v


def _ragged(value):
    """The row lengths of a nested sequence whose rows differ in length, else None."""
    if isinstance(value, (str, bytes, np.ndarray)) or not hasattr(value, "__len__"):
        return None
    try:
        lengths = [len(row) if hasattr(row, "__len__") and not isinstance(row, (str, bytes)) else None
                   for row in value]
    except TypeError:
        return None
    return lengths if len(set(lengths)) > 1 else None


def float_array(name: str, value, expected: str, dtype=np.float64) -> np.ndarray:
    """``value`` as an array of ``dtype`` (float64), or a ValueError naming ``name`` and the ``expected``
    shape (e.g. "(B, 2): one row per run") when it holds no numbers or its rows differ
    in length (NumPy's own message speaks of an "inhomogeneous shape")."""
    if value is None or isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be numbers of shape {expected}, got {type(value).__name__}")
    lengths = _ragged(value)
    if lengths is not None:
        shown = ", ".join("a number" if k is None else str(k) for k in lengths[:8])
        raise ValueError(f"{name} must be numbers of shape {expected}; its rows differ in length "
                         f"({shown}{', ...' if len(lengths) > 8 else ''})")
    try:
        return np.asarray(value, dtype=dtype)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be numbers of shape {expected}, got {type(value).__name__}") from None


def vector(name: str, value, n: int, *, positive: bool = False, nonnegative: bool = False,
           allow_inf: bool = False) -> np.ndarray:
    """Return ``value`` as a float64 vector of length ``n``.

    A scalar broadcasts to all ``n`` entries; any other length is an error that
    names the argument.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a number or a sequence of {n} numbers, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must have length {n} (one entry per joint), got shape {arr.shape}")
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if bad.any():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if positive and not (arr > 0).all():
        raise ValueError(f"{name} must be > 0 for every joint, got {arr.tolist()}")
    if nonnegative and not (arr >= 0).all():
        raise ValueError(f"{name} must be >= 0 for every joint, got {arr.tolist()}")
    return arr.copy()


def choice(name: str, value, allowed: Iterable[str]) -> str:
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}")
    return value


def symmetric_psd(A, rtol: float = 1e-12) -> bool:
    """Whether the square matrix ``A`` (a rotational inertia) is symmetric and positive
    semi-definite, both to ``rtol`` of its largest entry (at least 1)."""
    A = np.asarray(A, dtype=np.float64)
    tol = rtol * max(1.0, float(np.abs(A).max()))
    return bool(np.allclose(A, A.T, rtol=0.0, atol=tol) and np.linalg.eigvalsh(A).min() >= -tol)


# ---- the objects the API passes around -------------------------------------------------------

def plant_like(name: str, obj):
    """``obj`` must be a plant (anything with ``n_dof`` and the dynamics methods of
    :class:`fixedtime.plants.base.PlantBase`); TypeError naming ``name`` otherwise."""
    if not hasattr(obj, "n_dof") or not hasattr(obj, "mass_matrix") or not hasattr(obj, "gravity"):
        raise TypeError(f"{name} must be a plant (fixedtime.plants: TwoLinkArm, NLinkPlanarArm, PinocchioRobot, "
                        f"...), got {type(obj).__name__}")
    return obj


def disturbance_like(name: str, obj, n: int | None = None):
    """``obj`` must be a disturbance (``n_dof`` and ``evaluate(t)``, as every
    :class:`fixedtime.disturbances.Disturbance`), with ``n`` joints when given; TypeError /
    ValueError naming ``name`` otherwise. (By its interface: this module sits below the
    disturbances, which use its checks.)"""
    if not hasattr(obj, "n_dof") or not callable(getattr(obj, "evaluate", None)):
        raise TypeError(f"{name} must be a fixedtime Disturbance, got {type(obj).__name__}")
    if n is not None and obj.n_dof != n:
        raise ValueError(f"{name} has {obj.n_dof} degrees of freedom but the plant has {n}")
    return obj


def result_like(name: str, obj):
    """``obj`` must be a run's samples: a :class:`fixedtime.Result`, one run of a batch,
    or :func:`fixedtime.metrics.trace` (objects with ``t`` and ``tau``)."""
    if not hasattr(obj, "t") or not hasattr(obj, "tau"):
        raise TypeError(f"{name} must be a fixedtime Result (or fixedtime.metrics.trace(t, tau, error)), "
                        f"got {type(obj).__name__}")
    return obj
