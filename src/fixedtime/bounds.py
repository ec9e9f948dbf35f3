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
from ._validate import integer

from .controllers.ftnsm import FTNSMGains

__all__ = ["theorem1_bound", "remark2_Ta", "remark2_Tb", "lemma1_time_bound", "lemma1_residual_set",
           "reduced_dynamics_rhs", "reduced_dynamics_time", "reduced_times", "theorem1_check",
           "settling_time_estimate", "SURFACES", "NORMS"]

SURFACES = ("ftnsm", "huang_jia", "ni")
THETA_SWITCHES = ("norm", "element")


def _gains(gains):
    if gains is None:
        return FTNSMGains()
    if not isinstance(gains, FTNSMGains):
        raise TypeError(f"gains must be FTNSMGains, got {type(gains).__name__}")
    return gains


def _n(n):
    return integer("n (number of joints)", n, minimum=1)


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
#: names of the joint reductions the stop test can use
NORMS = ("2", "max")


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


def _check_surface(surface, theta_switch):
    if surface not in SURFACES:
        raise ValueError(f"surface must be one of {', '.join(SURFACES)}; got {surface!r}")
    if theta_switch not in THETA_SWITCHES:
        raise ValueError(f"theta_switch must be one of {', '.join(THETA_SWITCHES)}; got {theta_switch!r}")


def reduced_dynamics_rhs(z, gains=None, surface="ftnsm", theta_switch="norm") -> np.ndarray:
    """dz1/dt = -chi(z1) (a1 sig^Theta(z1) + a2 sig^(T3/T4)(z1)) at the vector ``z``
    (plain Python floats; the solvers below integrate the same field in the
    variable P = |z1|^(1 - T3/T4))."""
    z = np.asarray(z, dtype=np.float64).ravel()
    if z.size == 0 or not np.isfinite(z).all():
        raise ValueError(f"z must be a finite vector, got {z!r}")
    _check_surface(surface, theta_switch)
    g, a1, a2 = _a12(gains, z.size)
    hi, r = g.Theta1 / g.Theta2, g.Theta3 / g.Theta4
    nrm = math.sqrt(float(z @ z))
    chi = 1.0 + 2.0 * g.Lambda_a * math.atan(g.Lambda_b * nrm ** g.Lambda_c) / math.pi if surface == "ftnsm" else 1.0
    element = surface == "ni" or (surface == "ftnsm" and theta_switch == "element")
    out = np.empty(z.size)
    for i, zi in enumerate(z.tolist()):
        th = hi if surface == "huang_jia" else _switch(abs(zi) if element else nrm, hi)
        out[i] = -chi * (a1[i] * _sig(zi, th) + a2[i] * _sig(zi, r))
    return out


# The solver integrates each |z1_i| in the variable P_i = |z1_i|^(1 - r) (Appendix A):
#     dP_i/dt = -(1 - r) chi (a1_i |z1_i|^(Theta_i - r) + a2_i),
# finite and nonzero at z1_i = 0, so a component crosses 0 transversally at a finite time and
# the singular |z|^r of the original variable is gone. For P_i <= 0 the component is read as
# z1_i = 0 (the right-hand side stays continuous there), which is how the true solution, stopped
# at the origin, enters chi and Theta. The sign of z1_i never changes on the surface and the
# field depends on |z1| only, so the magnitudes are all that is integrated. The field is the
# C engine's system SYS_REDUCED (ft_dopri.c), integrated by the package's one Dormand-Prince
# integrator (fixedtime._dopri); the stop-test quantity (||z1||_2, max_i |z1_i| or |z1_j|) is its
# monitor, which only decreases along a solution, so the time after which it stays <= tol,
# located on the dense output, is the first time it reaches tol. Level 0 (z1 = 0) is where the
# components it reads reach P <= 0.

_MAX_STEPS = 1_000_000
#: the smallest step [s] of the reduced solver (a step this short failing the error test is an error)
_H_MIN = 1e-13


def _norm_mode(norm, allow_each=False):
    if norm == 2 and not isinstance(norm, bool):
        norm = "2"
    if norm in NORMS:
        return NORMS.index(norm)
    raise ValueError("norm must be '2' (Euclidean norm of z1 over the joints) or 'max' (largest |z1_i|), "
                     f"got {norm!r}")


