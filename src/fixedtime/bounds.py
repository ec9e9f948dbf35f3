"""Settling-time bounds of the paper: Theorem 1 (15), Remark 2 (T_a, T_b),
Lemma 1 (3)-(4), and a numerical check of Theorem 1 on the reduced sliding
dynamics.

All gains come from :class:`~fixedtime.controllers.FTNSMGains` (per-joint
alpha_1i, alpha_2i from ``gains.per_joint``). Notation: r = Theta3/Theta4,
h = Theta1/Theta2.

On the sliding surface (sigma = sigma_bar = 0) the tracking error obeys the
reduced dynamics

    dz1/dt = -chi(z1) (a1 sig^Theta(z1) + a2 sig^r(z1))

(the power branch of (13), which (14) and Theorem 1 use). Per surface:
``ftnsm`` uses chi(z1) = 1 + 2 La atan(Lb ||z1||^Lc) / pi and Theta switched on
||z1|| (``theta_switch="norm"``, as printed in (12)) or per element;
``huang_jia`` has chi = 1 and Theta = Theta1/Theta2 fixed; ``ni`` has chi = 1 and
Theta switched per element.
"""

from __future__ import annotations

import math

import numpy as np

from .controllers.ftnsm import FTNSMGains

__all__ = ["theorem1_bound", "remark2_Ta", "remark2_Tb", "lemma1_time_bound", "lemma1_residual_set",
           "reduced_dynamics_rhs", "reduced_dynamics_time", "theorem1_check", "settling_time_estimate",
           "SURFACES"]

SURFACES = ("ftnsm", "huang_jia", "ni")
THETA_SWITCHES = ("norm", "element")


def _gains(gains):
    if gains is None:
        return FTNSMGains()
    if not isinstance(gains, FTNSMGains):
        raise TypeError(f"gains must be FTNSMGains, got {type(gains).__name__}")
    return gains


def _n(n):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer (number of joints), got {n!r}")
    return int(n)


def _a12(gains, n):
    g = _gains(gains)
    n = _n(n)
    return g, g.per_joint("a1", n), g.per_joint("a2", n)


# ---- closed-form bounds --------------------------------------------------------------
def theorem1_bound(gains=None, n=2):
    """Theorem 1 (15): per joint
    T4 / (a1i (T4 - T3)) ln(1 + a1i / a2i) + T2 / (a1i (T1 - T2)) [s];
    returns (per_joint array, overall = max over joints)."""
    g, a1, a2 = _a12(gains, n)
    T1, T2, T3, T4 = g.Theta1, g.Theta2, g.Theta3, g.Theta4
    per = T4 / (a1 * (T4 - T3)) * np.log1p(a1 / a2) + T2 / (a1 * (T1 - T2))
    return per, float(per.max())


def remark2_Ta(gains=None, n=2, per_joint=False):
    """Remark 2, Huang and Jia (2017): max_i T4/(a2i (T4-T3)) + T2/(a1i (T1-T2)) [s]."""
    g, a1, a2 = _a12(gains, n)
    per = g.Theta4 / (a2 * (g.Theta4 - g.Theta3)) + g.Theta2 / (a1 * (g.Theta1 - g.Theta2))
    return per if per_joint else float(per.max())


def remark2_Tb(gains=None, n=2, variant="printed", per_joint=False):
    """Remark 2, Ni et al. (2016): max_i T4/(c (T4-T3)) ln(1 + a1i/a2i) + T2/(a1i (T1-T2)) [s]
    with c = a2i as printed (``variant="printed"``) or c = a1i as derived the
    way (15) is (``variant="derived"``; then T_b equals the bound (15), since
    that bound already drops chi >= 1)."""
    if variant not in ("printed", "derived"):
        raise ValueError(f"variant must be 'printed' or 'derived', got {variant!r}")
    g, a1, a2 = _a12(gains, n)
    c = a2 if variant == "printed" else a1
    per = g.Theta4 / (c * (g.Theta4 - g.Theta3)) * np.log1p(a1 / a2) + g.Theta2 / (a1 * (g.Theta1 - g.Theta2))
    return per if per_joint else float(per.max())


