"""A controller for a live control loop: ``step(t, q, dq) -> tau`` once a period.

:class:`RealTimeController` holds a controller's adaptive state and advances it
by forward Euler over the control period at every tick, exactly what the
simulator's ``hold="zoh"`` mode does: measure, compute the command and the state
derivative from the current state, saturate, then ``xc += period * dxc``. Given
the same measurements it returns the same torques as a zoh simulation, bit for
bit (``tests/test_realtime.py`` checks this on a recorded trajectory).

A call allocates nothing: the state and every scratch buffer live in two
preallocated arrays, the compiled tick (``fixedtime._kernels.loop.control_tick``)
works in place, and the reference is evaluated ahead in blocks of ticks on the
grid ``t0 + k * period`` (one block refill, which allocates, every
``block`` ticks). ``step`` returns a read-only view of the torque buffer that the
next call overwrites: copy it if you keep it.

Example::

    rt = RealTimeController(AdaptiveFTNSM(), PaperReference(), period=1e-3)
    while running:
        tau = rt.step(t, q, dq)      # q, dq: float64 arrays of length n
        send(tau)
"""

from __future__ import annotations

import math

import numpy as np

from ._limits import check_count_size
from ._validate import finite_float, integer, vector
from .controllers.base import ControllerBase
from .options import ANTI_WINDUP, resolve
from .references import Reference

_ANTI_WINDUP = ANTI_WINDUP
#: The run options a live controller uses; the others belong to the simulated plant
#: and sensors (noise, quantization, delay, seed, bound) or its time grid (dt, t_final).
LIVE_OPTIONS = ("t0", "control_period", "torque_limit", "anti_windup", "hold")