def _solve(z0, gains, levels, surface, theta_switch, mode, t_max, rtol, atol):
    """Run the compiled solver on validated input: returns T (B, L * J)."""
    Z0 = np.asarray(z0, dtype=np.float64)
    if Z0.ndim == 1:
        Z0 = Z0[None, :]
    if Z0.ndim != 2 or Z0.shape[1] == 0 or not np.isfinite(Z0).all():
        raise ValueError(f"z0 must be a finite (B, n) array of initial errors, got shape {np.shape(z0)}")
    _check_surface(surface, theta_switch)
    t_max = _pos("t_max", t_max)
    rtol = _pos("rtol", rtol)
    atol = _pos("atol", atol)
    n = Z0.shape[1]
    g, a1, a2 = _a12(gains, n)
    r = g.Theta3 / g.Theta4
    hi = g.Theta1 / g.Theta2
    use_chi = surface == "ftnsm"
    theta_mode = {"huang_jia": 2, "ni": 1}.get(surface, 0 if theta_switch == "norm" else 1)
    J = n if mode == 2 else 1
    T = np.empty((Z0.shape[0], levels.size * J))
    from . import _dopri as D

    p = np.concatenate([np.asarray(a1, dtype=np.float64), np.asarray(a2, dtype=np.float64),
                        [hi, r, float(g.Lambda_a), float(g.Lambda_b), float(g.Lambda_c)]])
    w = np.zeros(D.w_size(D.SYS_REDUCED, np.array([n, 0, 0, 0, 0], dtype=np.int64)))
    failed = {}
    for b in range(Z0.shape[0]):
        P0 = np.abs(Z0[b]) ** (1.0 - r)
        for j in range(J):
            ip = np.array([n, int(use_chi), theta_mode, mode, j], dtype=np.int64)
            for m, level in enumerate(levels):
                res, _, _ = D.integrate(D.SYS_REDUCED, p, ip, w, 0.0, t_max, P0, rtol, atol, _H_MIN, t_max,
                                        _MAX_STEPS, math.inf, 0, float(level))
                status = int(res[0])
                if status != D.ADAPT_OK:
                    failed.setdefault(D.ADAPT_STATUS[status], set()).add(b)
                T[b, m * J + j] = res[5]
    if failed:
        what = "; ".join(f"{len(rows)} start(s) {name}" for name, rows in sorted(failed.items()))
        raise RuntimeError(f"reduced dynamics: {what} (max_steps = {_MAX_STEPS} step attempts, smallest step "
                           f"{_H_MIN:g} s; rtol={rtol}, atol={atol}); loosen the tolerances")
    return T


def _levels(tolerances):
    tols = np.atleast_1d(np.asarray(tolerances, dtype=np.float64)).ravel()
    if tols.size == 0 or not (np.isfinite(tols).all() and (tols > 0).all()):
        raise ValueError(f"tolerances must be positive finite numbers, got {tolerances!r}")
    return tols


def reduced_times(z0, gains=None, tolerances=(0.1, 0.01, 0.001), surface="ftnsm", theta_switch="norm", *,
                  norm, t_max=1e3, rtol=1e-10, atol=1e-12):
    """Times [s] at which the reduced sliding dynamics of Theorem 1 started at
    each row of ``z0`` (B, n) first reach each tolerance [rad], and reach
    z1 = 0: returns (T (B, K), T0 (B,)); inf where not before ``t_max``.

    ``norm`` (required) names the reduction over the joints of the stop test:
    ``"2"``: ||z1||_2 <= tol (the norm Theorem 1 is stated in), ``"max"``:
    max_i |z1_i| <= tol (every joint within tol). ``surface`` (ftnsm,
    huang_jia, ni) and ``theta_switch`` (norm, element; ftnsm only) select the
    sliding variable.

    Integrated with an adaptive Dormand-Prince 5(4) method in
    P_i = |z1_i|^(1 - Theta3/Theta4) (Appendix A): relative tolerance
    ``rtol``, absolute ``atol`` (in P); each crossing is located by bisection
    on the dense output. Integrated by the C engine's Dormand-Prince integrator
    (:mod:`fixedtime._dopri`), one start and level after another.
    """
    mode = _norm_mode(norm)
    tols = _levels(tolerances)
    T = _solve(z0, gains, np.append(tols, 0.0), surface, theta_switch, mode, t_max, rtol, atol)
    return T[:, :-1].copy(), T[:, -1].copy()


