"""The reduced sliding dynamics of Theorem 1, integrated for many starts at once.

(Compiled Dormand-Prince 5(4) in the variable P = |z|^(1 - r); the crossing of
each tolerance is found by bisection on the step length. The norm over joints
of the stop test is the max, i.e. max_i |z1_i| <= tol.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .settings import SURFACES

# With P_i = |z1_i|^(1-r) (Appendix A), d P_i/dt = -(1-r) chi (a1_i |z1_i|^(Theta_i - r) + a2_i):
# finite and nonzero at z1_i = 0, so each component crosses 0 transversally at a finite time
# and the singular |z|^r of the original variable disappears. Extending the right-hand side
# to P_i < 0 with |z1_i| = max(P_i, 0)^(1/(1-r)) keeps it continuous, and a component that has
# crossed 0 contributes z1_i = 0 to chi and Theta exactly as the true (stopped) one does.
@njit(cache=True)
def _reduced_rhs(P, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, out):
    inv = 1.0 / (1.0 - r)
    s = 0.0
    for i in range(n):
        p = P[i]
        z = p ** inv if p > 0.0 else 0.0
        absz[i] = z
        s += z * z
    nrm = math.sqrt(s)
    chi = 1.0 + 2.0 * La * math.atan(Lb * nrm ** Lc) / math.pi if use_chi else 1.0
    if nrm > 1.0:
        th_norm = hi
    elif nrm < 1.0:
        th_norm = 1.0
    else:
        th_norm = 0.5 + 0.5 * hi
    for i in range(n):
        z = absz[i]
        if theta_mode == 0:
            th = th_norm
        elif theta_mode == 1:
            th = hi if z > 1.0 else (1.0 if z < 1.0 else 0.5 + 0.5 * hi)
        else:
            th = hi
        pw = z ** (th - r) if z > 0.0 else 0.0
        out[i] = -(1.0 - r) * chi * (a1[i] * pw + a2[i])


_DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_DP_A = np.array([
    [0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_DP_B5 = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_DP_B4 = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


@njit(cache=True)
def _dp_step(P, h, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, K, Y, absz, out, err):
    """One Dormand-Prince 5(4) step of length h from P (K[0] = f(P) given):
    5th-order result into ``out``, error estimate into ``err``; K[6] = f(out)."""
    for st in range(1, 7):
        for i in range(n):
            acc = P[i]
            for j in range(st):
                acc += h * _DP_A[st, j] * K[j, i]
            Y[i] = acc
        _reduced_rhs(Y, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, K[st])
    for i in range(n):
        y5 = P[i]
        e = 0.0
        for j in range(7):
            y5 += h * _DP_B5[j] * K[j, i]
            e += h * (_DP_B5[j] - _DP_B4[j]) * K[j, i]
        out[i] = y5
        err[i] = e


@njit(cache=True)
def _reduced_batch(Z0, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, levels, t_max, rtol, atol, T):
    """For each row of Z0 the first time at which max_i |z1_i| <= level_m^(1/(1-r))
    (``levels`` are in P units, ascending order not required; 0 means z1 = 0)."""
    B, n = Z0.shape
    L = levels.shape[0]
    P = np.empty(n)
    Pn = np.empty(n)
    Pm = np.empty(n)
    err = np.empty(n)
    K = np.empty((7, n))
    Km = np.empty((7, n))
    Y = np.empty(n)
    absz = np.empty(n)
    for b in range(B):
        pmax = 0.0
        for i in range(n):
            P[i] = abs(Z0[b, i]) ** (1.0 - r)
            pmax = max(pmax, P[i])
        remaining = 0
        for m in range(L):
            if pmax <= levels[m]:
                T[b, m] = 0.0
            else:
                T[b, m] = math.inf
                remaining += 1
        if remaining == 0:
            continue
        _reduced_rhs(P, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, K[0])
        fmax = 0.0
        for i in range(n):
            fmax = max(fmax, abs(K[0, i]))
        h = min(0.1, max(1e-8, 0.01 * pmax / max(fmax, 1e-300)))
        t = 0.0
        steps = 0
        while remaining > 0 and t < t_max and steps < 1_000_000:
            steps += 1
            h = min(h, t_max - t)
            _dp_step(P, h, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, K, Y, absz, Pn, err)
            en = 0.0
            cnt = 0
            for i in range(n):
                if P[i] > 0.0:
                    sc = atol + rtol * max(abs(P[i]), abs(Pn[i]))
                    en += (err[i] / sc) ** 2
                    cnt += 1
            en = math.sqrt(en / max(cnt, 1))
            if en > 1.0:
                h *= max(0.2, 0.9 * en ** -0.2)
                continue
            pn = -math.inf
            for i in range(n):
                pn = max(pn, Pn[i])
            for m in range(L):
                if math.isinf(T[b, m]) and pn <= levels[m]:
                    # bisection on the step length from the accepted state P
                    lo = 0.0
                    up = h
                    for _ in range(60):
                        mid = 0.5 * (lo + up)
                        for j in range(7):
                            for i in range(n):
                                Km[j, i] = K[j, i]
                        _dp_step(P, mid, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, Km, Y, absz,
                                 Pm, err)
                        pm = -math.inf
                        for i in range(n):
                            pm = max(pm, Pm[i])
                        if pm <= levels[m]:
                            up = mid
                        else:
                            lo = mid
                        if up - lo <= 1e-14 * max(1.0, t):
                            break
                    T[b, m] = t + up
                    remaining -= 1
            t += h
            for i in range(n):
                P[i] = Pn[i] if Pn[i] > 0.0 else 0.0
            _reduced_rhs(P, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, K[0])
            h *= min(5.0, 0.9 * en ** -0.2) if en > 0.0 else 5.0


def reduced_times(z0, gains=None, tolerances=(0.1, 0.01, 0.001), surface="ftnsm", theta_switch="norm",
                  t_max=1e3, rtol=1e-10, atol=1e-12):
    """Times [s] at which the reduced sliding dynamics of Theorem 1 from each
    row of ``z0`` (B, n) first satisfy max_i |z1_i| <= tol, for each tolerance,
    and reach z1 = 0: returns (T (B, K), T0 (B,)); inf if not before ``t_max``.

    Integrated in P_i = |z1_i|^(1 - Theta3/Theta4) (Appendix A) with an adaptive
    Dormand-Prince 5(4) step; the crossings are located by bisection on the
    step length."""
    from ...controllers.ftnsm import FTNSMGains

    g = FTNSMGains() if gains is None else gains
    if not isinstance(g, FTNSMGains):
        raise TypeError(f"gains must be FTNSMGains, got {type(g).__name__}")
    Z0 = np.ascontiguousarray(np.atleast_2d(np.asarray(z0, dtype=np.float64)))
    if Z0.ndim != 2 or not np.isfinite(Z0).all():
        raise ValueError(f"z0 must be a finite (B, n) array, got shape {np.shape(z0)}")
    if surface not in SURFACES:
        raise ValueError(f"surface must be one of {SURFACES}, got {surface!r}")
    if theta_switch not in ("norm", "element"):
        raise ValueError(f"theta_switch must be 'norm' or 'element', got {theta_switch!r}")
    tols = np.atleast_1d(np.asarray(tolerances, dtype=np.float64))
    if not (np.isfinite(tols).all() and (tols > 0).all()):
        raise ValueError(f"tolerances must be positive finite numbers, got {tolerances!r}")
    n = Z0.shape[1]
    r = g.Theta3 / g.Theta4
    hi = g.Theta1 / g.Theta2
    a1 = np.ascontiguousarray(g.per_joint("a1", n))
    a2 = np.ascontiguousarray(g.per_joint("a2", n))
    use_chi = surface == "ftnsm"
    theta_mode = {"huang_jia": 2, "ni": 1}.get(surface, 0 if theta_switch == "norm" else 1)
    levels = np.append(tols ** (1.0 - r), 0.0)
    T = np.empty((Z0.shape[0], levels.size))
    _reduced_batch(Z0, a1, a2, hi, r, g.Lambda_a, g.Lambda_b, g.Lambda_c, use_chi, theta_mode, levels,
                   float(t_max), float(rtol), float(atol), T)
    return T[:, :-1].copy(), T[:, -1].copy()


