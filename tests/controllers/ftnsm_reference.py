"""An independent NumPy transcription of the paper's FTNSM equations, for the tests.

Written from the paper and docs/paper-notes.md, not from the library: sliding variable
(12)-(14) with chi and the switching exponent Theta, the reaching law (21)-(22)
and the adaptive term (23) in the three readings of docs/paper-notes.md. ``sbar_switch`` is
the default ``ignore`` here (the branch of (13) by |z1_i| >= Delta alone).
"""

from __future__ import annotations

import math

import numpy as np


def switch(arg, high):
    """1 below the switch, ``high`` above, the exact midpoint on it."""
    if arg > 1.0:
        return high
    if arg < 1.0:
        return 1.0
    return (1.0 + high) / 2.0


def sig(x, a):
    return np.sign(x) * np.abs(x) ** a


def j_coeffs(g, Delta, j_coeff):
    r = g.Theta3 / g.Theta4
    if j_coeff == "derived":
        return (2.0 - r) * Delta ** (r - 1.0), (r - 1.0) * Delta ** (r - 2.0)
    # the printed parenthesisation, read literally
    return ((2.0 * g.Theta4 - g.Theta3 / g.Theta4) * Delta ** (r - 1.0),
            (g.Theta3 - g.Theta4 / g.Theta4) * Delta ** (r - 2.0))


def sigma_d(z1, g, Delta, j_coeff="derived"):
    r = g.Theta3 / g.Theta4
    j1, j2 = j_coeffs(g, Delta, j_coeff)
    out = np.empty_like(z1)
    for i, z in enumerate(z1):
        if abs(z) >= Delta[i]:
            out[i] = math.copysign(abs(z) ** r, z) if z != 0 else 0.0
        else:
            out[i] = j1[i] * z + j2[i] * np.sign(z) * z * z
    return out


def chi(z1, g):
    return 1.0 + 2.0 * g.Lambda_a * math.atan(g.Lambda_b * np.linalg.norm(z1) ** g.Lambda_c) / math.pi


def thetas(z1, g, theta_switch="norm", surface="ftnsm"):
    hi = g.Theta1 / g.Theta2
    if surface == "huang_jia":
        return np.full(z1.size, hi)
    if surface == "ni" or theta_switch == "element":
        return np.array([switch(abs(z), hi) for z in z1])
    return np.full(z1.size, switch(float(np.linalg.norm(z1)), hi))


def sigma(z1, z2, g, a1, a2, Delta, *, j_coeff="derived", theta_switch="norm", surface="ftnsm"):
    """Eq. (12) (or the Remark 2 variable ``surface``)."""
    c = chi(z1, g) if surface == "ftnsm" else 1.0
    th = thetas(z1, g, theta_switch, surface)
    S = a1 * np.array([sig(z, t) for z, t in zip(z1, th)]) + a2 * sigma_d(z1, g, Delta, j_coeff)
    return z2 + c * S


def reach(s, g, *, phi_switch="norm", second_exponent="varphi"):
    """Omega(sigma) (alpha3 sig^phi + alpha4 sig^(varphi or phi) + alpha5 sigma), (21)-(22)."""
    ns = float(np.linalg.norm(s))
    hi = g.phi1 / g.phi2
    if phi_switch == "element":
        ph = np.array([switch(abs(x), hi) for x in s])
    else:
        ph = np.full(s.size, switch(ns, hi))
    e2 = ph if second_exponent == "phi" else np.full(s.size, g.varphi)
    Omega = 1.0 + g.Psi - g.Psi * math.exp(-g.nu * ns ** g.mu)
    return Omega * (g.alpha3 * sig(s, ph) + g.alpha4 * sig(s, e2) + g.alpha5 * s)


def u_v(s, q, dq, h, g, uv="linear"):
    """Adaptive term (23); K = h1_hat + h2_hat G with G = ||q|| + ||dq||^2."""
    K = h[0] + h[1] * (np.linalg.norm(q) + dq @ dq)
    Gam = g.Gamma
    out = np.empty_like(s)
    for i, x in enumerate(s):
        if uv == "corless":
            out[i] = np.sign(x) * K if K * abs(x) >= Gam else x * K * K / Gam
        elif abs(x) >= Gam:
            out[i] = np.sign(x) * K
        elif uv == "linear":
            out[i] = x * K / Gam
        else:  # printed
            out[i] = x / Gam**2 * K * K
    return out


def adaptation(s, q, dq, h, g):
    """(24): h1_dot = ell1 (||s|| - d1 h1), h2_dot = ell2 (||s|| G - d2 h2)."""
    ns = np.linalg.norm(s)
    G = np.linalg.norm(q) + dq @ dq
    return np.array([g.ell1 * (ns - g.d1 * h[0]), g.ell2 * (ns * G - g.d2 * h[1])])
