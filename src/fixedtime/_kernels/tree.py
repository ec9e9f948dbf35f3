"""Rigid-body dynamics of a fixed-base kinematic tree, compiled.

Covers any tree of revolute and prismatic joints (one coordinate each), as
Pinocchio describes it after joint locking: joint i hangs from joint
``parent[i]`` (-1 for the fixed base, always ``parent[i] < i``), its frame is
``placement[i] * X_J(q_i)`` in its parent's frame, and the body it carries has
a mass, a centre of mass and a rotational inertia (fixed child links merged
in). Everything is in joint-local frames, spatial vectors linear part first.

* the mass matrix by the composite-rigid-body algorithm (CRBA), armature on
  the diagonal;
* the bias ``C(q, dq) dq + G(q)`` by recursive Newton-Euler (RNEA) at zero
  acceleration, gravity as a base acceleration;
* the forward dynamics by a Cholesky solve of ``M ddq = tau - bias``.

Parameters are one float64 array (plant code ``PLANT_TREE`` of
:mod:`fixedtime.plants._compiled`)::

    [n, gx, gy, gz,  then per joint (TREE_STRIDE = 28 values):
     parent, type (0 revolute, 1 prismatic), R (3x3 placement rotation, row-major),
     t (placement translation, 3), axis (unit, joint frame, 3), mass,
     h = mass * centre of mass (joint frame, 3),
     I_o = rotational inertia about the joint-frame origin (xx, xy, xz, yy, yz, zz),
     armature]

Scratch lives in a caller-provided float64 array of at least
``tree_work_size(n)`` values; nothing here allocates. Its tail is the memo of
the last model evaluation (:func:`tree_memo_store`): a loop whose controller
model is the plant with every inertial parameter scaled by one factor k (the
usual nominal model, ``PinocchioRobot.nominal``) evaluates the tree once per
state instead of twice, the plant taking M = M0 / k and b = b0 / k from the
model's evaluation at the same state (see :func:`scaled_copy_factor`).
"""

from __future__ import annotations

import math

from numba import njit

from .linalg import spd_solve

TREE_HEADER = 4
TREE_STRIDE = 28
# per-joint scratch: R (9), t (3), v (6), a (6), f (6), composite inertia (m, h (3), I (9))
_WS = 43
_W_R, _W_T, _W_V, _W_A, _W_F, _W_I = 0, 9, 12, 18, 24, 30


def tree_param_size(n):
    return TREE_HEADER + TREE_STRIDE * n


@njit(cache=True, inline="always")
def tree_work_size(n):
    """Scratch of the kernels (43 per joint), then the memo (flag, q, dq, M0, b0)."""
    return _WS * n + 1 + 3 * n + n * n


#: per joint, the inertial parameters (mass, h, I_o, armature) in a joint's 28 values
TREE_INERTIAL = (17, 28)


def scaled_copy_factor(pp, mp, rtol=1e-13):
    """k > 0 when the tree ``mp`` is the tree ``pp`` with every inertial parameter
    (mass, first moment, inertia, armature) multiplied by one k, to ``rtol`` of each
    joint's largest inertial parameter, and all else (structure, placements, axes,
    gravity) equal; None otherwise. Plain Python: called once per simulation."""
    import numpy as np

    pp = np.asarray(pp, dtype=np.float64)
    mp = np.asarray(mp, dtype=np.float64)
    if pp.ndim != 1 or pp.shape != mp.shape or pp.size < TREE_HEADER or pp[0] < 1:
        return None
    n = int(pp[0])
    if pp.size != tree_param_size(n):
        return None
    joints_p = pp[TREE_HEADER:].reshape(n, TREE_STRIDE)
    joints_m = mp[TREE_HEADER:].reshape(n, TREE_STRIDE)
    a, b = TREE_INERTIAL
    if not (np.array_equal(pp[:TREE_HEADER], mp[:TREE_HEADER])
            and np.array_equal(joints_p[:, :a], joints_m[:, :a])):
        return None
    ip, im = joints_p[:, a:b], joints_m[:, a:b]
    mass_p = ip[:, 0].sum()
    if not (mass_p > 0.0 and np.isfinite(ip).all() and np.isfinite(im).all()):
        return None
    k = float(im[:, 0].sum() / mass_p)
    if not (k > 0.0 and np.isfinite(k)):
        return None
    scale = np.abs(ip).max(axis=1, keepdims=True)
    if not (np.abs(im - k * ip) <= rtol * scale).all():
        return None
    return k


