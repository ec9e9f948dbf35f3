"""Compiled plant models, dispatched on an integer plant code.

A compiled plant is ``(code, params)``: an integer and a float64 parameter
array (its layout is documented by the Python class that produces it). The
code picks the family, and with it the compiled closed loop specialised to that
family (:mod:`fixedtime._kernels.families`); one loop serves every parameter
value of its family.

Codes:
    0  two-link planar arm (:class:`~fixedtime.plants.TwoLinkArm`)
    1  n-link planar arm with point masses (:class:`~fixedtime.plants.NLinkPlanarArm`)
    2  fixed-base kinematic tree of revolute/prismatic joints
       (:class:`~fixedtime.plants.pinocchio.PinocchioRobot`; layout in
       :mod:`fixedtime._kernels.tree`), which yields M and the bias C dq + G
       directly instead of the C matrix
    3  the tree of code 2 run against a controller model that is the same tree
       with every inertial parameter scaled by one factor k, its parameters the
       plant's followed by k: the plant takes M and C dq + G from the model's
       evaluation at the same state (M0 / k, b0 / k) instead of evaluating the
       tree a second time. No plant reports this code: ``simulate`` and
       ``simulate_batch`` choose it
       (:func:`fixedtime._kernels.families.share_tree_model`), and the model
       keeps code 2's parameters.
"""

from __future__ import annotations

import math

from numba import njit

PLANT_TWOLINK = 0
PLANT_NLINK = 1
PLANT_TREE = 2
PLANT_TREE_SHARED = 3


@njit(cache=True, inline="always")
def twolink_mcg(p, q, dq, M, C, G):
    """Paper eq. (25) with the Christoffel Coriolis matrix (docs/paper-notes.md).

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


@njit(cache=True, forceinline=True, _nrt=False)
def nlink_mcg(p, q, dq, M, C, G):
    """n-link planar arm, point mass m_k at the end of link k, rotor inertia J_k
    on the diagonal; p = [n, g, m_1..m_n, l_1..l_n, J_1..J_n].

    Mass k sits at p_k = sum_{j<=k} l_j (cos th_j, sin th_j), th_j = q_1+..+q_j.
    With mu_j = sum_{k>=j} m_k (the mass carried beyond link j) and
    w_ji = l_j l_i mu_max(i,j):

        M_ab = sum_{j>=a} sum_{i>=b} w_ji cos(th_j - th_i)            (+ J_a on the diagonal)
        C_ab = sum_{j>=a} sum_{i>=b} w_ji om_i sin(th_j - th_i),   om_i = dq_1 + .. + dq_i
        G_a  = g sum_{j>=a} l_j mu_j cos th_j

    C is sum_k m_k J_k^T dJ_k/dt, which for point masses *is* the Christoffel
    matrix: Gamma_abc = sum_k m_k J_ka . d^2 p_k / dq_b dq_c, symmetric in b, c.
    Each sum over j >= a, i >= b is a 2-D suffix sum of an n x n table built in
    place in M and C: n^2 sines and cosines per call, no allocation (G holds the
    absolute angles until the gravity pass).
    """
    n = int(p[0])
    g = p[1]
    th = G
    s = 0.0
    for j in range(n):
        s += q[j]
        th[j] = s
    om = 0.0
    for i in range(n):
        om += dq[i]
        li = p[2 + n + i]
        for j in range(n):
            k = i if i > j else j
            mu = 0.0
            for kk in range(k, n):
                mu += p[2 + kk]
            w = p[2 + n + j] * li * mu
            d = th[j] - th[i]
            M[j, i] = w * math.cos(d)
            C[j, i] = w * om * math.sin(d)
    # 2-D suffix sums, in place
    for j in range(n - 2, -1, -1):
        for i in range(n):
            M[j, i] += M[j + 1, i]
            C[j, i] += C[j + 1, i]
    for i in range(n - 2, -1, -1):
        for j in range(n):
            M[j, i] += M[j, i + 1]
            C[j, i] += C[j, i + 1]
    for a in range(n):
        M[a, a] += p[2 + 2 * n + a]
        for b in range(a + 1, n):
            # the two suffix-sum orders round differently: make M exactly symmetric
            m = 0.5 * (M[a, b] + M[b, a])
            M[a, b] = m
            M[b, a] = m
    # gravity: per-link terms in place of the angles, then a suffix sum
    mu = 0.0
    for j in range(n - 1, -1, -1):
        mu += p[2 + j]
        G[j] = g * p[2 + n + j] * mu * math.cos(G[j])
    for j in range(n - 2, -1, -1):
        G[j] += G[j + 1]
