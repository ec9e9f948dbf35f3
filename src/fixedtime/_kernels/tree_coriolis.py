"""The Coriolis matrix C(q, dq) of a compiled kinematic tree (layout of
:mod:`fixedtime._kernels.tree`), for laws and analyses that need the matrix
rather than the product C dq that RNEA gives.

With every body l in the world frame (spatial vectors linear part first, about
the world origin), its joint columns S_j (j on the path from the base to l),
spatial velocity v_l and spatial inertia I_l, the mass matrix is
``M = sum_l J_l^T I_l J_l`` and

    C = sum_l J_l^T (I_l dJ_l/dt + B(I_l, v_l) J_l),
    B(I, v) = 1/2 ((v x*) I - I (v x) + (I v) xbar*),    dS_j/dt = v_j x S_j,

where ``(f xbar*) v = v x* f``. This C satisfies C dq = the Coriolis and
centrifugal torques, and dM/dt - 2 C is skew-symmetric (dM/dt = C + C^T): it is
the matrix of the Christoffel symbols of M. The scratch is the caller's.
"""

from __future__ import annotations


from numba import njit

from .tree import TREE_HEADER, TREE_STRIDE, axis_rotation


@njit(cache=True, inline="always")
def _mcross_apply(v, x, out):
    """out = v x x (spatial motion cross product, linear part first)."""
    vl0, vl1, vl2, w0, w1, w2 = v[0], v[1], v[2], v[3], v[4], v[5]
    xl0, xl1, xl2, xw0, xw1, xw2 = x[0], x[1], x[2], x[3], x[4], x[5]
    out[0] = w1 * xl2 - w2 * xl1 + vl1 * xw2 - vl2 * xw1
    out[1] = w2 * xl0 - w0 * xl2 + vl2 * xw0 - vl0 * xw2
    out[2] = w0 * xl1 - w1 * xl0 + vl0 * xw1 - vl1 * xw0
    out[3] = w1 * xw2 - w2 * xw1
    out[4] = w2 * xw0 - w0 * xw2
    out[5] = w0 * xw1 - w1 * xw0


@njit(cache=True, inline="always")
def _fcross_apply(v, f, out):
    """out = v x* f (spatial force cross product)."""
    vl0, vl1, vl2, w0, w1, w2 = v[0], v[1], v[2], v[3], v[4], v[5]
    fl0, fl1, fl2, fa0, fa1, fa2 = f[0], f[1], f[2], f[3], f[4], f[5]
    out[0] = w1 * fl2 - w2 * fl1
    out[1] = w2 * fl0 - w0 * fl2
    out[2] = w0 * fl1 - w1 * fl0
    out[3] = w1 * fa2 - w2 * fa1 + vl1 * fl2 - vl2 * fl1
    out[4] = w2 * fa0 - w0 * fa2 + vl2 * fl0 - vl0 * fl2
    out[5] = w0 * fa1 - w1 * fa0 + vl0 * fl1 - vl1 * fl0


@njit(cache=True, inline="always")
def _inertia_apply(I, x, out):
    for r in range(6):
        s = 0.0
        for c in range(6):
            s += I[r, c] * x[c]
        out[r] = s


