"""Scalar helpers used by the control laws: signed powers and exact
switching exponents (docs/paper-notes.md)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, forceinline=True, _nrt=False)
def sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, forceinline=True, _nrt=False)
def sigpow(x, a):
    """sig^a(x) = |x|^a sign(x); exactly x when a == 1 and 0 at x == 0."""
    if a == 1.0:
        return x
    if x == 0.0:
        return 0.0
    if x > 0.0:
        return x ** a
    return -((-x) ** a)


@njit(cache=True, forceinline=True, _nrt=False)
def abspow(x, a):
    """|x|^a, exactly 1 when a == 0 (also at x == 0); small whole exponents
    (2, 3, 4: the paper's Lambda_c and mu) by multiplication instead of pow."""
    if a == 0.0:
        return 1.0
    ax = abs(x)
    if a == 1.0:
        return ax
    if a == 2.0:
        return ax * ax
    if a == 3.0:
        return ax * ax * ax
    if a == 4.0:
        a2 = ax * ax
        return a2 * a2
    return ax ** a


@njit(cache=True, forceinline=True, _nrt=False)
def switch_exponent(arg, high):
    """The paper's switching exponent 1/2 + h/2 + (h/2 - 1/2) sign(arg - 1)
    evaluated exactly: 1 below the switch, ``high`` above, the midpoint on it.

    Evaluated literally in floating point the lower branch is 0.9999999999999999
    and |z|^(Theta - 1) is inf at z = 0 (see docs/paper-notes.md)."""
    if arg > 1.0:
        return high
    if arg < 1.0:
        return 1.0
    return 0.5 + 0.5 * high


@njit(cache=True, forceinline=True, _nrt=False)
def dsigpow(z, a, dz):
    """d/dt sig^a(z) = a |z|^(a-1) dz for a >= 1 (exact a == 1 -> dz)."""
    if a == 1.0:
        return dz
    if z == 0.0 or dz == 0.0:
        return 0.0
    return a * abs(z) ** (a - 1.0) * dz


@njit(cache=True, forceinline=True, _nrt=False)
def pow_slope(a, e):
    """(a^e, e a^(e-1)) for a > 0: the power and its derivative, exact for e == 1."""
    if e == 1.0:
        return a, 1.0
    p = a ** e
    return p, e * p / a


@njit(cache=True, forceinline=True, _nrt=False)
def norm(v):
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.sqrt(s)
