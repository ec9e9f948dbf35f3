"""The compiled closed loop: plant + controller + RK4, one run.

``simulate_one`` integrates x = (q, dq, xc) with classic RK4 at a fixed step on
the grid t_k = t0 + k dt. The reference and disturbance arrive precomputed on
the half-step grid (index 2k at t_k, 2k+1 at t_k + dt/2), so one evaluation
serves every run of a batch.

hold = 0 ("stage"): the controller is evaluated at every RK stage (a
    continuous-time controller; its state is RK4-integrated with the plant).
hold = 1 ("zoh"): every ``every`` steps the controller samples the measured
    state, its command is held until the next tick, and its state advances by
    forward Euler over the control period: what a discrete-time implementation
    on a real robot does (the real-time stepper does exactly this).

Status codes: 0 ok, 1 diverged (|q| or |dq| left ``bound``), 2 non-finite
(state or torque not finite, or a mass matrix not positive definite). The run
stops at the first such event and keeps every sample before it.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from .._cache import bind_globals, specialise
from .families import control_law, loop_bindings, plant_family
from .rng import gaussian
from .tree import tree_work_size

STATUS_OK = 0
STATUS_DIVERGED = 1
STATUS_NONFINITE = 2

# metrics layout (per run): see fixedtime.simulate.METRIC_LAYOUT
# [rms(n), maxe(n), conv(K*n), effort(n), peak(n), tv(n), sigma_time, t_stop]


def metric_size(n, K):
    return 5 * n + K * n + 2


@njit(cache=True, inline="always")
def _saturate(n, cmd, lim, app):
    sat = False
    for i in range(n):
        c = cmd[i]
        L = lim[i]
        if c > L:
            app[i] = L
            sat = True
        elif c < -L:
            app[i] = -L
            sat = True
        else:
            app[i] = c
    return sat


@njit(cache=True, forceinline=True, _nrt=False)
def _measure(n, k, q, dq, std_q, std_dq, quant, seed, noisy, qm, dqm):
    for i in range(n):
        if noisy:
            a = q[i] + std_q[i] * gaussian(seed, k, i, 0)
            b = dq[i] + std_dq[i] * gaussian(seed, k, i, 1)
        else:
            a = q[i]
            b = dq[i]
        if quant > 0.0:
            a = quant * math.floor(a / quant + 0.5)
        qm[i] = a
        dqm[i] = b


@njit(cache=True, inline="always")
def _finite(v, m):
    for i in range(m):
        if not math.isfinite(v[i]):
            return False
    return True


# ---- the pieces of one step, shared by the compiled loop, the real-time tick and
# the Python-object loop (fixedtime._pyloop calls them compiled, from Python) -------

@njit(cache=True, forceinline=True, _nrt=False)
def _stage(st, n, nx, hold, dt, gi, q, dq, xc, kq, kdq, kxc, qs, dqs, xcs):
    """State of RK stage ``st`` (0..3) of the step from (q, dq, xc) into
    (qs, dqs, xcs); returns (time offset h, grid index). Under a sampled
    controller (hold 1) xcs keeps the tick's state over the stages."""
    if st == 0:
        for i in range(n):
            qs[i] = q[i]
            dqs[i] = dq[i]
        for i in range(nx):
            xcs[i] = xc[i]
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


@njit(cache=True, forceinline=True, _nrt=False)
def _apply(n, nx, delayed, lim, anti_windup, cmd, prev_cmd, dxc, app, check):
    """The command as the plant receives it: with ``delayed`` the previous
    tick's command (and ``cmd`` is kept for the next), saturated to ``lim`` into
    ``app``; anti-windup 1 ("freeze") zeroes dxc while any joint saturates.
    With ``check``, returns whether app, cmd and dxc are all finite (else True)."""
    if delayed:
        sat = _saturate(n, prev_cmd, lim, app)
        for i in range(n):
            prev_cmd[i] = cmd[i]
    else:
        sat = _saturate(n, cmd, lim, app)
    if sat and anti_windup == 1:
        for i in range(nx):
            dxc[i] = 0.0
    if not check:
        return True
    return _finite(app, n) and _finite(cmd, n) and _finite(dxc, nx)


@njit(cache=True, inline="always")
def _euler(nx, xc, period, dxc):
    """A sampled controller's state update over one control period."""
    for i in range(nx):
        xc[i] += period * dxc[i]


