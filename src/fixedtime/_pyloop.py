"""The closed loop as a Python loop, for plants that cannot be compiled.

:func:`fixedtime.simulate` sends here any plant (or nominal model) without a
``kernel_spec``, e.g. a :class:`~fixedtime.plants.pinocchio.PinocchioRobot`. The
loop is a line-by-line transcription of the engine's ``ft_run``
(``src/fixedtime/c/ft_loop.c``; save every sample, no in-loop metrics) with the same
semantics:

* classic RK4 on the grid t_k = t0 + k dt; the reference and disturbance come from
  the half-step grid arrays of the :class:`~fixedtime.simulate.LoopSetup`
  (index 2k at t_k, 2k+1 at t_k + dt/2);
* ``hold`` "stage" evaluates the controller at every RK stage and RK4-integrates its
  state; "zoh" samples every ``every`` steps, holds the command, and advances the
  controller state by forward Euler over the period; ``delay`` applies each command
  one period late;
* saturation to ``tau_lim`` (the controller keeps its own unsaturated command),
  ``anti_windup`` "freeze" zeroes dxc while any joint saturates;
* measurement noise from the engine's counter-based generator (``ft_gaussian``, held
  over the RK stages of a step) and quantisation of q;
* status 0 ok, 1 diverged, 2 non-finite, stopping at the first event and keeping
  every sample before it.

The stage states (:func:`_stage`), measurement (:func:`_measure`), command
application with delay, saturation and anti-windup (:func:`_apply`) and the RK4 /
forward-Euler update (:func:`_advance`) are written below in the engine's order of
operations; the control law is the engine's own (``_engine.law_eval``), fed with M0
and b0 = C0 dq + G0 from the nominal model's Python methods; the plant acceleration
comes from the plant's ``forward_dynamics``. One difference remains: the engine
solves with a Cholesky factorisation and reports a mass matrix that is not positive
definite as non-finite; here a failed or non-finite ``forward_dynamics`` is
reported as non-finite.
"""

from __future__ import annotations

import time

import numpy as np

from ._extension import engine as _engine
from .controllers.base import law_info

STATUS_OK = 0
STATUS_DIVERGED = 1
STATUS_NONFINITE = 2


def _finite(v) -> bool:
    return bool(np.isfinite(v).all())


def _stage(st, n, nx, hold, dt, gi, q, dq, xc, kq, kdq, kxc, qs, dqs, xcs):
    """State of RK stage ``st`` (0..3) of the step from (q, dq, xc) into (qs, dqs,
    xcs); returns (time offset h, grid row). A sampled controller (hold 1) keeps
    the tick's state over the stages."""
    if st == 0:
        qs[:] = q
        dqs[:] = dq
        xcs[:nx] = xc[:nx]
        return 0.0, gi
    h = dt if st == 3 else 0.5 * dt
    gs = gi + 2 if st == 3 else gi + 1
    for i in range(n):
        qs[i] = q[i] + h * kq[st - 1, i]
        dqs[i] = dq[i] + h * kdq[st - 1, i]
    if hold == 0:
        for i in range(nx):
            xcs[i] = xc[i] + h * kxc[st - 1, i]
    return h, gs


def _measure(n, k, q, dq, std_q, std_dq, quant, seed, noisy, qm, dqm, gaussian):
    """The measurement of step k: noise held over its stages, then quantisation of q."""
    for i in range(n):
        if noisy:
            a = q[i] + std_q[i] * gaussian(seed, k, i, 0)
            b = dq[i] + std_dq[i] * gaussian(seed, k, i, 1)
        else:
            a = q[i]
            b = dq[i]
        if quant > 0.0:
            a = quant * float(np.floor(a / quant + 0.5))
        qm[i] = a
        dqm[i] = b


def _apply(n, nx, delayed, lim, anti_windup, cmd, prev_cmd, dxc, app):
    """The command as the plant receives it (delay, saturation, anti-windup);
    returns whether app, cmd and dxc are finite."""
    src = prev_cmd.copy() if delayed else cmd
    if delayed:
        prev_cmd[:] = cmd
    sat = False
    for i in range(n):
        c = src[i]
        L = lim[i]
        if c > L:
            app[i] = L
            sat = True
        elif c < -L:
            app[i] = -L
            sat = True
        else:
            app[i] = c
    if sat and anti_windup == 1:
        dxc[:nx] = 0.0
    return _finite(app) and _finite(cmd) and _finite(dxc[:nx])


def _advance(n, nx, hold, tick, period, dt, q, dq, xc, kq, kdq, kxc, dxc_tick):
    """RK4 combination of the stage slopes (and, for a stage controller, of its
    state); a sampled controller's state moves by forward Euler at its ticks.
    Returns True when the new state is finite."""
    w = dt / 6.0
    for i in range(n):
        q[i] += w * (kq[0, i] + 2.0 * kq[1, i] + 2.0 * kq[2, i] + kq[3, i])
        dq[i] += w * (kdq[0, i] + 2.0 * kdq[1, i] + 2.0 * kdq[2, i] + kdq[3, i])
    if hold == 0:
        for i in range(nx):
            xc[i] += w * (kxc[0, i] + 2.0 * kxc[1, i] + 2.0 * kxc[2, i] + kxc[3, i])
    elif tick:
        for i in range(nx):
            xc[i] += period * dxc_tick[i]
    return _finite(q) and _finite(dq) and _finite(xc[:nx])