@njit(cache=True, inline="always")
def tree_memo_store(n, q, dq, M0, b0, w):
    """Keep (q, dq, M0, b0) of a model evaluation in the memo of the scratch ``w``."""
    o = _WS * n
    w[o] = 1.0
    for i in range(n):
        w[o + 1 + i] = q[i]
        w[o + 1 + n + i] = dq[i]
        w[o + 1 + 2 * n + n * n + i] = b0[i]
        for j in range(n):
            w[o + 1 + 2 * n + n * i + j] = M0[i, j]


@njit(cache=True, inline="always")
def tree_memo_take(n, q, dq, k, M, b, w):
    """When the memo holds an evaluation at exactly (q, dq): M = M0 / k and
    b = b0 / k from it, and True; else False (and M, b untouched)."""
    o = _WS * n
    if w[o] != 1.0:
        return False
    for i in range(n):
        if w[o + 1 + i] != q[i] or w[o + 1 + n + i] != dq[i]:
            return False
    for i in range(n):
        b[i] = w[o + 1 + 2 * n + n * n + i] / k
        for j in range(n):
            M[i, j] = w[o + 1 + 2 * n + n * i + j] / k
    return True


@njit(cache=True, inline="always")
def axis_rotation(angle, ax, ay, az):
    """Rotation by ``angle`` about the unit axis (ax, ay, az), row by row (Rodrigues:
    cos I + sin [a]x + (1 - cos) a a^T); the one definition both tree kernels use."""
    c = math.cos(angle)
    s = math.sin(angle)
    u = 1.0 - c
    return (c + u * ax * ax, u * ax * ay - s * az, u * ax * az + s * ay,
            u * ay * ax + s * az, c + u * ay * ay, u * ay * az - s * ax,
            u * az * ax - s * ay, u * az * ay + s * ax, c + u * az * az)


@njit(cache=True, inline="always")
def _kinematics(p, q, n, w):
    """Joint frames in their parents' frames at q: R_i, t_i into the scratch."""
    for i in range(n):
        b = TREE_HEADER + TREE_STRIDE * i
        o = _WS * i
        ax = p[b + 14]
        ay = p[b + 15]
        az = p[b + 16]
        qi = q[i]
        if p[b + 1] == 0.0:
            # revolute: R = R0 Rj
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = axis_rotation(qi, ax, ay, az)
            for r in range(3):
                r0 = p[b + 2 + 3 * r]
                r1 = p[b + 3 + 3 * r]
                r2 = p[b + 4 + 3 * r]
                w[o + 3 * r] = r0 * j00 + r1 * j10 + r2 * j20
                w[o + 3 * r + 1] = r0 * j01 + r1 * j11 + r2 * j21
                w[o + 3 * r + 2] = r0 * j02 + r1 * j12 + r2 * j22
                w[o + _W_T + r] = p[b + 11 + r]
        else:
            # prismatic: R = R0, t = t0 + R0 a q
            for r in range(3):
                r0 = p[b + 2 + 3 * r]
                r1 = p[b + 3 + 3 * r]
                r2 = p[b + 4 + 3 * r]
                w[o + 3 * r] = r0
                w[o + 3 * r + 1] = r1
                w[o + 3 * r + 2] = r2
                w[o + _W_T + r] = p[b + 11 + r] + (r0 * ax + r1 * ay + r2 * az) * qi


