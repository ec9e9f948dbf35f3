"""Shared machinery of the controllers.

A controller is a frozen description (gains, options, the nominal model it
uses) that compiles to ``(code, gains_array, option_codes)`` for the closed
loop, plus its state size and initial state (DESIGN.md principle 2). Its
output ``tau = u(t, q, dq, ref, xc)`` and state derivative ``dxc`` come from
one compiled law, which :meth:`ControllerBase.output` also calls from Python.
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

    def option_values(self) -> dict:
        return {k: getattr(self, k) for k in self.OPTIONS}

    def _option_codes(self) -> np.ndarray:
        return np.array([list(allowed).index(getattr(self, opt)) for opt, allowed in self.OPTIONS.items()],
                        dtype=np.int64)

    def kernel_spec(self):
        """(controller code, gains float64 array, option int64 array)."""
        return self.code, self._gains_array(), self._option_codes()

    def describe(self) -> dict:
        """Everything that defines this controller, as plain data (for result metadata)."""
        g = {f.name: _plain(getattr(self.gains, f.name)) for f in fields(self.gains)}
        return {"controller": self.name, "gains": g, "options": self.option_values(),
                "model": repr(self.model)}

    def output(self, t, q, dq, ref, xc=None):
        """Evaluate the law once from Python: returns (tau, dxc).

        ``ref`` is (q_d, dq_d, ddq_d); ``xc`` the controller state (default:
        the initial state)."""
        from ._compiled import control_law

        n = self.n_dof
        t = finite_float("t", t)
        q = vector("q", q, n)
        dq = vector("dq", dq, n)
        if not isinstance(ref, (tuple, list)) or len(ref) != 3:
            raise ValueError(f"ref must be the triple (q_d, dq_d, ddq_d), got {type(ref).__name__}"
                             + (f" of length {len(ref)}" if hasattr(ref, "__len__") else ""))
        qd, dqd, ddqd = (vector(name, r, n) for name, r in zip(("q_d", "dq_d", "ddq_d"), ref))
        if xc is None:
            xc = self.initial_state()
        elif self.n_state:
            xc = vector("xc", xc, self.n_state)
        else:
            xc = np.zeros(0)
        M0 = self.model.mass_matrix(q)
        b0 = self.model.bias(q, dq)
        code, g, o = self.kernel_spec()
        tau = np.empty(n)
        dxc = np.empty(max(self.n_state, 1))
        W = np.zeros((8, n))
        control_law(code, g, o, n, float(t), q, dq, qd[None], dqd[None], ddqd[None], 0, xc, M0, b0,
                    tau, dxc, W)
        return tau, dxc[: self.n_state].copy()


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