@njit(cache=True, forceinline=True, _nrt=False)
def _advance(n, nx, hold, tick, period, dt, q, dq, xc, kq, kdq, kxc, dxc_tick):
    """Close the step: RK4 combination of the stage slopes for (q, dq) and, for
    a stage controller (hold 0), for xc; a sampled controller (hold 1) whose
    tick this step was (``tick``) moves xc by forward Euler over ``period``.
    Returns True when the new state is finite."""
    w = dt / 6.0
    for i in range(n):
        q[i] += w * (kq[0, i] + 2.0 * kq[1, i] + 2.0 * kq[2, i] + kq[3, i])
        dq[i] += w * (kdq[0, i] + 2.0 * kdq[1, i] + 2.0 * kdq[2, i] + kdq[3, i])
    if hold == 0:
        for i in range(nx):
            xc[i] += w * (kxc[0, i] + 2.0 * kxc[1, i] + 2.0 * kxc[2, i] + kxc[3, i])
    elif tick:
        _euler(nx, xc, period, dxc_tick)
    return _finite(q, n) and _finite(dq, n) and _finite(xc, nx)


def _run(pcode, pp, mcode, mp, ccode, cg, co, n, nx,
         ref_q, ref_dq, ref_ddq, dist, t0, dt, N,
         hold, every, delay, tau_lim, anti_windup,
         std_q, std_dq, quant, seed, noisy, bound,
         save_every, out_q, out_dq, out_tau, out_xc, out_sig,
         do_metrics, w0, w1, tols, sig_band, out_m,
         q, dq, xc, M, C, G, M0, C0, G0, b0, rhs, work, W, qm, dqm, cmd, app, prev_cmd,
         dxc, dxc_tick, qs, dqs, xcs, kq, kdq, kxc, acc,
         sumsq, maxe, lastbad, effort, peak, tv, prev_tau, tw):
    """The loop of :func:`simulate_one` on caller-provided buffers (q, dq, xc
    hold the initial state and are advanced in place).

    A template: :func:`run_kernel` compiles it per plant family, model family
    and control law (``_PLANT_ACCEL``, ``_MODEL_BIAS``, ``_LAW``, see
    :mod:`fixedtime._kernels.families`); the codes stay in the signature so
    that every specialisation takes the same arguments, and are not read.

    Compiled without Numba's reference counting (``_nrt=False``), as are the
    helpers it calls (inlined by LLVM, or at the Numba level for the small
    adapters): with reference counting, each array argument of an inlined helper
    is a new variable whose incref/decref pair (an atomic instruction each) the
    refcount pruner does not remove inside loops and branches. Measured here,
    those atomics took 25 % of a 30 s FTNSM run and two thirds of a CTC run.
    Nothing in this function allocates, so it needs no runtime.
    """
    K = tols.shape[0]
    cnt = 0
    first_w = -1
    last_w = -1
    lastsig = -1
    sig_seen = False

    status = STATUS_OK
    klast = -1
    signorm = -1.0
    for k in range(N + 1):
        t = t0 + k * dt
        gi = 2 * k
        for st in range(4):
            # ---- stage state and time -----------------------------------------
            h, gs = _stage(st, n, nx, hold, dt, gi, q, dq, xc, kq, kdq, kxc, qs, dqs, xcs)
            # ---- controller (the single call site, so inlining stays cheap) -----
            if hold == 0 or (st == 0 and k % every == 0):
                # noise of step k is held over its RK stages
                _measure(n, k, qs, dqs, std_q, std_dq, quant, seed, noisy, qm, dqm)
                # the law's control period: the tick spacing of a sampled controller (the
                # period _advance moves its state over), 0 for a continuous one
                _MODEL_BIAS(mp, n, qm, dqm, M0, C0, G0, b0, tw)
                sn = _LAW(cg, co, n, t + h, every * dt if hold == 1 else 0.0,
                          qm, dqm, ref_q, ref_dq, ref_ddq, gs, xcs, M0, b0, cmd, dxc, W)
                if st == 0:
                    signorm = sn
                ok = _apply(n, nx, hold == 1 and delay == 1, tau_lim, anti_windup,
                            cmd, prev_cmd, dxc, app, st == 0)
                for i in range(nx):
                    kxc[st, i] = dxc[i]
                if st == 0 and not ok:
                    status = STATUS_NONFINITE
                    break
            if st == 0:
                # ---- record sample k --------------------------------------------
                if save_every > 0 and k % save_every == 0:
                    s = k // save_every
                    for i in range(n):
                        out_q[s, i] = q[i]
                        out_dq[s, i] = dq[i]
                        out_tau[s, i] = app[i]
                    for i in range(nx):
                        out_xc[s, i] = xc[i]
                    out_sig[s] = signorm
                if do_metrics:
                    inwin = t >= w0 - 1e-9 * dt and t <= w1 + 1e-9 * dt
                    for i in range(n):
                        e = q[i] - ref_q[gi, i]
                        ae = abs(e)
                        for m in range(K):
                            if ae > tols[m]:
                                lastbad[m, i] = k
                        if inwin:
                            sumsq[i] += e * e
                            if ae > maxe[i]:
                                maxe[i] = ae
                            if last_w == k - 1 and last_w >= 0:
                                tv[i] += abs(app[i] - prev_tau[i])
                        if k > 0:
                            effort[i] += 0.5 * dt * (prev_tau[i] * prev_tau[i] + app[i] * app[i])
                        if abs(app[i]) > peak[i]:
                            peak[i] = abs(app[i])
                        prev_tau[i] = app[i]
                    if inwin:
                        cnt += 1
                        if first_w < 0:
                            first_w = k
                        last_w = k
                    if signorm >= 0.0:
                        sig_seen = True
                        if signorm > sig_band:
                            lastsig = k
                klast = k
                if k == N:
                    break
                if hold == 1:
                    # a sampled controller keeps the tick's derivative for its Euler update
                    for i in range(nx):
                        dxc_tick[i] = dxc[i]
            # ---- plant acceleration -----------------------------------------------
            if not _PLANT_ACCEL(pp, n, qs, dqs, app, dist, gs, M, C, G, rhs, acc, work, tw):
                status = STATUS_NONFINITE
                break
            for i in range(n):
                kq[st, i] = dqs[i]
                kdq[st, i] = acc[i]
        if status != STATUS_OK or k == N:
            break
        if not _advance(n, nx, hold, k % every == 0, every * dt, dt, q, dq, xc, kq, kdq, kxc, dxc_tick):
            status = STATUS_NONFINITE
            break
        for i in range(n):
            if abs(q[i]) > bound or abs(dq[i]) > bound:
                status = STATUS_DIVERGED
        if status != STATUS_OK:
            break
    # ---- finish metrics -------------------------------------------------------
    if do_metrics:
        failed = status != STATUS_OK
        for i in range(n):
            if failed or cnt == 0:
                out_m[i] = math.inf
                out_m[n + i] = math.inf
            else:
                out_m[i] = math.sqrt(sumsq[i] / cnt)
                out_m[n + i] = maxe[i]
            for m in range(K):
                lb = lastbad[m, i]
                if failed or lb == klast:
                    out_m[2 * n + m * n + i] = math.inf
                elif lb < 0:
                    out_m[2 * n + m * n + i] = t0
                else:
                    out_m[2 * n + m * n + i] = t0 + (lb + 1) * dt
            base = 2 * n + K * n
            out_m[base + i] = effort[i]
            out_m[base + n + i] = peak[i]
            if last_w > first_w:
                out_m[base + 2 * n + i] = tv[i] / ((last_w - first_w) * dt)
            else:
                out_m[base + 2 * n + i] = 0.0
        base = 5 * n + K * n
        if not sig_seen:
            out_m[base] = math.nan
        elif failed or lastsig == klast:
            out_m[base] = math.inf
        elif lastsig < 0:
            out_m[base] = t0
        else:
            out_m[base] = t0 + (lastsig + 1) * dt
        out_m[base + 1] = t0 + klast * dt
    return status, klast


