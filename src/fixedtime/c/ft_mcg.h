/* What the plant families that give M, C and G as matrices (the two-link and
 * the n-link arms) share: the right-hand side of M ddq = rhs, the nominal bias
 * b0 = G0 + C0 dq, and the layout of their scratch. Private to the engine. */
#ifndef FIXEDTIME_FT_MCG_H
#define FIXEDTIME_FT_MCG_H

#include <stddef.h>

/* Scratch of an M, C, G family at n joints, in this order: M (n x n),
 * C (n x n), G (n), rhs (n), the Cholesky factor L (n x n). The model's bias
 * uses C and G of it. */
#define FT_MCG_M(ws, n) (ws)
#define FT_MCG_C(ws, n) ((ws) + (size_t)(n) * (size_t)(n))
#define FT_MCG_G(ws, n) ((ws) + 2 * (size_t)(n) * (size_t)(n))
#define FT_MCG_RHS(ws, n) ((ws) + 2 * (size_t)(n) * (size_t)(n) + (size_t)(n))
#define FT_MCG_L(ws, n) ((ws) + 2 * (size_t)(n) * (size_t)(n) + 2 * (size_t)(n))

static inline size_t ft_mcg_work_size(int n) {
    return 3 * (size_t)n * (size_t)n + 2 * (size_t)n;
}

/* rhs = ((tau + d) - G) - sum_j C_ij dq_j, in this order */
static inline void ft_mcg_forces(int n, const double *tau, const double *d, const double *dq, const double *C,
                                 const double *G, double *rhs) {
    int i, j;
    for (i = 0; i < n; ++i) {
        double s = tau[i] + d[i] - G[i];
        for (j = 0; j < n; ++j) s -= C[i * n + j] * dq[j];
        rhs[i] = s;
    }
}

/* b0 = G0 + sum_j C0_ij dq_j, in this order */
static inline void ft_mcg_bias(int n, const double *dq, const double *C0, const double *G0, double *b0) {
    int i, j;
    for (i = 0; i < n; ++i) {
        double s = G0[i];
        for (j = 0; j < n; ++j) s += C0[i * n + j] * dq[j];
        b0[i] = s;
    }
}

/* gravity_coriolis of these families: G0 and C0 as their bias just left them in the
 * scratch (FT_MCG_G, FT_MCG_C), each where its pointer is not NULL */
static inline void ft_mcg_gravity_coriolis(const double *p, int n, const double *q, const double *dq, double *G0,
                                           double *C0, double *ws) {
    int i;
    (void)p;
    (void)q;
    (void)dq;
    if (G0)
        for (i = 0; i < n; ++i) G0[i] = FT_MCG_G(ws, n)[i];
    if (C0)
        for (i = 0; i < n * n; ++i) C0[i] = FT_MCG_C(ws, n)[i];
}

#endif /* FIXEDTIME_FT_MCG_H */