@njit(cache=True)
def tree_coriolis(p, q, dq, C, Rw, tw, S, V, I, tmp):
    """Fill C (n x n) with the Coriolis matrix of the tree ``p`` at (q, dq).

    Scratch: Rw (n, 3, 3), tw (n, 3), S (n, 6), V (n, 6), I (n, 6, 6), tmp (5, 6)."""
    n = int(p[0])
    for i in range(n):
        b = TREE_HEADER + TREE_STRIDE * i
        par = int(p[b])
        ax = p[b + 14]
        ay = p[b + 15]
        az = p[b + 16]
        # joint frame in the parent's frame
        R = tmp[0:3, 0:3]
        if p[b + 1] == 0.0:
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = axis_rotation(q[i], ax, ay, az)
        else:
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        t0 = p[b + 11]
        t1 = p[b + 12]
        t2 = p[b + 13]
        if p[b + 1] != 0.0:
            t0 += (p[b + 2] * ax + p[b + 3] * ay + p[b + 4] * az) * q[i]
            t1 += (p[b + 5] * ax + p[b + 6] * ay + p[b + 7] * az) * q[i]
            t2 += (p[b + 8] * ax + p[b + 9] * ay + p[b + 10] * az) * q[i]
        for r in range(3):
            r0 = p[b + 2 + 3 * r]
            r1 = p[b + 3 + 3 * r]
            r2 = p[b + 4 + 3 * r]
            R[r, 0] = r0 * j00 + r1 * j10 + r2 * j20
            R[r, 1] = r0 * j01 + r1 * j11 + r2 * j21
            R[r, 2] = r0 * j02 + r1 * j12 + r2 * j22
        # world frame
        if par < 0:
            for r in range(3):
                tw[i, r] = (t0, t1, t2)[r]
                for k in range(3):
                    Rw[i, r, k] = R[r, k]
        else:
            for r in range(3):
                tw[i, r] = tw[par, r] + Rw[par, r, 0] * t0 + Rw[par, r, 1] * t1 + Rw[par, r, 2] * t2
                for k in range(3):
                    Rw[i, r, k] = Rw[par, r, 0] * R[0, k] + Rw[par, r, 1] * R[1, k] + Rw[par, r, 2] * R[2, k]
        awx = Rw[i, 0, 0] * ax + Rw[i, 0, 1] * ay + Rw[i, 0, 2] * az
        awy = Rw[i, 1, 0] * ax + Rw[i, 1, 1] * ay + Rw[i, 1, 2] * az
        awz = Rw[i, 2, 0] * ax + Rw[i, 2, 1] * ay + Rw[i, 2, 2] * az
        px = tw[i, 0]
        py = tw[i, 1]
        pz = tw[i, 2]
        if p[b + 1] == 0.0:
            # rotation about the axis through p: linear part p x a
            S[i, 0] = py * awz - pz * awy
            S[i, 1] = pz * awx - px * awz
            S[i, 2] = px * awy - py * awx
            S[i, 3] = awx
            S[i, 4] = awy
            S[i, 5] = awz
        else:
            S[i, 0] = awx
            S[i, 1] = awy
            S[i, 2] = awz
            S[i, 3] = 0.0
            S[i, 4] = 0.0
            S[i, 5] = 0.0
        for k in range(6):
            V[i, k] = S[i, k] * dq[i] + (V[par, k] if par >= 0 else 0.0)
        # spatial inertia about the world origin: [[m 1, -[h]x], [[h]x, I_w]]
        m = p[b + 17]
        hl0 = p[b + 18]
        hl1 = p[b + 19]
        hl2 = p[b + 20]
        hr0 = Rw[i, 0, 0] * hl0 + Rw[i, 0, 1] * hl1 + Rw[i, 0, 2] * hl2
        hr1 = Rw[i, 1, 0] * hl0 + Rw[i, 1, 1] * hl1 + Rw[i, 1, 2] * hl2
        hr2 = Rw[i, 2, 0] * hl0 + Rw[i, 2, 1] * hl1 + Rw[i, 2, 2] * hl2
        hw0 = hr0 + m * px
        hw1 = hr1 + m * py
        hw2 = hr2 + m * pz
        Il = I[i]
        for r in range(6):
            for k in range(6):
                Il[r, k] = 0.0
        Il[0, 0] = m
        Il[1, 1] = m
        Il[2, 2] = m
        Il[0, 4] = hw2
        Il[0, 5] = -hw1
        Il[1, 3] = -hw2
        Il[1, 5] = hw0
        Il[2, 3] = hw1
        Il[2, 4] = -hw0
        for r in range(3):
            for k in range(3):
                Il[3 + r, k] = -Il[r, 3 + k]
        # I_w = R I_o R^T + m ((t.t) 1 - t t^T) - (hr t^T + t hr^T) + 2 (t.hr) 1
        tt = px * px + py * py + pz * pz
        th = px * hr0 + py * hr1 + pz * hr2
        tv = (px, py, pz)
        hv = (hr0, hr1, hr2)
        io = (p[b + 21], p[b + 22], p[b + 23], p[b + 22], p[b + 24], p[b + 25], p[b + 23], p[b + 25], p[b + 26])
        for r in range(3):
            for k in range(3):
                s = 0.0
                for a in range(3):
                    for c2 in range(3):
                        s += Rw[i, r, a] * io[3 * a + c2] * Rw[i, k, c2]
                s -= m * tv[r] * tv[k] + hv[r] * tv[k] + tv[r] * hv[k]
                if r == k:
                    s += m * tt + 2.0 * th
                Il[3 + r, 3 + k] = s
    for i in range(n):
        for j in range(n):
            C[i, j] = 0.0
    Iv = tmp[0]
    x = tmp[1]
    y = tmp[2]
    z = tmp[3]
    col = tmp[4]
    for l in range(n):
        Il = I[l]
        v = V[l]
        _inertia_apply(Il, v, Iv)
        j = l
        while j >= 0:
            # col = I_l (v_j x S_j) + B(I_l, v_l) S_j
            _mcross_apply(V[j], S[j], x)
            _inertia_apply(Il, x, col)
            # 1/2 v x* (I S)
            _inertia_apply(Il, S[j], y)
            _fcross_apply(v, y, z)
            for k in range(6):
                col[k] += 0.5 * z[k]
            # - 1/2 I (v x S)
            _mcross_apply(v, S[j], x)
            _inertia_apply(Il, x, y)
            for k in range(6):
                col[k] -= 0.5 * y[k]
            # + 1/2 S x* (I v)
            _fcross_apply(S[j], Iv, z)
            for k in range(6):
                col[k] += 0.5 * z[k]
            i = l
            while i >= 0:
                s = 0.0
                for k in range(6):
                    s += S[i, k] * col[k]
                C[i, j] += s
                i = int(p[TREE_HEADER + TREE_STRIDE * i])
            j = int(p[TREE_HEADER + TREE_STRIDE * j])