def simulate_one(pcode, pp, mcode, mp, ccode, cg, co, n, nx,
                 ref_q, ref_dq, ref_ddq, dist,
                 q0, dq0, xc0, t0, dt, N,
                 hold, every, delay, tau_lim, anti_windup,
                 std_q, std_dq, quant, seed, noisy, bound,
                 save_every, out_q, out_dq, out_tau, out_xc, out_sig,
                 do_metrics, w0, w1, tols, sig_band, out_m):
    """Run one closed loop; returns (status, index of the last kept sample).

    A template bound per family by :func:`simulate_one_kernel`: it allocates the
    work buffers, then calls that family's compiled :func:`_run` (a plain Python
    copy for a single run, a compiled one inside the batch kernels)."""
    # --- buffers -------------------------------------------------------------
    q = q0.copy()
    dq = dq0.copy()
    xc = np.zeros(max(nx, 1))
    for i in range(nx):
        xc[i] = xc0[i]
    M = np.empty((n, n))
    C = np.empty((n, n))
    G = np.empty(n)
    M0 = np.empty((n, n))
    C0 = np.empty((n, n))
    G0 = np.empty(n)
    b0 = np.empty(n)
    rhs = np.empty(n)
    work = np.empty((n, n))
    W = np.zeros((8, n))
    qm = np.empty(n)
    dqm = np.empty(n)
    cmd = np.empty(n)
    app = np.zeros(n)
    prev_cmd = np.zeros(n)
    dxc = np.zeros(max(nx, 1))
    dxc_tick = np.zeros(max(nx, 1))
    qs = np.empty(n)
    dqs = np.empty(n)
    xcs = np.empty(max(nx, 1))
    kq = np.empty((4, n))
    kdq = np.empty((4, n))
    kxc = np.zeros((4, max(nx, 1)))
    acc = np.empty(n)
    # --- metrics accumulators ------------------------------------------------
    sumsq = np.zeros(n)
    maxe = np.zeros(n)
    lastbad = np.full((tols.shape[0], n), -1, dtype=np.int64)
    effort = np.zeros(n)
    peak = np.zeros(n)
    tv = np.zeros(n)
    prev_tau = np.zeros(n)
    tw = np.zeros(max(tree_work_size(n), 1))  # scratch of the tree plant family

    return _RUN(pcode, pp, mcode, mp, ccode, cg, co, n, nx,
                ref_q, ref_dq, ref_ddq, dist, t0, dt, N,
                hold, every, delay, tau_lim, anti_windup,
                std_q, std_dq, quant, seed, noisy, bound,
                save_every, out_q, out_dq, out_tau, out_xc, out_sig,
                do_metrics, w0, w1, tols, sig_band, out_m,
                q, dq, xc, M, C, G, M0, C0, G0, b0, rhs, work, W, qm, dqm, cmd, app, prev_cmd,
                dxc, dxc_tick, qs, dqs, xcs, kq, kdq, kxc, acc,
                sumsq, maxe, lastbad, effort, peak, tv, prev_tau, tw)