class RealTimeController:
    """Sampled-data controller with state, for a fixed-period control loop.

    Parameters
    ----------
    controller : a fixedtime controller (ComputedTorque, AdaptiveFTNSM, ANFTSMC)
        with a compiled nominal model (TwoLinkArm, NLinkPlanarArm, PinocchioRobot).
    reference : the desired trajectory.
    period : control period [s] (> 0); may instead come from
        ``options.control_period``.
    t0 : time of tick 0 [s]; ticks are t0 + k * period.
    torque_limit : per-joint actuator limit (None: none); the returned torque
        is the saturated one, the controller's own command is ``command``.
    anti_windup : "none" | "freeze" (no adaptation while any joint saturates).
    block : ticks of reference evaluated at once (default 4096).
    xc0 : initial controller state (default: the controller's own).
    options : a :class:`~fixedtime.options.RunOptions` instead of the keywords
        t0, torque_limit, anti_windup (and period as ``control_period``); the
        same options as a zoh simulation work, as long as they set nothing a
        live controller cannot do (noise, quantization, delay, seed, bound,
        dt, t_final are the simulated plant's and sensors').

    ``step(t, q, dq)`` with t on the tick grid (within 1e-6 periods) is the fast
    path; another t evaluates the reference at t from Python (slower, allocates)
    and still advances the state by one period.
    """

    def __init__(self, controller, reference, period=None, *, block=4096, xc0=None, options=None,
                 **run_options):
        from ._kernels.families import needs_implicit
        from ._kernels.loop import RT_OK, rt_offsets, tick_kernel

        if not isinstance(controller, ControllerBase):
            raise TypeError(f"controller must be a fixedtime controller, got {type(controller).__name__}")
        if not isinstance(reference, Reference):
            raise TypeError(f"reference must be a fixedtime Reference, got {type(reference).__name__}")
        if not hasattr(controller.model, "kernel_spec"):
            raise TypeError("RealTimeController needs a controller whose nominal model is compiled "
                            "(TwoLinkArm, NLinkPlanarArm, PinocchioRobot)")
        n = controller.n_dof
        if reference.n_dof != n:
            raise ValueError(f"reference has {reference.n_dof} degrees of freedom but the controller has {n}")
        bad = [k for k in run_options if k not in LIVE_OPTIONS]
        if bad:
            raise TypeError(f"RealTimeController() got an unexpected keyword argument {bad[0]!r} "
                            f"(run options of a live controller: {', '.join(LIVE_OPTIONS[:4])})")
        opts = resolve(options, run_options, caller="RealTimeController")
        foreign = sorted(set(opts.non_default()) - set(LIVE_OPTIONS))
        if foreign:
            raise ValueError(f"options: {', '.join(foreign)} do not apply to a live controller (they "
                             "describe the simulated plant, sensors or time grid); allowed: "
                             + ", ".join(LIVE_OPTIONS[:4]))
        if period is None:
            if opts.control_period is None:
                raise TypeError("RealTimeController needs the control period: period=... "
                                "(or options=RunOptions(control_period=...))")
            period = opts.control_period
        self.period = finite_float("period", period, positive=True)
        if opts.control_period is not None and opts.control_period != self.period:
            raise ValueError(f"period ({self.period!r}) and options.control_period "
                             f"({opts.control_period!r}) disagree; give one")
        self.options = opts
        self.t0 = opts.t0
        block = integer("block", block, minimum=1)
        # the reference block holds q_d, dq_d, ddq_d (n each) per tick
        check_count_size("block", block, 3 * 8 * n, what="reference rows of q_d, dq_d and ddq_d")
        lim = np.full(n, np.inf) if opts.torque_limit is None else \
            vector("torque_limit", opts.torque_limit, n, allow_inf=True)
        aw = opts.anti_windup
        self.controller = controller
        self.reference = reference
        self.n = n
        self.nx = nx = controller.n_state
        self._xc0 = controller.initial_state() if xc0 is None else controller.check_state(xc0, "xc0")
        mcode, mp = controller.model.kernel_spec()
        ccode, cg, co = controller.kernel_spec()
        mp = np.asarray(mp, dtype=np.float64)
        cg = np.asarray(cg, dtype=np.float64)
        co = np.asarray(co, dtype=np.int64)
        offs = rt_offsets(n, nx, mp.size, cg.size)
        (o_lim, o_mp, o_cg, o_xc, o_dxc, _, _, _, _, o_cmd, o_tau, _, size) = offs
        self._I = np.concatenate([np.array([mcode, ccode, n, nx, _ANTI_WINDUP.index(aw), mp.size, cg.size,
                                            0, co.size], dtype=np.int64), co])
        F = np.zeros(size)
        F[0] = self.t0
        F[1] = self.period
        F[2] = math.nan
        F[o_lim:o_lim + n] = lim
        F[o_mp:o_mp + mp.size] = mp
        F[o_cg:o_cg + cg.size] = cg
        self._F = F
        self._sl_xc = slice(o_xc, o_xc + nx)
        self._tau = F[o_tau:o_tau + n]
        self._tau_out = self._tau.view()
        self._tau_out.flags.writeable = False
        self._cmd = F[o_cmd:o_cmd + n]
        self._block = int(block)
        self._R = np.zeros((3, self._block, n))
        self._R1 = np.zeros((3, 1, n))
        # compiled for this model family and law only
        self._tick = tick_kernel(mcode, ccode, needs_implicit(ccode, co))
        self._OK = RT_OK
        self.reset()
        # compile (or load) now, so that the first real tick is not the slow one
        self._tick(self.t0, np.zeros(n), np.zeros(n), 0, self._R, self._F.copy(), self._I.copy())

    # ------------------------------------------------------------------------------
    def reset(self, xc0=None):
        """Back to the initial controller state (or ``xc0``) and tick block 0."""
        if xc0 is not None:
            self._xc0 = self.controller.check_state(xc0, "xc0")
        self._F[self._sl_xc] = self._xc0
        self._F[2] = math.nan
        self._tau[:] = 0.0
        self._cmd[:] = 0.0
        self._fill(0)

    @property
    def state(self) -> np.ndarray:
        """The controller state used at the next tick (a copy)."""
        return self._F[self._sl_xc].copy()

    @property
    def command(self) -> np.ndarray:
        """The last unsaturated command (a copy)."""
        return self._cmd.copy()

    @property
    def sigma_norm(self) -> float:
        """||sigma|| at the last tick (-1 without a sliding variable, nan before the first)."""
        return float(self._F[2])

    def _fill(self, k_lo):
        """Evaluate the reference at ticks k_lo .. k_lo + block - 1."""
        t = self.t0 + self.period * np.arange(k_lo, k_lo + self._block, dtype=np.float64)
        for j, arr in enumerate(self.reference.evaluate(t)):
            self._R[j] = arr
        self._I[7] = k_lo

    def step(self, t, q, dq):
        """Torque for the measurement (q, dq) at time t, and advance the state.

        q, dq: float64 arrays of length n (anything else is converted, slower).
        Returns a read-only view of the torque buffer, overwritten by the next call.
        """
        if q.__class__ is not np.ndarray or dq.__class__ is not np.ndarray or t.__class__ is not float:
            return self._slow(t, q, dq, None)
        code = self._tick(t, q, dq, -1, self._R, self._F, self._I)
        if code != self._OK:
            return self._slow(t, q, dq, code)
        return self._tau_out

    def _slow(self, t, q, dq, code):
        from ._kernels.loop import RT_BAD_SIZE, RT_NEED_REFERENCE, RT_NONFINITE, RT_OFF_GRID

        if t.__class__ is not float:  # an int, numpy scalar, ... (a string or None: TypeError naming t)
            t = finite_float("t", t)

        if code is None or code == RT_BAD_SIZE:
            q = vector("q", q, self.n)
            dq = vector("dq", dq, self.n)
            code = self._tick(t, q, dq, -1, self._R, self._F, self._I)
        if code == RT_NEED_REFERENCE:
            k = int(math.floor((t - self.t0) / self.period + 0.5))
            if k < 0:
                raise ValueError(f"t={t!r} is before t0={self.t0!r}")
            self._fill(k)
            code = self._tick(t, q, dq, -1, self._R, self._F, self._I)
        if code == RT_OFF_GRID:
            t = finite_float("t", t)
            for j, arr in enumerate(self.reference.evaluate(np.array([t]))):
                self._R1[j] = arr
            code = self._tick(t, q, dq, 0, self._R1, self._F, self._I)
        if code == RT_NONFINITE:
            raise FloatingPointError(f"non-finite torque or state derivative at t={t!r} "
                                     "(state left unchanged)")
        if code != self._OK:
            raise ValueError(f"q and dq must be float arrays of length {self.n}")
        return self._tau_out

    def __repr__(self):
        return (f"RealTimeController({self.controller.name}, period={self.period:g}, "
                f"n={self.n}, state={self.state.tolist()})")