@njit(cache=True, inline="always")
def _bias(p, q, dq, n, w, b_out):
    """RNEA at zero acceleration: b_out = C(q, dq) dq + G(q) (after _kinematics)."""
    g0 = -p[1]
    g1 = -p[2]
    g2 = -p[3]
    # ---- forward pass: velocities, accelerations, body forces ---------------------
    for i in range(n):
        b = TREE_HEADER + TREE_STRIDE * i
        o = _WS * i
        par = int(p[b])
        # parent's velocity and acceleration, in the parent's frame
        if par < 0:
            pvl0 = 0.0
            pvl1 = 0.0
            pvl2 = 0.0
            pvw0 = 0.0
            pvw1 = 0.0
            pvw2 = 0.0
            pal0 = g0
            pal1 = g1
            pal2 = g2
            paw0 = 0.0
            paw1 = 0.0
            paw2 = 0.0
        else:
            op = _WS * par
            pvl0 = w[op + _W_V]
            pvl1 = w[op + _W_V + 1]
            pvl2 = w[op + _W_V + 2]
            pvw0 = w[op + _W_V + 3]
            pvw1 = w[op + _W_V + 4]
            pvw2 = w[op + _W_V + 5]
            pal0 = w[op + _W_A]
            pal1 = w[op + _W_A + 1]
            pal2 = w[op + _W_A + 2]
            paw0 = w[op + _W_A + 3]
            paw1 = w[op + _W_A + 4]
            paw2 = w[op + _W_A + 5]
        t0 = w[o + _W_T]
        t1 = w[o + _W_T + 1]
        t2 = w[o + _W_T + 2]
        # X v: w_c = R^T w_p, v_c = R^T (v_p + w_p x t)
        ul0 = pvl0 + pvw1 * t2 - pvw2 * t1
        ul1 = pvl1 + pvw2 * t0 - pvw0 * t2
        ul2 = pvl2 + pvw0 * t1 - pvw1 * t0
        ua0 = pal0 + paw1 * t2 - paw2 * t1
        ua1 = pal1 + paw2 * t0 - paw0 * t2
        ua2 = pal2 + paw0 * t1 - paw1 * t0
        vl0 = w[o] * ul0 + w[o + 3] * ul1 + w[o + 6] * ul2
        vl1 = w[o + 1] * ul0 + w[o + 4] * ul1 + w[o + 7] * ul2
        vl2 = w[o + 2] * ul0 + w[o + 5] * ul1 + w[o + 8] * ul2
        vw0 = w[o] * pvw0 + w[o + 3] * pvw1 + w[o + 6] * pvw2
        vw1 = w[o + 1] * pvw0 + w[o + 4] * pvw1 + w[o + 7] * pvw2
        vw2 = w[o + 2] * pvw0 + w[o + 5] * pvw1 + w[o + 8] * pvw2
        al0 = w[o] * ua0 + w[o + 3] * ua1 + w[o + 6] * ua2
        al1 = w[o + 1] * ua0 + w[o + 4] * ua1 + w[o + 7] * ua2
        al2 = w[o + 2] * ua0 + w[o + 5] * ua1 + w[o + 8] * ua2
        aw0 = w[o] * paw0 + w[o + 3] * paw1 + w[o + 6] * paw2
        aw1 = w[o + 1] * paw0 + w[o + 4] * paw1 + w[o + 7] * paw2
        aw2 = w[o + 2] * paw0 + w[o + 5] * paw1 + w[o + 8] * paw2
        # joint velocity S dq_i, then a += v x (S dq_i)
        ax = p[b + 14] * dq[i]
        ay = p[b + 15] * dq[i]
        az = p[b + 16] * dq[i]
        if p[b + 1] == 0.0:
            # S dq = (0, a dq): v x m = (v_l x m_w, v_w x m_w)
            vw0 += ax
            vw1 += ay
            vw2 += az
            al0 += vl1 * az - vl2 * ay
            al1 += vl2 * ax - vl0 * az
            al2 += vl0 * ay - vl1 * ax
            aw0 += vw1 * az - vw2 * ay
            aw1 += vw2 * ax - vw0 * az
            aw2 += vw0 * ay - vw1 * ax
        else:
            # S dq = (a dq, 0): v x m = (v_w x m_l, 0)
            vl0 += ax
            vl1 += ay
            vl2 += az
            al0 += vw1 * az - vw2 * ay
            al1 += vw2 * ax - vw0 * az
            al2 += vw0 * ay - vw1 * ax
        w[o + _W_V] = vl0
        w[o + _W_V + 1] = vl1
        w[o + _W_V + 2] = vl2
        w[o + _W_V + 3] = vw0
        w[o + _W_V + 4] = vw1
        w[o + _W_V + 5] = vw2
        w[o + _W_A] = al0
        w[o + _W_A + 1] = al1
        w[o + _W_A + 2] = al2
        w[o + _W_A + 3] = aw0
        w[o + _W_A + 4] = aw1
        w[o + _W_A + 5] = aw2
        # body inertia (m, h, I_o): I x = (m x_l - h x x_w, I_o x_w + h x x_l)
        m = p[b + 17]
        h0 = p[b + 18]
        h1 = p[b + 19]
        h2 = p[b + 20]
        ixx = p[b + 21]
        ixy = p[b + 22]
        ixz = p[b + 23]
        iyy = p[b + 24]
        iyz = p[b + 25]
        izz = p[b + 26]
        # I a
        fl0 = m * al0 - (h1 * aw2 - h2 * aw1)
        fl1 = m * al1 - (h2 * aw0 - h0 * aw2)
        fl2 = m * al2 - (h0 * aw1 - h1 * aw0)
        fa0 = ixx * aw0 + ixy * aw1 + ixz * aw2 + (h1 * al2 - h2 * al1)
        fa1 = ixy * aw0 + iyy * aw1 + iyz * aw2 + (h2 * al0 - h0 * al2)
        fa2 = ixz * aw0 + iyz * aw1 + izz * aw2 + (h0 * al1 - h1 * al0)
        # I v
        gl0 = m * vl0 - (h1 * vw2 - h2 * vw1)
        gl1 = m * vl1 - (h2 * vw0 - h0 * vw2)
        gl2 = m * vl2 - (h0 * vw1 - h1 * vw0)
        ga0 = ixx * vw0 + ixy * vw1 + ixz * vw2 + (h1 * vl2 - h2 * vl1)
        ga1 = ixy * vw0 + iyy * vw1 + iyz * vw2 + (h2 * vl0 - h0 * vl2)
        ga2 = ixz * vw0 + iyz * vw1 + izz * vw2 + (h0 * vl1 - h1 * vl0)
        # f = I a + v x* (I v),  v x* g = (v_w x g_l, v_w x g_a + v_l x g_l)
        w[o + _W_F] = fl0 + vw1 * gl2 - vw2 * gl1
        w[o + _W_F + 1] = fl1 + vw2 * gl0 - vw0 * gl2
        w[o + _W_F + 2] = fl2 + vw0 * gl1 - vw1 * gl0
        w[o + _W_F + 3] = fa0 + vw1 * ga2 - vw2 * ga1 + vl1 * gl2 - vl2 * gl1
        w[o + _W_F + 4] = fa1 + vw2 * ga0 - vw0 * ga2 + vl2 * gl0 - vl0 * gl2
        w[o + _W_F + 5] = fa2 + vw0 * ga1 - vw1 * ga0 + vl0 * gl1 - vl1 * gl0
    # ---- backward pass: joint forces, each body's force handed to its parent -----
    for i in range(n - 1, -1, -1):
        b = TREE_HEADER + TREE_STRIDE * i
        o = _WS * i
        fl0 = w[o + _W_F]
        fl1 = w[o + _W_F + 1]
        fl2 = w[o + _W_F + 2]
        fa0 = w[o + _W_F + 3]
        fa1 = w[o + _W_F + 4]
        fa2 = w[o + _W_F + 5]
        if p[b + 1] == 0.0:
            b_out[i] = p[b + 14] * fa0 + p[b + 15] * fa1 + p[b + 16] * fa2
        else:
            b_out[i] = p[b + 14] * fl0 + p[b + 15] * fl1 + p[b + 16] * fl2
        par = int(p[b])
        if par >= 0:
            _force_to_parent(w, o, _WS * par + _W_F, fl0, fl1, fl2, fa0, fa1, fa2)


