"""Shared machinery of the controllers.

A controller is a frozen description (gains, options, the nominal model it
uses) that compiles to ``(code, gains_array, option_codes)`` for the C engine,
plus its state size and initial state. Its output ``tau = u(t, q, dq, ref, xc)``
and state derivative ``dxc`` come from one law in C (``src/fixedtime/c/ft_<name>.c``),
which the closed loop, the live tick, the export and :meth:`ControllerBase.output`
all call.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from .._validate import choice, finite_float, vector
from ..plants.base import Plant


class ControllerBase:
    """Subclasses set ``code``, ``name``, ``OPTIONS`` ({option: allowed values},
    first value is the default) and implement ``_gains_array``, ``_option_codes``,
    ``n_state`` and ``initial_state``."""

    code: int = -1
    name: str = ""
    OPTIONS: dict = {}

    def _check_common(self):
        if not isinstance(self.model, Plant) or not hasattr(self.model, "n_dof"):
            raise TypeError(f"{type(self).__name__}.model must be a plant (the nominal model), "
                            f"got {type(self.model).__name__}")
        for opt, allowed in self.OPTIONS.items():
            choice(f"{type(self).__name__} option {opt}", getattr(self, opt), allowed)

    @property
    def n_dof(self) -> int:
        return self.model.n_dof

    #: the controller state must be >= 0 (adaptive estimates); subclasses set it
    STATE_NONNEGATIVE: bool = False

    def check_state(self, xc, name="xc0"):
        """An initial controller state checked as the controller's own
        parameters are (length ``n_state``, finite, and >= 0 for adaptive
        estimates): the same rule whether it comes from ``h0`` or ``xc0``."""
        import numpy as np

        arr = np.asarray(xc, dtype=np.float64) if not isinstance(xc, str) else xc
        if getattr(arr, "ndim", 1) == 2:  # a batch: one row per run
            if arr.shape[1] != self.n_state or not np.isfinite(arr).all():
                raise ValueError(f"{name} must have {self.n_state} finite entries per run, got shape {arr.shape}")
            if self.STATE_NONNEGATIVE and (arr < 0).any():
                b = int(np.flatnonzero((arr < 0).any(axis=1))[0])
                raise ValueError(f"{name} row {b}: the adaptive estimates of {type(self).__name__} must be >= 0, "
                                 f"got {arr[b].tolist()}")
            return arr
        arr = vector(name, xc, self.n_state)
        if self.STATE_NONNEGATIVE and (arr < 0).any():
            raise ValueError(f"{name}: the adaptive estimates of {type(self).__name__} must be >= 0 (as h0), "
                             f"got {arr.tolist()}")
        return arr

    def option_values(self) -> dict:
        return {k: getattr(self, k) for k in self.OPTIONS}

    def _option_codes(self) -> np.ndarray:
        return np.array([list(allowed).index(getattr(self, opt)) for opt, allowed in self.OPTIONS.items()],
                        dtype=np.int64)

    def kernel_spec(self):
        """(controller code, gains float64 array, option int64 array)."""
        return self.code, self._gains_array(), self._option_codes()

    def gains_row(self) -> np.ndarray:
        """This controller's gains as one row of ``simulate_batch(gains=...)`` (what
        ``type(gains).from_array`` reads back)."""
        return self._gains_array()

    def kernel_gains(self, rows) -> np.ndarray:
        """Gains rows (B, G) for the kernel from rows of this controller's gains array
        (:meth:`gains_row`, or the kernel's own rows, whose first ``gains_row().size``
        entries are the gains): the identity for a law that reads the gains alone; a law
        with constants derived from its gains (the FTNSM) recomputes them from each row."""
        return np.ascontiguousarray(rows, dtype=np.float64)

    def describe(self) -> dict:
        """Everything that defines this controller, as plain data (for result metadata)."""
        g = {f.name: _plain(getattr(self.gains, f.name)) for f in fields(self.gains)}
        return {"controller": self.name, "gains": g, "options": self.option_values(),
                "model": repr(self.model)}

    def output(self, t, q, dq, ref, xc=None, *, period=None):
        """Evaluate the law once from Python: returns (tau, dxc).

        ``ref`` is (q_ref, dq_ref, ddq_ref); ``xc`` the controller state (default:
        the initial state). ``period``: the control period h [s] of a sampled
        controller at this tick (None: evaluated continuously); the implicit FTNSM
        (``discretization="implicit"``) needs it, and its ``dxc`` is then the
        increment over the period divided by h."""
        n = self.n_dof
        t = finite_float("t", t)
        if period is None:
            if getattr(self, "discretization", "explicit") == "implicit":
                raise ValueError(f"{type(self).__name__} with discretization='implicit' is a sampled "
                                 "controller: output() needs its control period, output(..., period=h)")
            hc = 0.0
        else:
            hc = finite_float("period", period, positive=True)
        q = vector("q", q, n)
        dq = vector("dq", dq, n)
        if not isinstance(ref, (tuple, list)) or len(ref) != 3:
            raise ValueError(f"ref must be the triple (q_ref, dq_ref, ddq_ref), got {type(ref).__name__}"
                             + (f" of length {len(ref)}" if hasattr(ref, "__len__") else ""))
        q_ref, dq_ref, ddq_ref = (vector(name, r, n) for name, r in zip(("q_ref", "dq_ref", "ddq_ref"), ref))
        if xc is None:
            xc = self.initial_state()
        elif self.n_state:
            xc = vector("xc", xc, self.n_state)
        else:
            xc = np.zeros(0)
        from .. import _engine

        M0 = np.ascontiguousarray(self.model.mass_matrix(q), dtype=np.float64)
        b0 = np.ascontiguousarray(self.model.bias(q, dq), dtype=np.float64)
        code, g, o = self.kernel_spec()
        tau = np.empty(n)
        dxc = np.zeros(max(self.n_state, 1))
        xcv = np.zeros(max(self.n_state, 1))
        xcv[: self.n_state] = xc
        W = np.zeros((8, n))
        _engine.law_eval(code, np.ascontiguousarray(g, dtype=np.float64), np.ascontiguousarray(o, dtype=np.int64),
                         hc, q, dq, q_ref, dq_ref, ddq_ref, xcv, M0, b0, tau, dxc, W)
        return tau, dxc[: self.n_state].copy()


def renamed_keywords(**old_to_new):
    """Accept the old keyword names of a method (with a DeprecationWarning)."""
    import functools
    import warnings

    def wrap(fn):
        @functools.wraps(fn)
        def inner(*args, **kwargs):
            for old, new in old_to_new.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{fn.__name__}() got both {old!r} and its new name {new!r}")
                    warnings.warn(f"{fn.__name__}(): keyword {old!r} is now {new!r}", DeprecationWarning,
                                  stacklevel=2)
                    kwargs[new] = kwargs.pop(old)
            return fn(*args, **kwargs)
        return inner
    return wrap


#: the reference's old keyword names in the analysis helpers
REF_RENAMES = dict(qd="q_ref", dqd="dq_ref", ddqd="ddq_ref")


def _gain_array(name, v):
    """A gain value as a float array, or a ValueError that names the gain."""
    try:
        return np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"gain {name} must be a number or a sequence of numbers (one per joint), "
                         f"got {v!r}") from None


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return list(v)
    return v
