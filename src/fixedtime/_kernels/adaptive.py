"""A compiled embedded adaptive Runge-Kutta integrator: Dormand-Prince 5(4).

The continuous-time certificate (:mod:`fixedtime.studies.certify.continuous`)
decides convergence of the continuous closed loop with an error-controlled
integration instead of a fixed step. The scheme is the classic DOPRI5 pair:

* seven stages, the last one at the new point (first same as last, FSAL: an
  accepted step costs six right-hand-side evaluations);
* local error estimate from the embedded 4th-order solution, measured in the
  mixed norm ||err_i / (atol + rtol max(|x_i|, |x_new_i|))||_rms;
* step-size control with safety factor 0.9, the new step between 0.2x and 10x
  the old one, no growth right after a rejected step, and the PI
  stabilisation (beta = 0.04) of Hairer, Norsett & Wanner, "Solving Ordinary
  Differential Equations I", Sec. II.4 and IV.2;
* the 4th-order continuous extension (dense output) of the same book, used to
  locate where a monitored quantity crosses a level inside a step.

Status codes (first event stops the run): ADAPT_OK reached t1; ADAPT_MIN_STEP
a step at the minimum step size h_min failed the error test (the integrator
cannot resolve the solution: the answer is undecided, not a pass);
ADAPT_MAX_STEPS the step budget was used up; ADAPT_NONFINITE a state or
derivative is not finite (or a mass matrix is not positive definite);
ADAPT_BOUND one of the first ``nb`` state components left [-bound, bound].

Which right-hand side: a code switch on a few built-in systems (SYS_*), not a
function passed as an argument. A Numba dispatcher passed as an argument
makes the caller's cache key a per-process type (the cache misses in every new
process), and a cached wrapper that passes a global dispatcher on is refused
by the cache ("uses dynamic globals"); both were tried. The closed loop inside
the switch is bound per plant family, model family and law by compiling a copy
of the templates with those names bound (:func:`kernels`), as the fixed-step
loop is: a direct call, which caches.

Systems and their arrays (p float64, ip int64, w float64 scratch; w[0] is the
right-hand side's report slot, whose maximum over accepted points the
integrator returns as ``peak``):

SYS_FIXED_TIME  scalar x' = -(sig^(1-m)(x) + sig^(1+m)(x)), p = [m]; monitor |x|.
SYS_OSCILLATOR  x' = v, v' = -w^2 x, p = [w]; monitor |x|.
SYS_CLOSED_LOOP the paper's closed loop, x = (q, dq, xc): true plant with the
                controller evaluated continuously (its state integrated with
                the plant), reference (27) and disturbance (26) in closed form;
                monitor ||q - q_ref(t)|| (2-norm, or max norm with ip flag);
                report slot: max_i |tau_i|. Layouts: see closed_loop_layout.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np

from .._cache import cached_njit, specialise
from .families import loop_bindings

ADAPT_OK = 0
ADAPT_MIN_STEP = 1
ADAPT_MAX_STEPS = 2
ADAPT_NONFINITE = 3
ADAPT_BOUND = 4
ADAPT_STATUS = ("ok", "min_step", "max_steps", "nonfinite", "bound")

SYS_FIXED_TIME = 0
SYS_OSCILLATOR = 1
SYS_CLOSED_LOOP = 2

# ---- closed-loop layouts ------------------------------------------------------
# p: [reference (8) | disturbance (5) | plant params (P1) | model params (P2) | gains (G)]
# ip: [pcode, mcode, ccode, n, nx, P1, P2, G, norm (0: 2-norm, 1: max), no, options (no)]
REF_KEYS = ("A", "W1", "W2", "P2", "DA", "DB", "DDA", "DDB")
DIST_KEYS = ("S1", "C2", "W2", "HF", "HW")
_NREF = 8
_NDIST = 5
_IP_OPT = 10  # first option code in ip


@cached_njit(inline="always")
def closed_loop_layout(n, nx, tws):
    """Offsets into the closed loop's float scratch w: (M, C, G, M0, C0, G0,
    b0, rhs, work, W, cmd, dxc, acc, Rq, Rdq, Rddq, dist, tw, size)."""
    nxx = max(nx, 1)
    o = 1
    oM = o
    oC = oM + n * n
    oG = oC + n * n
    oM0 = oG + n
    oC0 = oM0 + n * n
    oG0 = oC0 + n * n
    ob0 = oG0 + n
    orhs = ob0 + n
    owork = orhs + n
    oW = owork + n * n
    ocmd = oW + 8 * n
    odxc = ocmd + n
    oacc = odxc + nxx
    oRq = oacc + n
    oRdq = oRq + n
    oRddq = oRdq + n
    odist = oRddq + n
    otw = odist + n
    size = otw + max(tws, 1)
    return (oM, oC, oG, oM0, oC0, oG0, ob0, orhs, owork, oW, ocmd, odxc, oacc, oRq, oRdq, oRddq, odist, otw,
            size)


@cached_njit(inline="always")
def paper_reference(p, t, Rq, Rdq, Rddq):
    """Reference (27) and its derivatives at time t from the constants p[0:8]
    (PaperReference.CONSTANTS), written as its ``evaluate`` writes them."""
    A = p[0]
    W1 = p[1]
    W2 = p[2]
    P2 = p[3]
    ca = math.cos(W1 * t)
    sa = math.sin(W1 * t)
    cb = math.cos(W2 * t - P2)
    sb = math.sin(W2 * t - P2)
    a = A * ca
    b = A * cb
    da = -p[4] * sa
    db = -p[5] * sb
    dda = -p[6] * ca
    ddb = -p[7] * cb
    Rq[0] = a + b
    Rq[1] = b - a
    Rdq[0] = da + db
    Rdq[1] = db - da
    Rddq[0] = dda + ddb
    Rddq[1] = ddb - dda


@cached_njit(inline="always")
def paper_disturbance(p, t, d):
    """Disturbance (26) at time t from the constants p[8:13]
    (PaperDisturbance.CONSTANTS), written as its ``evaluate`` writes it."""
    hf = p[_NREF + 3] * math.sin(p[_NREF + 4] * math.pi * t)
    d[0] = p[_NREF] * math.sin(t) + hf
    d[1] = p[_NREF + 1] * math.cos(p[_NREF + 2] * t) + hf


def _closed_loop_rhs(t, x, p, ip, w, dx):
    """The closed loop's right-hand side; a template bound per plant family,
    model family and law like the fixed-step loop (fixedtime._kernels.families)."""
    n = ip[3]
    nx = ip[4]
    P1 = ip[5]
    P2 = ip[6]
    Gn = ip[7]
    no = ip[9]
    co = ip[_IP_OPT:_IP_OPT + no]
    o = _NREF + _NDIST
    pp = p[o:o + P1]
    mp = p[o + P1:o + P1 + P2]
    cg = p[o + P1 + P2:o + P1 + P2 + Gn]
    tws = w.shape[0]  # upper bound; the layout only needs the start of tw
    (oM, oC, oG, oM0, oC0, oG0, ob0, orhs, owork, oW, ocmd, odxc, oacc, oRq, oRdq, oRddq, odist, otw,
     size) = closed_loop_layout(n, nx, 1)
    M = w[oM:oM + n * n].reshape((n, n))
    C = w[oC:oC + n * n].reshape((n, n))
    G = w[oG:oG + n]
    M0 = w[oM0:oM0 + n * n].reshape((n, n))
    C0 = w[oC0:oC0 + n * n].reshape((n, n))
    G0 = w[oG0:oG0 + n]
    b0 = w[ob0:ob0 + n]
    rhs = w[orhs:orhs + n]
    work = w[owork:owork + n * n].reshape((n, n))
    W = w[oW:oW + 8 * n].reshape((8, n))
    cmd = w[ocmd:ocmd + n]
    dxc = w[odxc:odxc + max(nx, 1)]
    acc = w[oacc:oacc + n]
    Rq = w[oRq:oRq + n].reshape((1, n))
    Rdq = w[oRdq:oRdq + n].reshape((1, n))
    Rddq = w[oRddq:oRddq + n].reshape((1, n))
    dist = w[odist:odist + n].reshape((1, n))
    tw = w[otw:tws]
    q = x[0:n]
    dq = x[n:2 * n]
    xc = x[2 * n:2 * n + max(nx, 1)]
    paper_reference(p, t, Rq[0], Rdq[0], Rddq[0])
    paper_disturbance(p, t, dist[0])
    _MODEL_BIAS(mp, n, q, dq, M0, C0, G0, b0, tw)
    _LAW(cg, co, n, t, 0.0, q, dq, Rq, Rdq, Rddq, 0, xc, M0, b0, cmd, dxc, W)
    peak = 0.0
    for i in range(n):
        c = cmd[i]
        if not math.isfinite(c):
            return False
        if abs(c) > peak:
            peak = abs(c)
    w[0] = peak
    if not _PLANT_ACCEL(pp, n, q, dq, cmd, dist, 0, M, C, G, rhs, acc, work, tw):
        return False
    for i in range(n):
        dx[i] = dq[i]
        dx[n + i] = acc[i]
    for i in range(nx):
        dx[2 * n + i] = dxc[i]
    for i in range(x.shape[0]):
        if not math.isfinite(dx[i]):
            return False
    return True


def _rhs(code, t, x, p, ip, w, dx):
    """dx = f(t, x) of system ``code``; False when it cannot be evaluated
    (non-finite, or a mass matrix that is not positive definite).

    A template (see :func:`kernels`), compiled as a function of its own, not
    inlined: the integrator calls it from several places, and inlining the
    closed loop at each of them multiplied the compile time. Without
    Numba's reference counting (it allocates nothing): each of its array views
    would otherwise cost an atomic increment and decrement per call."""
    if code == SYS_CLOSED_LOOP:
        return _CL_RHS(t, x, p, ip, w, dx)
    if code == SYS_FIXED_TIME:
        m = p[0]
        y = x[0]
        ay = abs(y)
        if ay == 0.0:
            dx[0] = 0.0
        else:
            v = ay ** (1.0 - m) + ay ** (1.0 + m)
            dx[0] = -v if y > 0.0 else v
        w[0] = abs(dx[0])
        return math.isfinite(dx[0])
    # SYS_OSCILLATOR
    om = p[0]
    dx[0] = x[1]
    dx[1] = -om * om * x[0]
    w[0] = 0.0
    return math.isfinite(dx[0]) and math.isfinite(dx[1])


@cached_njit(inline="always")
def _monitor(code, t, x, p, ip):
    """The monitored quantity: ||q - q_ref(t)|| for the closed loop, |x_0| otherwise."""
    if code == SYS_CLOSED_LOOP:
        n = ip[3]
        A = p[0]
        a = A * math.cos(p[1] * t)
        b = A * math.cos(p[2] * t - p[3])
        e0 = x[0] - (a + b)
        e1 = x[1] - (b - a)
        if n != 2:
            return math.inf
        if ip[8] == 1:
            return max(abs(e0), abs(e1))
        return math.sqrt(e0 * e0 + e1 * e1)
    return abs(x[0])


# ---- Dormand-Prince 5(4) coefficients -------------------------------------------
_C2 = 1.0 / 5.0
_C3 = 3.0 / 10.0
_C4 = 4.0 / 5.0
_C5 = 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31 = 3.0 / 40.0
_A32 = 9.0 / 40.0
_A41 = 44.0 / 45.0
_A42 = -56.0 / 15.0
_A43 = 32.0 / 9.0
_A51 = 19372.0 / 6561.0
_A52 = -25360.0 / 2187.0
_A53 = 64448.0 / 6561.0
_A54 = -212.0 / 729.0
_A61 = 9017.0 / 3168.0
_A62 = -355.0 / 33.0
_A63 = 46732.0 / 5247.0
_A64 = 49.0 / 176.0
_A65 = -5103.0 / 18656.0
_A71 = 35.0 / 384.0
_A73 = 500.0 / 1113.0
_A74 = 125.0 / 192.0
_A75 = -2187.0 / 6784.0
_A76 = 11.0 / 84.0
# error = 5th-order minus embedded 4th-order weights
_E1 = 71.0 / 57600.0
_E3 = -71.0 / 16695.0
_E4 = 71.0 / 1920.0
_E5 = -17253.0 / 339200.0
_E6 = 22.0 / 525.0
_E7 = -1.0 / 40.0
# dense output (4th order)
_D1 = -12715105075.0 / 11282082432.0
_D3 = 87487479700.0 / 32700410799.0
_D4 = -10690763975.0 / 1880347072.0
_D5 = 701980252875.0 / 199316789632.0
_D6 = -1453857185.0 / 822651844.0
_D7 = 69997945.0 / 29380423.0

_SAFETY = 0.9
_FAC_MIN = 0.2   # smallest ratio new step / old step
_FAC_MAX = 10.0  # largest ratio new step / old step
_BETA = 0.04     # PI stabilisation of the step-size control


@cached_njit(inline="always")
def _dense(y0, y1, h, K, theta, out, dim):
    """The 4th-order continuous extension at t_old + theta h of the step
    y0 -> y1 with stage slopes K[0..6]."""
    th1 = 1.0 - theta
    for i in range(dim):
        ydiff = y1[i] - y0[i]
        bspl = h * K[0, i] - ydiff
        r4 = ydiff - h * K[6, i] - bspl
        r5 = h * (_D1 * K[0, i] + _D3 * K[2, i] + _D4 * K[3, i] + _D5 * K[4, i] + _D6 * K[5, i]
                  + _D7 * K[6, i])
        out[i] = y0[i] + theta * (ydiff + th1 * (bspl + theta * (r4 + th1 * r5)))


def _integrate(code, p, ip, w, t0, t1, x, rtol, atol, h_min, h_max, max_steps, bound, nb, level,
               K, xs, xn, xi, res, path, save_every):
    """The loop of :func:`integrate` on caller-provided buffers (x holds the
    initial state and ends as the final one). res receives
    [status, t_end, accepted, rejected, min_step, settle_time, peak, last_above, max_step]."""
    dim = x.shape[0]
    t = t0
    status = ADAPT_OK
    accepted = 0
    rejected = 0
    min_h = math.inf
    max_h = 0.0
    # derivative at the start (stage 1 of the first step)
    if not _RHS(code, t, x, p, ip, w, K[0]):
        status = ADAPT_NONFINITE
    peak = w[0]
    g = _monitor(code, t, x, p, ip)
    settle = t0 if g <= level else math.inf
    last_above = t0 if g > level else -math.inf
    npath = 0
    if save_every > 0 and path.shape[0] > 0:
        path[0, 0] = t
        path[0, 1] = g
        path[0, 2] = peak
        npath = 1
    h = 0.0
    if status == ADAPT_OK:
        # initial step (Hairer, Norsett & Wanner II.4)
        d0 = 0.0
        d1 = 0.0
        for i in range(dim):
            sk = atol + rtol * abs(x[i])
            d0 += (x[i] / sk) ** 2
            d1 += (K[0, i] / sk) ** 2
        d0 = math.sqrt(d0 / dim)
        d1 = math.sqrt(d1 / dim)
        h0 = 0.01 * d0 / d1 if d0 > 1e-5 and d1 > 1e-5 else 1e-6
        h0 = min(h0, h_max, t1 - t0)
        for i in range(dim):
            xs[i] = x[i] + h0 * K[0, i]
        if not _RHS(code, t + h0, xs, p, ip, w, K[1]):
            h = max(h0 * 1e-3, h_min)
        else:
            d2 = 0.0
            for i in range(dim):
                sk = atol + rtol * abs(x[i])
                d2 += ((K[1, i] - K[0, i]) / sk) ** 2
            d2 = math.sqrt(d2 / dim) / h0
            dm = max(d1, d2)
            h1 = (0.01 / dm) ** 0.2 if dm > 1e-15 else max(1e-6, h0 * 1e-3)
            h = min(100.0 * h0, h1)
        h = max(min(h, h_max), h_min)
    facold = 1e-4
    last_rejected = False
    attempts = 0
    expo = 0.2 - _BETA * 0.75
    while status == ADAPT_OK and t < t1:
        if attempts >= max_steps:
            status = ADAPT_MAX_STEPS
            break
        attempts += 1
        last = False
        if t + h >= t1 or t + 1.01 * h >= t1:
            h = t1 - t
            last = True
        # ---- stages 2..7 -----------------------------------------------------------
        ok = True
        for i in range(dim):
            xs[i] = x[i] + h * _A21 * K[0, i]
        ok = _RHS(code, t + _C2 * h, xs, p, ip, w, K[1])
        if ok:
            for i in range(dim):
                xs[i] = x[i] + h * (_A31 * K[0, i] + _A32 * K[1, i])
            ok = _RHS(code, t + _C3 * h, xs, p, ip, w, K[2])
        if ok:
            for i in range(dim):
                xs[i] = x[i] + h * (_A41 * K[0, i] + _A42 * K[1, i] + _A43 * K[2, i])
            ok = _RHS(code, t + _C4 * h, xs, p, ip, w, K[3])
        if ok:
            for i in range(dim):
                xs[i] = x[i] + h * (_A51 * K[0, i] + _A52 * K[1, i] + _A53 * K[2, i] + _A54 * K[3, i])
            ok = _RHS(code, t + _C5 * h, xs, p, ip, w, K[4])
        if ok:
            for i in range(dim):
                xs[i] = x[i] + h * (_A61 * K[0, i] + _A62 * K[1, i] + _A63 * K[2, i] + _A64 * K[3, i]
                                    + _A65 * K[4, i])
            ok = _RHS(code, t + h, xs, p, ip, w, K[5])
        if ok:
            for i in range(dim):
                xn[i] = x[i] + h * (_A71 * K[0, i] + _A73 * K[2, i] + _A74 * K[3, i] + _A75 * K[4, i]
                                    + _A76 * K[5, i])
            ok = _RHS(code, t + h, xn, p, ip, w, K[6])
        err = math.inf
        if ok:
            e2 = 0.0
            for i in range(dim):
                ei = h * (_E1 * K[0, i] + _E3 * K[2, i] + _E4 * K[3, i] + _E5 * K[4, i] + _E6 * K[5, i]
                          + _E7 * K[6, i])
                sk = atol + rtol * max(abs(x[i]), abs(xn[i]))
                e2 += (ei / sk) ** 2
            err = math.sqrt(e2 / dim)
            if not math.isfinite(err):
                err = math.inf
        if err <= 1.0:
            # ---- accept -----------------------------------------------------------
            fac11 = err ** expo
            fac = fac11 / facold ** _BETA
            fac = max(1.0 / _FAC_MAX, min(1.0 / _FAC_MIN, fac / _SAFETY))
            h_new = h / fac
            facold = max(err, 1e-4)
            accepted += 1
            if not last:
                if h < min_h:
                    min_h = h
            if h > max_h:
                max_h = h
            t_old = t
            t = t1 if last else t + h
            g_new = _monitor(code, t, xn, p, ip)
            if g_new > level:
                last_above = t
                settle = math.inf
            elif g <= level:
                pass
            else:
                # crossing down inside the step: bisect on the dense output
                lo = 0.0
                hi = 1.0
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    _dense(x, xn, h, K, mid, xi, dim)
                    if _monitor(code, t_old + mid * h, xi, p, ip) > level:
                        lo = mid
                    else:
                        hi = mid
                    if (hi - lo) * h <= 1e-15 * max(1.0, abs(t)):
                        break
                settle = t_old + hi * h
            g = g_new
            if w[0] > peak:
                peak = w[0]
            for i in range(dim):
                x[i] = xn[i]
                K[0, i] = K[6, i]
            if save_every > 0 and accepted % save_every == 0 and npath < path.shape[0]:
                path[npath, 0] = t
                path[npath, 1] = g
                path[npath, 2] = w[0]
                npath += 1
            for i in range(dim):
                if not math.isfinite(x[i]):
                    status = ADAPT_NONFINITE
            for i in range(nb):
                if abs(x[i]) > bound:
                    status = ADAPT_BOUND
            if last_rejected:
                h_new = min(h_new, h)
            last_rejected = False
            h = max(min(h_new, h_max), h_min)
        else:
            # ---- reject -----------------------------------------------------------
            rejected += 1
            last_rejected = True
            if h <= h_min:
                status = ADAPT_MIN_STEP if ok else ADAPT_NONFINITE
                break
            if ok:
                fac11 = err ** expo
                h = h / min(1.0 / _FAC_MIN, fac11 / _SAFETY)
            else:
                h = h * _FAC_MIN  # the RHS failed at a stage: shrink and retry
            h = max(h, h_min)
    res[0] = status
    res[1] = t
    res[2] = accepted
    res[3] = rejected
    res[4] = min_h
    res[5] = settle
    res[6] = peak
    res[7] = last_above
    res[8] = max_h
    res[9] = npath
    return status


def _integrate_from(code, p, ip, w, t0, t1, x0, rtol, atol, h_min, h_max, max_steps, bound, nb, level,
                    save_every, max_saved):
    """The allocating entry point of :func:`integrate` (a template, see :func:`kernels`)."""
    dim = x0.shape[0]
    x = x0.copy()
    K = np.zeros((7, dim))
    xs = np.empty(dim)
    xn = np.empty(dim)
    xi = np.empty(dim)
    res = np.zeros(10)
    path = np.zeros((max(max_saved, 0), 3))
    _INTEGRATE(code, p, ip, w, t0, t1, x, rtol, atol, h_min, h_max, max_steps, bound, nb, level,
               K, xs, xn, xi, res, path, save_every)
    return res, x, path[:int(res[9])]


def _rhs_once(code, t, x, p, ip, w):
    dx = np.zeros(x.shape[0])
    ok = _RHS(code, t, x, p, ip, w, dx)
    return ok, dx, w[0]


@cached_njit
def dense_once(y0, y1, h, K, theta):
    """The dense output of one step (for tests)."""
    out = np.empty(y0.shape[0])
    _dense(y0, y1, h, K, theta, out, y0.shape[0])
    return out


# ---- the specialisations ---------------------------------------------------------
# The integrator is a template over its right-hand side, the right-hand side over
# the closed loop, and the closed loop over the plant family, model family and law
# (as the fixed-step loop is, see fixedtime._kernels.families): a certificate of
# the paper's arm compiles the two-link arm and FTNSM only.
_PLANT_ACCEL = _MODEL_BIAS = _LAW = _CL_RHS = _RHS = _INTEGRATE = None


@cached_njit(inline="always")
def _no_closed_loop(t, x, p, ip, w, dx):
    return False


@functools.cache
def kernels(pcode=None, mcode=None, ccode=None):
    """The compiled ``integrate`` and ``rhs_once`` for the closed loop of one
    plant family, model family and law; without codes, for the scalar test
    systems only (SYS_FIXED_TIME, SYS_OSCILLATOR)."""
    if pcode is None:
        suffix, cl = "scalar", _no_closed_loop
    else:
        suffix, subs = loop_bindings(pcode, mcode, ccode)
        cl = specialise(_closed_loop_rhs, "_closed_loop_rhs__" + suffix, {"inline": "always"}, **subs)
    rhs = specialise(_rhs, "_rhs__" + suffix, {"_nrt": False}, _CL_RHS=cl)
    core = specialise(_integrate, "_integrate__" + suffix, {"_nrt": False}, _RHS=rhs)
    return SimpleNamespace(integrate=specialise(_integrate_from, "integrate__" + suffix, _INTEGRATE=core),
                           rhs_once=specialise(_rhs_once, "rhs_once__" + suffix, _RHS=rhs))


def _kernels_for(code, ip):
    if code == SYS_CLOSED_LOOP:
        return kernels(int(ip[0]), int(ip[1]), int(ip[2]))
    return kernels()


def integrate(code, p, ip, w, t0, t1, x0, rtol, atol, h_min, h_max, max_steps, bound, nb, level,
              save_every, max_saved):
    """Integrate system ``code`` from (t0, x0) to t1 with DOPRI5 at (rtol,
    atol), steps in [h_min, h_max], at most ``max_steps`` step attempts.

    Returns (res, x_end, path): res = [status, t_end, accepted steps,
    rejected steps, smallest accepted step (the final step, cut to land on
    t1, excluded), settle time (the time after which the monitored quantity
    stays <= level up to t_end, located on the dense output; inf if it is
    above at t_end), peak of the report slot over accepted points, last
    accepted time above the level, largest accepted step, saved rows];
    path holds (t, monitored value, report slot) every ``save_every``
    accepted steps (0: none), at most ``max_saved`` rows. The closed loop
    (``SYS_CLOSED_LOOP``) runs the kernel compiled for its families
    (ip[0], ip[1], ip[2]), compiled on first use."""
    return _kernels_for(code, ip).integrate(code, p, ip, w, t0, t1, x0, rtol, atol, h_min, h_max, max_steps,
                                            bound, nb, level, save_every, max_saved)


def rhs_once(code, t, x, p, ip, w):
    """f(t, x) of system ``code`` (for tests and checks): (ok, dx, report slot)."""
    return _kernels_for(code, ip).rhs_once(code, t, x, p, ip, w)
