/* Small dense linear algebra of the engine: the solve of M(q) ddq = rhs.
 *
 * M(q) of a robot is symmetric positive definite and small (n <= ~10), so a
 * hand-written Cholesky factorisation and two triangular solves are cheaper
 * than a library call per integration stage, and allocate nothing. Two joints
 * are solved in closed form (Cramer's rule on the symmetric part), more by
 * M = L L^T and forward then back substitution; a matrix that is not positive
 * definite (or not finite) is refused with 0. */
#include <math.h>

#include "ft_engine.h"

int ft_spd_solve(int n, const double *A, const double *b, double *x, double *L) {
    int i, j, k;
    if (n == 2) {
        /* closed form for the common two-joint case; the symmetric part of the
         * off-diagonal, Cramer's rule */
        const double a = A[0], c = A[3];
        const double off = 0.5 * (A[1] + A[2]);
        const double det = a * c - off * off;
        if (!(a > 0.0 && det > 0.0)) return 0; /* also refuses NaN */
        x[0] = (c * b[0] - off * b[1]) / det;
        x[1] = (a * b[1] - off * b[0]) / det;
        return 1;
    }
    /* Cholesky factor A = L L^T, column by column (lower triangle of L only) */
    for (j = 0; j < n; ++j) {
        double s = A[j * n + j];
        for (k = 0; k < j; ++k) s -= L[j * n + k] * L[j * n + k];
        if (!(s > 0.0)) return 0; /* not positive definite, or not finite */
        L[j * n + j] = sqrt(s);
        for (i = j + 1; i < n; ++i) {
            s = A[i * n + j];
            for (k = 0; k < j; ++k) s -= L[i * n + k] * L[j * n + k];
            L[i * n + j] = s / L[j * n + j];
        }
    }
    /* forward substitution: L y = b (y into x) */
    for (i = 0; i < n; ++i) {
        double s = b[i];
        for (k = 0; k < i; ++k) s -= L[i * n + k] * x[k];
        x[i] = s / L[i * n + i];
    }
    /* back substitution: L^T x = y */
    for (i = n - 1; i >= 0; --i) {
        double s = x[i];
        for (k = i + 1; k < n; ++k) s -= L[k * n + i] * x[k];
        x[i] = s / L[i * n + i];
    }
    return 1;
}
