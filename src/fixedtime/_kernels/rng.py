"""A counter-based Gaussian generator for measurement noise.

noise(seed, k, j, stream) is a pure function of its integer arguments, so a
run is reproducible bit for bit, every sample of a parallel batch draws its
own stream without shared state, and the plain-Python run (NUMBA_DISABLE_JIT)
draws the same numbers as the compiled one. The hash is the 32-bit integer
finaliser of "lowbias32" style (two multiply-xorshift rounds); products stay
below 2**60, so int64 arithmetic never overflows in either mode.
"""

from __future__ import annotations

import math

from numba import njit

_M32 = 0xFFFFFFFF


@njit(cache=True, forceinline=True, _nrt=False)
def _mix32(x):
    x = x & _M32
    x = (((x >> 16) ^ x) * 0x45D9F3B) & _M32
    x = (((x >> 16) ^ x) * 0x45D9F3B) & _M32
    x = (x >> 16) ^ x
    return x


@njit(cache=True, forceinline=True, _nrt=False)
def _hash(seed, k, j, stream):
    h = _mix32(seed ^ 0x9E3779B9)
    h = _mix32(h ^ (seed >> 32))
    h = _mix32(h ^ (k & _M32))
    h = _mix32(h ^ (k >> 32))
    h = _mix32(h ^ (j * 8 + stream))
    return h


@njit(cache=True, forceinline=True, _nrt=False)
def gaussian(seed, k, j, stream):
    """Standard normal draw for (seed, sample k, joint j, stream) by Box-Muller."""
    u1 = (_hash(seed, k, j, 2 * stream) + 0.5) / 4294967296.0
    u2 = (_hash(seed, k, j, 2 * stream + 1) + 0.5) / 4294967296.0
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