def reduced_dynamics_time(z0, gains=None, tol=1e-6, surface="ftnsm", theta_switch="norm",
                          t_max=1e3, criterion="norm", rtol=1e-10, norm="2", atol=1e-12):
    """Time [s] at which the reduced sliding dynamics started at the single
    initial error ``z0`` (n,) first reach ``tol`` [rad].

    ``criterion="norm"`` returns one float: the first time the joint
    reduction ``norm`` of z1 is <= tol (``"2"``: ||z1||_2, the default,
    the norm of Theorem 1; ``"max"``: max_i |z1_i|). ``criterion="each"``
    returns one time per joint (|z1_i| <= tol). inf where not before
    ``t_max``. Same solver as :func:`reduced_times` (``rtol``, and ``atol``
    in the variable P = |z1|^(1 - Theta3/Theta4)).
    """
    z0 = np.asarray(z0, dtype=np.float64)
    if z0.ndim != 1 or z0.size == 0 or not np.isfinite(z0).all():
        raise ValueError(f"z0 must be a finite vector (one start), got {z0!r}")
    if criterion not in ("norm", "each"):
        raise ValueError(f"criterion must be 'norm' or 'each', got {criterion!r}")
    mode = 2 if criterion == "each" else _norm_mode(norm)
    tols = _levels(_pos("tol", tol))
    T = _solve(z0[None, :], gains, tols, surface, theta_switch, mode, t_max, rtol, atol)
    return float(T[0, 0]) if criterion == "norm" else T[0].copy()


def theorem1_check(gains=None, starts=None, tol=1e-6, surfaces=SURFACES, directions=((1.0, 1.0),),
                   theta_switch="norm", rtol=1e-8, norm="2"):
    """Integrate the reduced dynamics from initial errors z0 = s * d (each
    start s, each direction d) for each surface and compare the time to reach
    ``norm``(z1) <= tol (default the 2-norm, as Theorem 1 is stated) with the
    bounds: (15) for ftnsm, T_a for huang_jia, T_b (derived) for ni. ``rtol``:
    the integrator's relative tolerance. Returns a list of dict rows."""
    g = _gains(gains)
    _norm_mode(norm)
    try:
        starts = np.logspace(-1, 4, 11) if starts is None else np.asarray(starts, dtype=float).ravel()
        dirs = np.asarray(directions, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"starts must be numbers and directions a sequence of error directions (each n numbers), "
                        f"got starts={starts!r}, directions={directions!r}") from None
    if starts.size == 0 or not np.isfinite(starts).all() or not (starts > 0).all():
        raise ValueError(f"starts must be positive finite scales of the directions, got {starts.tolist()}")
    if dirs.ndim != 2 or dirs.shape[0] < 1 or dirs.shape[1] < 1:
        raise ValueError(f"directions must be a sequence of error directions of n numbers each, e.g. "
                         f"((1.0, 1.0),) for two joints; got {directions!r} (shape {dirs.shape})")
    if not np.isfinite(dirs).all() or not (np.abs(dirs).max(axis=1) > 0).all():
        raise ValueError(f"directions must be finite and non-zero, got {dirs.tolist()}")
    rows = []
    for d in dirs:
        n = d.size
        bounds = {"ftnsm": theorem1_bound(g, n)[1], "huang_jia": remark2_Ta(g, n),
                  "ni": remark2_Tb(g, n, "derived")}
        for surf in surfaces:
            T, _ = reduced_times(starts[:, None] * d[None, :], g, (tol,), surf, theta_switch, norm=norm, rtol=rtol)
            for s, tt in zip(starts, T[:, 0]):
                rows.append({"surface": surf, "direction": d.tolist(), "start": float(s),
                             "z0_norm": float(s * np.linalg.norm(d)), "tol": tol, "time": float(tt),
                             "bound": bounds[surf], "within": bool(tt <= bounds[surf])})
    return rows


