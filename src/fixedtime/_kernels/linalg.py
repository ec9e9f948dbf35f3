"""Small dense linear algebra for the inner loop, without ``np.linalg``.

``M(q)`` of a robot is symmetric positive definite and small (n <= ~10), so a
hand-written Cholesky factorisation and two triangular solves are cheaper than a
LAPACK call per RK stage and allocate nothing.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, forceinline=True, _nrt=False)
def spd_solve(A, b, out, work):
    """Solve ``A x = b`` for symmetric positive definite ``A`` (n x n).

    ``work`` is an n x n scratch array that receives the Cholesky factor;
    ``out`` (length n) receives x. Returns False when ``A`` is not positive
    definite (or not finite), leaving ``out`` undefined.
    """
    n = A.shape[0]
    if n == 2:
        # Closed form for the common two-joint case.
        a = A[0, 0]
        c = A[1, 1]
        off = 0.5 * (A[0, 1] + A[1, 0])
        det = a * c - off * off
        if not (a > 0.0 and det > 0.0):
            return False
        out[0] = (c * b[0] - off * b[1]) / det
        out[1] = (a * b[1] - off * b[0]) / det
        return True
    L = work
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    # forward: L y = b
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    # backward: L^T x = y
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return True