@njit(cache=True, inline="always")
def _force_to_parent(w, o, dst, fl0, fl1, fl2, fa0, fa1, fa2):
    """w[dst:dst+6] += X_i^T f: (R f_l, R f_a + t x R f_l), X_i in scratch at o."""
    rl0 = w[o] * fl0 + w[o + 1] * fl1 + w[o + 2] * fl2
    rl1 = w[o + 3] * fl0 + w[o + 4] * fl1 + w[o + 5] * fl2
    rl2 = w[o + 6] * fl0 + w[o + 7] * fl1 + w[o + 8] * fl2
    ra0 = w[o] * fa0 + w[o + 1] * fa1 + w[o + 2] * fa2
    ra1 = w[o + 3] * fa0 + w[o + 4] * fa1 + w[o + 5] * fa2
    ra2 = w[o + 6] * fa0 + w[o + 7] * fa1 + w[o + 8] * fa2
    t0 = w[o + _W_T]
    t1 = w[o + _W_T + 1]
    t2 = w[o + _W_T + 2]
    w[dst] += rl0
    w[dst + 1] += rl1
    w[dst + 2] += rl2
    w[dst + 3] += ra0 + t1 * rl2 - t2 * rl1
    w[dst + 4] += ra1 + t2 * rl0 - t0 * rl2
    w[dst + 5] += ra2 + t0 * rl1 - t1 * rl0