def settling_time_estimate(gains=None, n=2, l=None):
    """A reconstruction of the paper's "T = T_bar + T_sigma ~ 21 s" (Section 4).

    T_sigma is the bound (15). T_bar of (47)-(52) cannot be evaluated as
    printed: (47) has the same exponent (phi+1)/2 on both terms (not a
    fixed-time inequality), Pi_1 is defined twice, l_i is a free constant
    (> 1/2), the bound h_bar of the estimation errors is unknown, and (52)
    mixes phi and phi_2. This function states one reading and evaluates it.

    Assumptions (also returned as text):

    * The reaching law (21) pairs alpha3 with sig^phi and alpha4 with
      sig^varphi (``second_exponent="varphi"``, the default reading). Far from
      the surface phi = phi1/phi2 > 1, so (47) is read as
      dV/dt <= -Pi_1 V^q2 - Pi_2 V^q1 + kappa with
      q2 = (1 + phi1/phi2)/2 > 1 (alpha3) and q1 = (1 + varphi)/2 < 1 (alpha4).
      The phi = 1 branch near the surface is not modelled.
    * Pi_1 is the printed first Pi_1, which has exactly the Lemma 3 form for
      the exponent q2 > 1: Pi_1 = 3^(1-q2) min(2^q2 n^(1-q2) alpha3, varpi^q2)
      (3 terms of V: sigma and the two estimation errors; n joints).
    * Pi_2 = min(2^q1 alpha4, varpi^q1): for q1 < 1 Lemma 2 applies and gives
      no factor 3^(1-q1) or n^(1-q1). (Lemma 3 (6) is false for exponents
      below 1: y = (1, 0, 0) gives 1 >= 3^(1-q1) > 1.) This is the printed
      Pi_2 with the exponent varphi in place of phi.
    * varpi = min_i ell_i d_i (2 l_i - 1)/(2 l_i), with l_1 = l_2 = l; Omega >= 1
      is dropped; the second printed Pi_1 is kappa's bound, which sets the
      residual set, not the time.
    * T_bar is Lemma 1's bound (4): 1/(Pi_2 (1 - q1)) + 1/(Pi_1 (q2 - 1)).

    ``l`` is the free constant l (default: a scan over 0.6 .. 1e3). Returns a
    dict with T_sigma, q1, q2, one row per l (varpi, Pi1, Pi2, T_bar, T),
    T_min and T_max over the rows, ``T_limit`` (T as l -> infinity, the
    infimum over all l; T grows without bound as l -> 1/2),
    ``l_for_paper_T`` (the l at which this reading gives 21 s, None if none
    does) and the assumptions as text.
    """
    g = _gains(gains)
    n = _n(n)
    T_sigma = theorem1_bound(g, n)[1]
    q1 = 0.5 * (1.0 + g.varphi)            # alpha4 sig^varphi: exponent below 1
    q2 = 0.5 * (1.0 + g.phi1 / g.phi2)     # alpha3 sig^phi, phi = phi1/phi2 far from the surface
    ls = [l] if l is not None else [0.6, 0.75, 1.0, 2.0, 5.0, 10.0, 100.0, 1000.0]

    def row(li):
        if isinstance(li, bool) or not isinstance(li, (int, float, np.integer, np.floating)) \
                or not math.isfinite(li) or not li > 0.5:
            raise ValueError(f"l must be a finite number > 1/2 (Appendix B, (40)), got {li!r}")
        li = float(li)
        varpi = min(g.ell1 * g.d1, g.ell2 * g.d2) * (2 * li - 1) / (2 * li)
        Pi1 = 3.0 ** (1.0 - q2) * min(2.0 ** q2 * n ** (1.0 - q2) * g.alpha3, varpi ** q2)
        Pi2 = min(2.0 ** q1 * g.alpha4, varpi ** q1)
        T_bar = lemma1_time_bound(Pi2, Pi1, q1, q2)
        return {"l": li, "varpi": varpi, "Pi1": Pi1, "Pi2": Pi2, "T_bar": T_bar, "T": T_bar + T_sigma}

    rows = [row(li) for li in ls]
    Ts = [r["T"] for r in rows]
    # l -> infinity: varpi -> min_i ell_i d_i
    vp = min(g.ell1 * g.d1, g.ell2 * g.d2)
    lim = lemma1_time_bound(min(2.0 ** q1 * g.alpha4, vp ** q1),
                            3.0 ** (1.0 - q2) * min(2.0 ** q2 * n ** (1.0 - q2) * g.alpha3, vp ** q2), q1, q2)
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
        "T_bar_limit": lim, "T_limit": lim + T_sigma, "paper_T": 21.0, "l_for_paper_T": l_paper,
        "assumptions": [
            "T_sigma: the bound (15) of Theorem 1 with the Section 4 gains.",
            "(47) read as dV/dt <= -Pi1 V^q2 - Pi2 V^q1 + kappa with q2 = (1+phi1/phi2)/2 > 1 from "
            "alpha3 sig^phi and q1 = (1+varphi)/2 < 1 from alpha4 sig^varphi, the pairing of the reaching "
            "law (21) (the printed (47) has the same exponent (phi+1)/2 twice, which is not a fixed-time "
            "inequality); the phi = 1 branch near the surface is not modelled.",
            "Pi1 = 3^(1-q2) min(2^q2 n^(1-q2) alpha3, varpi^q2), the printed first Pi1 (the Lemma 3 form, "
            "valid for q2 > 1); Pi2 = min(2^q1 alpha4, varpi^q1), Lemma 2 for q1 < 1, which has no factors "
            "3^(1-q1), n^(1-q1) (Lemma 3 is false below 1: y = (1, 0, 0)). The second printed Pi1 is "
            "kappa's bound and does not enter the time; Omega >= 1 is dropped.",
            "varpi = min_i ell_i d_i (2 l_i - 1)/(2 l_i) with the free constant l_1 = l_2 = l > 1/2 scanned.",
            "T_bar = Lemma 1 bound (4): 1/(Pi2 (1-q1)) + 1/(Pi1 (q2-1)); (52) as printed mixes phi and phi2 "
            "and cannot be evaluated.",
        ],
    }
