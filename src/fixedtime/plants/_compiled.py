"""Compiled plant models, dispatched on an integer plant code.

A compiled plant is ``(code, params)``: an integer and a float64 parameter
array (its layout is documented by the Python class that produces it). One
compiled closed loop serves every plant family and every parameter value.

Codes:
    0  two-link planar arm (:class:`~fixedtime.plants.TwoLinkArm`)
    1  n-link planar arm with point masses (:class:`~fixedtime.plants.NLinkPlanarArm`)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PLANT_TWOLINK = 0
PLANT_NLINK = 1


@njit(cache=True, inline="always")
def twolink_mcg(p, q, dq, M, C, G):
    """Paper eq. (25) with the Christoffel Coriolis matrix (NOTES.md).

    p = [m1, m2, l1, l2, J1, J2, g]; angles from the horizontal.
    """
    m1 = p[0]
    m2 = p[1]
    l1 = p[2]
    l2 = p[3]
    J1 = p[4]
    J2 = p[5]
    g = p[6]
    c2 = math.cos(q[1])
    s2 = math.sin(q[1])
    a = m2 * l1 * l2
    M[0, 0] = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * a * c2 + J1
    M[0, 1] = m2 * l2 * l2 + a * c2
    M[1, 0] = M[0, 1]
    M[1, 1] = m2 * l2 * l2 + J2
    h = -a * s2
    C[0, 0] = h * dq[1]
    C[0, 1] = h * (dq[0] + dq[1])
    C[1, 0] = -h * dq[0]
    C[1, 1] = 0.0
    c1 = math.cos(q[0])
    c12 = math.cos(q[0] + q[1])
    G[0] = (m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12
    G[1] = m2 * g * l2 * c12


@njit(cache=True, inline="always")
def nlink_mcg(p, q, dq, M, C, G):
    """n-link planar arm, point mass m_k at the end of link k, rotor inertia J_k
    on the diagonal; p = [n, g, m_1..m_n, l_1..l_n, J_1..J_n].

    Mass k sits at p_k = sum_{j<=k} l_j (cos th_j, sin th_j), th_j = q_1+..+q_j,
    so M_ab = sum_k m_k sum_{a<=j<=k} sum_{b<=i<=k} l_j l_i cos(th_j - th_i)
    and C is built from the Christoffel symbols of the analytic dM/dq.
    """
    n = int(p[0])
    g = p[1]
    theta = G  # G as scratch: G[a] is written only after its last read of theta[a] (no allocation)
    s = 0.0
    for j in range(n):
        s += q[j]
        theta[j] = s
    for a in range(n):
        for b in range(a, n):
            acc = 0.0
            for k in range(max(a, b), n):
                mk = p[2 + k]
                for j in range(a, k + 1):
                    for i in range(b, k + 1):
                        acc += mk * p[2 + n + j] * p[2 + n + i] * math.cos(theta[j] - theta[i])
            M[a, b] = acc
            M[b, a] = acc
    for a in range(n):
        M[a, a] += p[2 + 2 * n + a]
    # Christoffel: C_ab = sum_c 0.5 (dM_ab/dq_c + dM_ac/dq_b - dM_bc/dq_a) dq_c
    for a in range(n):
        for b in range(n):
            acc = 0.0
            for c in range(n):
                acc += 0.5 * (_nlink_dM(p, n, theta, a, b, c) + _nlink_dM(p, n, theta, a, c, b)
                              - _nlink_dM(p, n, theta, b, c, a)) * dq[c]
            C[a, b] = acc
    # gravity: potential g sum_k m_k y_k with y_k = sum_{j<=k} l_j sin th_j
    for a in range(n):
        acc = 0.0
        for k in range(a, n):
            mk = p[2 + k]
            for j in range(a, k + 1):
                acc += mk * p[2 + n + j] * math.cos(theta[j])
        G[a] = g * acc


@njit(cache=True, inline="always")
def _nlink_dM(p, n, theta, a, b, c):
    """d M_ab / d q_c for the n-link point-mass arm (J terms are constant)."""
    acc = 0.0
    for k in range(max(a, b), n):
        mk = p[2 + k]
        for j in range(a, k + 1):
            for i in range(b, k + 1):
                # d(theta_j - theta_i)/dq_c = [c <= j] - [c <= i]
                dj = 1.0 if c <= j else 0.0
                di = 1.0 if c <= i else 0.0
                d = dj - di
                if d != 0.0:
                    acc -= mk * p[2 + n + j] * p[2 + n + i] * math.sin(theta[j] - theta[i]) * d
    return acc


@njit(cache=True, inline="always")
def plant_mcg(code, p, q, dq, M, C, G):
    """Fill M(q), C(q, dq) (Christoffel) and G(q) for plant ``code``."""
    if code == PLANT_TWOLINK:
        twolink_mcg(p, q, dq, M, C, G)
    else:
        nlink_mcg(p, q, dq, M, C, G)