# ---- the real-time stepper (fixedtime.realtime) ---------------------------------
# One sampled-controller tick exactly as hold = 1 ("zoh") runs it above: the
# command from the state xc of this tick, saturation and anti-windup, then
# xc += period * dxc for the next tick. Its state lives in two arrays so that a
# call from Python passes few arguments (each costs dispatcher time):
#   I (int64): [mcode, ccode, n, nx, anti_windup, P, G, k_lo, O, options (O)]
#   F (float64): [t0, period, ||sigma||, lim (n), model params (P), gains (G),
#                 xc, dxc (max(nx, 1) each), M0, C0 (n*n each), G0, b0, cmd,
#                 tau (n each), W (8 n), tree scratch (tree_work_size(n))]
# and R (3, K, n) holds q_d, dq_d, ddq_d at the ticks k_lo .. k_lo + K - 1.
RT_OK = 0
RT_NEED_REFERENCE = 1  # tick outside the reference block: refill and call again
RT_OFF_GRID = 2        # t is not t0 + k period: pass the reference row explicitly
RT_NONFINITE = 3       # command or state derivative not finite (state unchanged)
RT_BAD_SIZE = 4        # q or dq has the wrong length


@njit(cache=True, inline="always")
def rt_offsets(n, nx, P, G):
    """Offsets of (lim, mp, cg, xc, dxc, M0, C0, G0, b0, cmd, tau, W) in the
    real-time float workspace, and its size (the tree scratch follows W)."""
    nxx = max(nx, 1)
    o_lim = 3
    o_mp = o_lim + n
    o_cg = o_mp + P
    o_xc = o_cg + G
    o_dxc = o_xc + nxx
    o_M0 = o_dxc + nxx
    o_C0 = o_M0 + n * n
    o_G0 = o_C0 + n * n
    o_b0 = o_G0 + n
    o_cmd = o_b0 + n
    o_tau = o_cmd + n
    o_W = o_tau + n
    size = o_W + 8 * n + tree_work_size(n)
    return o_lim, o_mp, o_cg, o_xc, o_dxc, o_M0, o_C0, o_G0, o_b0, o_cmd, o_tau, o_W, size