def _pos(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(v)) or not float(v) > 0:
        raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    return float(v)


def _lemma_args(alpha1, beta1, q1, q2):
    alpha1, beta1, q1, q2 = (_pos("alpha1", alpha1), _pos("beta1", beta1), _pos("q1", q1), _pos("q2", q2))
    if not q1 < 1.0:
        raise ValueError(f"q1 must satisfy 0 < q1 < 1 (Lemma 1), got {q1!r}")
    if not q2 > 1.0:
        raise ValueError(f"q2 must satisfy q2 > 1 (Lemma 1), got {q2!r}")
    return alpha1, beta1, q1, q2


def lemma1_time_bound(alpha1, beta1, q1, q2) -> float:
    """Lemma 1 (4): T <= 1/(alpha1 (1 - q1)) + 1/(beta1 (q2 - 1)) [s] for
    dV/dt <= -alpha1 V^q1 - beta1 V^q2 + nu_t, 0 < q1 < 1 < q2."""
    alpha1, beta1, q1, q2 = _lemma_args(alpha1, beta1, q1, q2)
    return 1.0 / (alpha1 * (1.0 - q1)) + 1.0 / (beta1 * (q2 - 1.0))


def lemma1_residual_set(alpha1, beta1, q1, q2, nu_t, nu_theta) -> float:
    """Lemma 1 (3): the level V_max of the residual set R_t = {V <= V_max},
    V_max = min((nu_t/((1-nu_theta) alpha1))^(1/q1), (nu_t/((1-nu_theta) beta1))^(1/q2))."""
    alpha1, beta1, q1, q2 = _lemma_args(alpha1, beta1, q1, q2)
    nu_t = _pos("nu_t", nu_t)
    nu_theta = _pos("nu_theta", nu_theta)
    if not nu_theta < 1.0:
        raise ValueError(f"nu_theta must satisfy 0 < nu_theta < 1, got {nu_theta!r}")
    k = nu_t / (1.0 - nu_theta)
    return min((k / alpha1) ** (1.0 / q1), (k / beta1) ** (1.0 / q2))


# ---- reduced sliding dynamics ----------------------------------------------------------
def _switch(arg, high):
    """Exact switching exponent: 1 below 1, ``high`` above, the midpoint at 1."""
    if arg > 1.0:
        return high
    if arg < 1.0:
        return 1.0
    return 0.5 + 0.5 * high


def _sig(x, a):
    if x == 0.0:
        return 0.0
    if a == 1.0:
        return x
    return math.copysign(abs(x) ** a, x)


class _RHS:
    """The reduced dynamics on plain floats (fast enough for thousands of steps)."""

    def __init__(self, gains, n, surface, theta_switch):
        if surface not in SURFACES:
            raise ValueError(f"surface must be one of {', '.join(SURFACES)}; got {surface!r}")
        if theta_switch not in THETA_SWITCHES:
            raise ValueError(f"theta_switch must be one of {', '.join(THETA_SWITCHES)}; got {theta_switch!r}")
        g, a1, a2 = _a12(gains, n)
        self.n = n
        self.a1 = [float(v) for v in a1]
        self.a2 = [float(v) for v in a2]
        self.hi = g.Theta1 / g.Theta2
        self.r = g.Theta3 / g.Theta4
        self.La, self.Lb, self.Lc = g.Lambda_a, g.Lambda_b, g.Lambda_c
        self.surface = surface
        self.element = surface == "ni" or (surface == "ftnsm" and theta_switch == "element")

    def __call__(self, z):
        nrm = math.sqrt(sum(v * v for v in z))
        if self.surface == "ftnsm":
            chi = 1.0 + 2.0 * self.La * math.atan(self.Lb * nrm ** self.Lc) / math.pi
        else:
            chi = 1.0
        th_n = _switch(nrm, self.hi)
        out = []
        for i, zi in enumerate(z):
            if self.surface == "huang_jia":
                th = self.hi
            elif self.element:
                th = _switch(abs(zi), self.hi)
            else:
                th = th_n
            out.append(-chi * (self.a1[i] * _sig(zi, th) + self.a2[i] * _sig(zi, self.r)))
        return out