@njit(cache=True, inline="always")
def _mass(p, n, w, M):
    """CRBA: M(q) (after _kinematics), armature on the diagonal."""
    # joints on different branches do not couple: those entries stay zero
    for i in range(n):
        for j in range(n):
            M[i, j] = 0.0
    # composite inertias start as the bodies' own (m, h, I_o as a full 3x3)
    for i in range(n):
        b = TREE_HEADER + TREE_STRIDE * i
        c = _WS * i + _W_I
        w[c] = p[b + 17]
        w[c + 1] = p[b + 18]
        w[c + 2] = p[b + 19]
        w[c + 3] = p[b + 20]
        w[c + 4] = p[b + 21]
        w[c + 5] = p[b + 22]
        w[c + 6] = p[b + 23]
        w[c + 7] = p[b + 22]
        w[c + 8] = p[b + 24]
        w[c + 9] = p[b + 25]
        w[c + 10] = p[b + 23]
        w[c + 11] = p[b + 25]
        w[c + 12] = p[b + 26]
    for i in range(n - 1, -1, -1):
        b = TREE_HEADER + TREE_STRIDE * i
        o = _WS * i
        c = o + _W_I
        # ---- column i: F = I_c S_i, then up the chain of ancestors -------------
        ax = p[b + 14]
        ay = p[b + 15]
        az = p[b + 16]
        m = w[c]
        h0 = w[c + 1]
        h1 = w[c + 2]
        h2 = w[c + 3]
        if p[b + 1] == 0.0:
            # S = (0, a): F = (-h x a, I a)
            fl0 = -(h1 * az - h2 * ay)
            fl1 = -(h2 * ax - h0 * az)
            fl2 = -(h0 * ay - h1 * ax)
            fa0 = w[c + 4] * ax + w[c + 5] * ay + w[c + 6] * az
            fa1 = w[c + 7] * ax + w[c + 8] * ay + w[c + 9] * az
            fa2 = w[c + 10] * ax + w[c + 11] * ay + w[c + 12] * az
            M[i, i] = fa0 * ax + fa1 * ay + fa2 * az + p[b + 27]
        else:
            # S = (a, 0): F = (m a, h x a)
            fl0 = m * ax
            fl1 = m * ay
            fl2 = m * az
            fa0 = h1 * az - h2 * ay
            fa1 = h2 * ax - h0 * az
            fa2 = h0 * ay - h1 * ax
            M[i, i] = fl0 * ax + fl1 * ay + fl2 * az + p[b + 27]
        j = i
        while int(p[TREE_HEADER + TREE_STRIDE * j]) >= 0:
            oj = _WS * j
            # F <- X_j^T F
            rl0 = w[oj] * fl0 + w[oj + 1] * fl1 + w[oj + 2] * fl2
            rl1 = w[oj + 3] * fl0 + w[oj + 4] * fl1 + w[oj + 5] * fl2
            rl2 = w[oj + 6] * fl0 + w[oj + 7] * fl1 + w[oj + 8] * fl2
            ra0 = w[oj] * fa0 + w[oj + 1] * fa1 + w[oj + 2] * fa2
            ra1 = w[oj + 3] * fa0 + w[oj + 4] * fa1 + w[oj + 5] * fa2
            ra2 = w[oj + 6] * fa0 + w[oj + 7] * fa1 + w[oj + 8] * fa2
            t0 = w[oj + _W_T]
            t1 = w[oj + _W_T + 1]
            t2 = w[oj + _W_T + 2]
            fl0 = rl0
            fl1 = rl1
            fl2 = rl2
            fa0 = ra0 + t1 * rl2 - t2 * rl1
            fa1 = ra1 + t2 * rl0 - t0 * rl2
            fa2 = ra2 + t0 * rl1 - t1 * rl0
            j = int(p[TREE_HEADER + TREE_STRIDE * j])
            bj = TREE_HEADER + TREE_STRIDE * j
            if p[bj + 1] == 0.0:
                mij = p[bj + 14] * fa0 + p[bj + 15] * fa1 + p[bj + 16] * fa2
            else:
                mij = p[bj + 14] * fl0 + p[bj + 15] * fl1 + p[bj + 16] * fl2
            M[i, j] = mij
            M[j, i] = mij
        # ---- hand the composite inertia of i to its parent ---------------------
        par = int(p[b])
        if par >= 0:
            _inertia_to_parent(w, o, _WS * par + _W_I)