def control_tick(t, q, dq, gi, R, F, I):
    """One controller tick at time t from the measured q, dq; the applied
    torque is left in F (see the layout above). ``gi`` >= 0 takes reference row
    gi of R; gi < 0 finds the tick k of t and uses row k - k_lo. Returns an
    RT_* code; the state advances only on RT_OK.

    A template, compiled per model family and law by :func:`tick_kernel`."""
    n = I[2]  # I[0], I[1]: the model family and law codes this copy was compiled for
    nx = I[3]
    aw = I[4]
    P = I[5]
    Gn = I[6]
    k_lo = I[7]
    no = I[8]
    co = I[9:9 + no]
    if q.shape[0] != n or dq.shape[0] != n:
        return RT_BAD_SIZE
    period = F[1]
    if gi < 0:
        k = int(math.floor((t - F[0]) / period + 0.5))
        if abs(t - (F[0] + k * period)) > 1e-6 * period:
            return RT_OFF_GRID
        gi = k - k_lo
        if gi < 0 or gi >= R.shape[1]:
            return RT_NEED_REFERENCE
    o_lim, o_mp, o_cg, o_xc, o_dxc, o_M0, o_C0, o_G0, o_b0, o_cmd, o_tau, o_W, size = \
        rt_offsets(n, nx, P, Gn)
    nxx = max(nx, 1)
    lim = F[o_lim:o_lim + n]
    mp = F[o_mp:o_mp + P]
    cg = F[o_cg:o_cg + Gn]
    xc = F[o_xc:o_xc + nxx]
    dxc = F[o_dxc:o_dxc + nxx]
    M0 = F[o_M0:o_M0 + n * n].reshape((n, n))
    C0 = F[o_C0:o_C0 + n * n].reshape((n, n))
    G0 = F[o_G0:o_G0 + n]
    b0 = F[o_b0:o_b0 + n]
    cmd = F[o_cmd:o_cmd + n]
    app = F[o_tau:o_tau + n]
    W = F[o_W:o_W + 8 * n].reshape((8, n))
    tw = F[o_W + 8 * n:size]
    _MODEL_BIAS(mp, n, q, dq, M0, C0, G0, b0, tw)
    sn = _LAW(cg, co, n, t, period, q, dq, R[0], R[1], R[2], gi, xc, M0, b0, cmd, dxc, W)
    # the loop's own command application (no delay here) and Euler update
    if not _apply(n, nx, False, lim, aw, cmd, cmd, dxc, app, True):
        return RT_NONFINITE
    F[2] = sn
    _euler(nx, xc, period, dxc)
    return RT_OK


# ---- the specialisations ---------------------------------------------------------
# The templates above call these names; each compiled copy binds them to one plant
# family, model family and control law (fixedtime._kernels.families). Compiled on
# first use, cached on disk like every kernel, and kept here for the process.
_PLANT_ACCEL = _MODEL_BIAS = _LAW = _RUN = None


@functools.cache
def run_kernel(pcode, mcode, ccode, implicit=False):
    """The compiled :func:`_run` for plant family ``pcode``, model family
    ``mcode`` and control law ``ccode`` (``implicit``: the law's copy with its
    implicit discretisation, see :func:`~fixedtime._kernels.families.needs_implicit`)."""
    suffix, subs = loop_bindings(pcode, mcode, ccode, implicit)
    return specialise(_run, "_run__" + suffix, {"_nrt": False}, **subs)


@functools.cache
def simulate_one_kernel(pcode, mcode, ccode, compiled=False, implicit=False):
    """:func:`simulate_one` for one family (see :func:`run_kernel`).

    By default a plain Python copy: it allocates the buffers with NumPy and
    calls the compiled loop, so a single run compiles that loop and nothing
    around it (a compiled wrapper would make LLVM optimise and emit the whole
    loop a second time, for nothing but a handful of allocations). The buffers
    have one definition, this function's body. ``compiled=True`` gives the
    compiled copy that a batch kernel calls once per run. (Inlining it into the
    batch kernel at the Numba level is not possible: the Numba inliner refuses
    a function whose globals are bound this way.)"""
    suffix, _ = loop_bindings(pcode, mcode, ccode, implicit)
    run = run_kernel(pcode, mcode, ccode, implicit)
    if compiled:
        return specialise(simulate_one, "simulate_one__" + suffix, None, _RUN=run)
    return bind_globals(simulate_one, "simulate_one_py__" + suffix, _RUN=run)


@functools.cache
def tick_kernel(mcode, ccode, implicit=False):
    """The compiled :func:`control_tick` for model family ``mcode`` and law ``ccode``."""
    mname, _, bias = plant_family(mcode)
    lname, law = control_law(ccode, implicit)
    return specialise(control_tick, f"control_tick__{mname}_{lname}", {"_nrt": False},
                      _MODEL_BIAS=bias, _LAW=law)