def simulate_python(plant, controller, setup, q0, dq0, xc0):
    """Run one closed loop of ``plant`` under ``controller`` with the validated
    ``setup`` (from :func:`fixedtime.simulate.prepare`); returns a Result."""
    from .results import make_result

    n, N, dt, t0 = setup.n, setup.N, setup.dt, setup.t0
    hold, every, delay = setup.hold, setup.every, setup.delay
    lim, aw = setup.tau_lim, setup.anti_windup
    std_q, std_dq, quant, seed, noisy = setup.std_q, setup.std_dq, setup.quant, setup.seed, setup.noisy
    bound = setup.bound
    Rq, Rdq, Rddq, dist = setup.ref_q, setup.ref_dq, setup.ref_ddq, setup.dist
    model = controller.model
    ccode, cg, co = controller.kernel_spec()
    cg = np.ascontiguousarray(cg, dtype=np.float64)
    co = np.ascontiguousarray(co, dtype=np.int64)
    gaussian = _engine.gaussian
    nx = controller.n_state
    nxb = max(nx, 1)

    S = N + 1
    out_q = np.empty((S, n))
    out_dq = np.empty((S, n))
    out_tau = np.empty((S, n))
    out_xc = np.empty((S, nx))
    out_sig = np.empty(S)

    q = np.array(q0, dtype=np.float64)
    dq = np.array(dq0, dtype=np.float64)
    xc = np.zeros(nxb)
    xc[:nx] = xc0
    xcs = np.empty(nxb)
    info = law_info(ccode, n)
    W = np.zeros(max(info.work_size, 1))
    cmd = np.empty(n)
    app = np.zeros(n)
    prev_cmd = np.zeros(n)
    dxc = np.zeros(nxb)
    dxc_tick = np.zeros(nxb)
    kq = np.empty((4, n))
    kdq = np.empty((4, n))
    kxc = np.zeros((4, nxb))
    qs = np.empty(n)
    dqs = np.empty(n)

    qm = np.empty(n)
    dqm = np.empty(n)

    hc = every * dt if hold == 1 else 0.0  # the law's control period, as in the compiled loop

    def law(t, qm, dqm, gs):
        try:
            M0 = np.ascontiguousarray(model.mass_matrix(qm), dtype=np.float64)
            b0 = np.ascontiguousarray(model.bias(qm, dqm), dtype=np.float64)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError):
            # a non-finite stage state that the model refuses: the command is not finite,
            # which the loop reports as the compiled one does (status non-finite)
            cmd[:] = np.nan
            dxc[:] = np.nan
            return -1.0
        if M0.shape != (n, n) or b0.shape != (n,):
            cmd[:] = np.nan
            dxc[:] = np.nan
            return -1.0
        G0 = np.ascontiguousarray(model.gravity(qm), dtype=np.float64) if info.needs_G0 else None
        C0 = np.ascontiguousarray(model.coriolis(qm, dqm), dtype=np.float64) if info.needs_C0 else None
        ts = t0 + (0.5 * gs) * dt  # row gs of the half-step grid, as the compiled loop
        return _engine.law_eval(ccode, cg, co, hc, ts, qm, dqm, Rq[gs], Rdq[gs], Rddq[gs], xcs, M0, b0, G0, C0,
                                cmd, dxc, W)

    status = STATUS_OK
    klast = -1
    signorm = -1.0
    period = every * dt
    t_start = time.perf_counter()
    for k in range(N + 1):
        t = t0 + k * dt
        gi = 2 * k
        for st in range(4):
            # ---- stage state and time ------------------------------------------------
            h, gs = _stage(st, n, nx, hold, dt, gi, q, dq, xc, kq, kdq, kxc, qs, dqs, xcs)
            # ---- controller --------------------------------------------------
            if hold == 0 or (st == 0 and k % every == 0):
                _measure(n, k, qs, dqs, std_q, std_dq, quant, seed, noisy, qm, dqm, gaussian)
                sn = law(t + h, qm, dqm, gs)
                if st == 0:
                    signorm = sn
                ok = _apply(n, nx, hold == 1 and delay == 1, lim, aw, cmd, prev_cmd, dxc, app)
                kxc[st, :nx] = dxc[:nx]
                if st == 0 and not ok:
                    status = STATUS_NONFINITE
                    break
            if st == 0:
                # ---- record sample k ------------------------------------------
                out_q[k] = q
                out_dq[k] = dq
                out_tau[k] = app
                out_xc[k] = xc[:nx]
                out_sig[k] = signorm
                klast = k
                if k == N:
                    break
                if hold == 1:
                    dxc_tick[:nx] = dxc[:nx]
            # ---- plant acceleration -------------------------------------------
            try:
                acc = np.asarray(plant.forward_dynamics(qs, dqs, app + dist[gs]), dtype=np.float64)
            except (np.linalg.LinAlgError, ValueError, ArithmeticError):
                acc = None
            if acc is None or acc.shape != (n,) or not _finite(acc):
                status = STATUS_NONFINITE
                break
            kq[st] = dqs
            kdq[st] = acc
        if status != STATUS_OK or k == N:
            break
        if not _advance(n, nx, hold, k % every == 0, period, dt, q, dq, xc, kq, kdq, kxc, dxc_tick):
            status = STATUS_NONFINITE
            break
        if (np.abs(q) > bound).any() or (np.abs(dq) > bound).any():
            status = STATUS_DIVERGED
            break
    wall = time.perf_counter() - t_start
    return make_result(setup, status, klast, out_q, out_dq, out_tau, out_xc, out_sig, wall,
                       initial=(q0, dq0, xc0))


__all__ = ["simulate_python"]