@njit(cache=True, inline="always")
def _inertia_to_parent(w, o, dst):
    """Add the composite inertia at w[o + _W_I] (frame i) to w[dst] (parent frame).

    With hr = R h and Ir = R I R^T: m' = m, h' = hr + m t,
    I' = Ir + m ((t.t) 1 - t t^T) - (hr t^T + t hr^T) + 2 (t.hr) 1.
    """
    c = o + _W_I
    m = w[c]
    h0 = w[c + 1]
    h1 = w[c + 2]
    h2 = w[c + 3]
    t0 = w[o + _W_T]
    t1 = w[o + _W_T + 1]
    t2 = w[o + _W_T + 2]
    hr0 = w[o] * h0 + w[o + 1] * h1 + w[o + 2] * h2
    hr1 = w[o + 3] * h0 + w[o + 4] * h1 + w[o + 5] * h2
    hr2 = w[o + 6] * h0 + w[o + 7] * h1 + w[o + 8] * h2
    w[dst] += m
    w[dst + 1] += hr0 + m * t0
    w[dst + 2] += hr1 + m * t1
    w[dst + 3] += hr2 + m * t2
    tt = t0 * t0 + t1 * t1 + t2 * t2
    th = t0 * hr0 + t1 * hr1 + t2 * hr2
    diag = m * tt + 2.0 * th
    for r in range(3):
        tr = w[o + _W_T + r]
        hrr = hr0 if r == 0 else (hr1 if r == 1 else hr2)
        # row r of R I: (R I)_rk = sum_l R_rl I_lk
        ri0 = w[o + 3 * r] * w[c + 4] + w[o + 3 * r + 1] * w[c + 7] + w[o + 3 * r + 2] * w[c + 10]
        ri1 = w[o + 3 * r] * w[c + 5] + w[o + 3 * r + 1] * w[c + 8] + w[o + 3 * r + 2] * w[c + 11]
        ri2 = w[o + 3 * r] * w[c + 6] + w[o + 3 * r + 1] * w[c + 9] + w[o + 3 * r + 2] * w[c + 12]
        for s in range(3):
            ts = w[o + _W_T + s]
            hrs = hr0 if s == 0 else (hr1 if s == 1 else hr2)
            v = ri0 * w[o + 3 * s] + ri1 * w[o + 3 * s + 1] + ri2 * w[o + 3 * s + 2]
            v -= m * tr * ts + hrr * ts + tr * hrs
            if r == s:
                v += diag
            w[dst + 4 + 3 * r + s] += v


@njit(cache=True)
def tree_mb(p, q, dq, M, b, w):
    """M(q) and b = C(q, dq) dq + G(q) of the tree ``p``, scratch ``w``.

    Not inlined into the loop: one call per evaluation costs nothing beside the
    tree's work, and keeps the loop's compile time for the other plants."""
    n = int(p[0])
    _kinematics(p, q, n, w)
    _bias(p, q, dq, n, w, b)
    _mass(p, n, w, M)


@njit(cache=True)
def tree_mass(p, q, M, w):
    """M(q) alone (for tests and Python callers)."""
    n = int(p[0])
    _kinematics(p, q, n, w)
    _mass(p, n, w, M)


@njit(cache=True)
def tree_bias(p, q, dq, b, w):
    """C(q, dq) dq + G(q) alone (G with dq = 0)."""
    n = int(p[0])
    _kinematics(p, q, n, w)
    _bias(p, q, dq, n, w, b)


@njit(cache=True)
def tree_forward(p, q, dq, tau, out, M, b, L, w):
    """ddq = M^-1 (tau - C dq - G) into ``out``; False when M is not positive
    definite. M (n x n), b (n), L (n x n) and w are scratch."""
    n = int(p[0])
    tree_mb(p, q, dq, M, b, w)
    for i in range(n):
        b[i] = tau[i] - b[i]
    return spd_solve(M, b, out, L)


@njit(cache=True)
def tree_forward_many(p, Q, DQ, TAU, out, M, b, L, w):
    """:func:`tree_forward` at every row of (Q, DQ, TAU), the last result left in
    ``out``; returns the sum of the first joint's accelerations (so that nothing
    is optimised away). The benchmark times the forward dynamics with it, free of
    Python call overhead."""
    s = 0.0
    for k in range(Q.shape[0]):
        tree_forward(p, Q[k], DQ[k], TAU[k], out, M, b, L, w)
        s += out[0]
    return s