def reduced_dynamics_rhs(z, gains=None, surface="ftnsm", theta_switch="norm") -> np.ndarray:
    """dz1/dt = -chi(z1) (a1 sig^Theta(z1) + a2 sig^(T3/T4)(z1)) at the vector ``z``."""
    z = np.asarray(z, dtype=np.float64).ravel()
    if z.size == 0 or not np.isfinite(z).all():
        raise ValueError(f"z must be a finite vector, got {z!r}")
    return np.array(_RHS(gains, z.size, surface, theta_switch)(z.tolist()))


# Dormand-Prince 5(4) tableau
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = ((),
      (1 / 5,),
      (3 / 40, 9 / 40),
      (44 / 45, -56 / 15, 32 / 9),
      (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
      (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
      (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
_B5 = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_B4 = (5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40)


def _dp_step(f, y, k1, h):
    n = len(y)
    ks = [k1]
    for s in range(1, 7):
        a = _A[s]
        ys = [y[i] + h * sum(a[j] * ks[j][i] for j in range(s)) for i in range(n)]
        ks.append(f(ys))
    y5 = [y[i] + h * sum(_B5[j] * ks[j][i] for j in range(7)) for i in range(n)]
    err = [h * sum((_B5[j] - _B4[j]) * ks[j][i] for j in range(7)) for i in range(n)]
    return y5, err, ks[6]


def reduced_dynamics_time(z0, gains=None, tol=1e-6, surface="ftnsm", theta_switch="norm",
                          t_max=1e3, criterion="norm", rtol=1e-10):
    """Time at which the reduced sliding dynamics started at ``z0`` first reach
    ``tol``: ||z1|| <= tol (``criterion="norm"``, returns a float) or each
    |z1_i| <= tol (``criterion="each"``, returns one time per joint) [s].

    Integrated with an adaptive Dormand-Prince 5(4) method (relative
    tolerance ``rtol``, absolute 1e-9 tol); the crossing is located by
    bisection on the step length. On the surface each |z1_i| decreases
    monotonically and reaches 0 in finite time; a component below 1e-3 tol
    (or one that a step carries through 0) is set to 0 and stays there.
    Returns inf where the tolerance is not reached before ``t_max``.
    """
    z0 = np.asarray(z0, dtype=np.float64).ravel()
    if z0.size == 0 or not np.isfinite(z0).all():
        raise ValueError(f"z0 must be a finite vector, got {z0!r}")
    tol = _pos("tol", tol)
    t_max = _pos("t_max", t_max)
    if criterion not in ("norm", "each"):
        raise ValueError(f"criterion must be 'norm' or 'each', got {criterion!r}")
    n = z0.size
    f = _RHS(gains, n, surface, theta_switch)
    dead = 1e-3 * tol
    atol = 1e-9 * tol

    def gfun(y):
        if criterion == "norm":
            return [math.sqrt(sum(v * v for v in y))]
        return [abs(v) for v in y]

    y = [0.0 if abs(v) <= dead else float(v) for v in z0]
    t = 0.0
    gy = gfun(y)
    times = [0.0 if gv <= tol else math.inf for gv in gy]
    k1 = f(y)
    fn = math.sqrt(sum(v * v for v in k1))
    yn = math.sqrt(sum(v * v for v in y))
    h = 1e-3 if fn == 0.0 else min(1e-2 * max(yn, tol) / fn, 1.0)
    steps = 0
    while any(math.isinf(x) for x in times) and t < t_max:
        steps += 1
        if steps > 2_000_000:
            raise RuntimeError("reduced_dynamics_time: too many steps")
        h = min(h, t_max - t)
        y5, err, k7 = _dp_step(f, y, k1, h)
        en = 0.0
        cnt = 0
        for i in range(n):
            if max(abs(y[i]), abs(y5[i])) <= dead or (y5[i] * y[i] < 0.0 and abs(y[i]) <= 10 * dead):
                continue
            sc = atol + rtol * max(abs(y[i]), abs(y5[i]))
            en += (err[i] / sc) ** 2
            cnt += 1
        en = math.sqrt(en / max(cnt, 1))
        if en > 1.0 or any(y5[i] * y[i] < 0.0 and abs(y[i]) > 10 * dead for i in range(n)):
            h *= max(0.2, 0.9 * en ** -0.2) if en > 1.0 else 0.5
            continue
        g5 = gfun(y5)
        for m, gv in enumerate(g5):
            if math.isinf(times[m]) and gv <= tol:
                # bisection on the step length from the accepted state y
                lo, hi = 0.0, h
                for _ in range(80):
                    mid = 0.5 * (lo + hi)
                    ym, _, _ = _dp_step(f, y, k1, mid)
                    if gfun(ym)[m] <= tol:
                        hi = mid
                    else:
                        lo = mid
                    if hi - lo <= 1e-13 * max(t, 1.0):
                        break
                times[m] = t + hi
        t += h
        y = [0.0 if (abs(v) <= dead or v * y[i] < 0.0) else v for i, v in enumerate(y5)]
        k1 = f(y) if any(v == 0.0 for v in y) else k7
        h *= min(5.0, 0.9 * en ** -0.2) if en > 0 else 5.0
    return times[0] if criterion == "norm" else np.array(times)


def theorem1_check(gains=None, starts=None, tol=1e-6, surfaces=SURFACES, directions=((1.0, 1.0),),
                   theta_switch="norm", rtol=1e-8):
    """Integrate the reduced dynamics from initial errors z0 = s * d (each
    start s, each direction d) for each surface and compare the time to reach
    ||z1|| <= tol with the bounds: (15) for ftnsm, T_a for huang_jia, T_b
    (derived) for ni. ``rtol``: the integrator's relative tolerance. Returns a
    list of dict rows."""
    g = _gains(gains)
    starts = np.logspace(-1, 4, 11) if starts is None else np.asarray(starts, dtype=float).ravel()
    rows = []
    for d in directions:
        d = np.asarray(d, dtype=float)
        n = d.size
        bounds = {"ftnsm": theorem1_bound(g, n)[1], "huang_jia": remark2_Ta(g, n),
                  "ni": remark2_Tb(g, n, "derived")}
        for surf in surfaces:
            for s in starts:
                tt = reduced_dynamics_time(s * d, g, tol, surface=surf, theta_switch=theta_switch, rtol=rtol)
                rows.append({"surface": surf, "direction": d.tolist(), "start": float(s),
                             "z0_norm": float(s * np.linalg.norm(d)), "tol": tol, "time": float(tt),
                             "bound": bounds[surf], "within": bool(tt <= bounds[surf])})
    return rows


def settling_time_estimate(gains=None, n=2, l=None):
    """A reconstruction of the paper's "T = T_bar + T_sigma ~ 21 s" (Section 4).

    T_sigma is the bound (15). T_bar of (47)-(52) cannot be evaluated as
    printed: Pi_1 is defined twice, l_i is a free constant (> 1/2), the bound
    h_bar of the estimation errors is unknown, and (52) mixes phi and phi_2.
    This function states one reading and evaluates it:

    * (47) is read as dV/dt <= -Pi_1 V^q1 - Pi_2 V^q2 + kappa with the two
      exponents the reaching law (21) supplies: q1 = (1 + varphi)/2 (< 1) and
      q2 = (1 + phi1/phi2)/2 (> 1, the phi branch far from the surface);
    * Pi_1 = 3^((1-varphi)/2) min(2^q1 n^((1-varphi)/2) alpha3, varpi^q1) and
      Pi_2 = min(2^q2 alpha4, varpi^q2), with varpi = min_i ell_i d_i (2 l_i - 1)/(2 l_i);
    * T_bar is Lemma 1's bound (4) for those constants (kappa does not enter it).

    ``l`` is the free constant l_1 = l_2 (default: a scan over 0.6 .. 1e3 is
    returned). Returns a dict with T_sigma, the T_bar and T for each l, and
    the assumptions as text; ``l_for_paper_T`` is the l at which this reading
    gives 21 s (None if none does).
    """
    g = _gains(gains)
    n = _n(n)
    T_sigma = theorem1_bound(g, n)[1]
    q1 = 0.5 * (1.0 + g.varphi)
    q2 = 0.5 * (1.0 + g.phi1 / g.phi2)
    ls = [float(l)] if l is not None else [0.6, 0.75, 1.0, 2.0, 5.0, 10.0, 100.0, 1000.0]
    def row(li):
        if not li > 0.5:
            raise ValueError(f"l must be > 1/2 (Appendix B, (40)), got {li!r}")
        varpi = min(g.ell1 * g.d1 * (2 * li - 1) / (2 * li), g.ell2 * g.d2 * (2 * li - 1) / (2 * li))
        Pi1 = 3.0 ** ((1.0 - g.varphi) / 2) * min(2.0 ** q1 * n ** ((1.0 - g.varphi) / 2) * g.alpha3, varpi ** q1)
        Pi2 = min(2.0 ** q2 * g.alpha4, varpi ** q2)
        T_bar = lemma1_time_bound(Pi1, Pi2, q1, q2)
        return {"l": li, "varpi": varpi, "Pi1": Pi1, "Pi2": Pi2, "T_bar": T_bar, "T": T_bar + T_sigma}

    rows = [row(li) for li in ls]
    Ts = [r["T"] for r in rows]
    # T decreases with l: the l that gives the paper's 21 s, if any (bisection)
    l_paper = None
    lo, hi = 0.5 + 1e-9, 1e6
    if row(hi)["T"] <= 21.0 <= row(lo)["T"]:
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if row(mid)["T"] > 21.0:
                lo = mid
            else:
                hi = mid
        l_paper = 0.5 * (lo + hi)
    return {
        "T_sigma": T_sigma, "q1": q1, "q2": q2, "rows": rows, "T_min": min(Ts), "T_max": max(Ts),
        "paper_T": 21.0, "l_for_paper_T": l_paper,
        "assumptions": [
            "T_sigma: the bound (15) of Theorem 1 with the Section 4 gains.",
            "(47) read as dV/dt <= -Pi1 V^q1 - Pi2 V^q2 + kappa with q1 = (1+varphi)/2 and "
            "q2 = (1+phi1/phi2)/2 (the printed (47) has the same exponent (phi+1)/2 twice, which is not "
            "a fixed-time inequality).",
            "Pi1 = 3^((1-varphi)/2) min(2^q1 n^((1-varphi)/2) alpha3, varpi^q1), "
            "Pi2 = min(2^q2 alpha4, varpi^q2); the printed Pi1 is defined twice, the second one is "
            "kappa's bound and does not enter the time.",
            "varpi_i = ell_i d_i (2 l_i - 1)/(2 l_i) with the free constant l_i > 1/2 scanned.",
            "T_bar = Lemma 1 bound (4) for (Pi1, Pi2, q1, q2); (52) as printed mixes phi and phi2 and "
            "cannot be evaluated.",
        ],
    }
