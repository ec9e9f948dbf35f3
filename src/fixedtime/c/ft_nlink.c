/* The planar n-link arm with point masses: M, C, G (ft_nlink.h) and the
 * engine's plant family FT_PLANT_NLINK, the paper's Euler-Lagrange model (7)
 * M(q) ddq + C(q, dq) dq + G(q) = tau + d for a serial chain of n revolute joints
 * in the vertical plane, angles from the horizontal as for the two-link arm.
 *
 * Mass k sits at p_k = sum_{j<=k} l_j (cos th_j, sin th_j), th_j = q_1 + .. + q_j.
 * With mu_j = sum_{k>=j} m_k (the mass carried beyond link j) and
 * w_ji = l_j l_i mu_max(i,j):
 *
 *     M_ab = sum_{j>=a} sum_{i>=b} w_ji cos(th_j - th_i)           (+ J_a on the diagonal)
 *     C_ab = sum_{j>=a} sum_{i>=b} w_ji om_i sin(th_j - th_i),  om_i = dq_1 + .. + dq_i
 *     G_a  = g sum_{j>=a} l_j mu_j cos th_j
 *
 * C = sum_k m_k J_k^T dJ_k/dt, which for point masses is the Christoffel matrix.
 * Each double sum over j >= a, i >= b is a 2-D suffix sum of an n x n table
 * built in place in M and C: n^2 sines and cosines per call (G holds the
 * absolute angles until the gravity pass). */
#include <math.h>

#include "ft_engine.h"
#include "ft_mcg.h"
#include "ft_nlink.h"

void ft_nlink_mcg(const double *p, const double *q, const double *dq, double *M, double *C, double *G) {
    const int n = (int)p[FT_NLINK_N];
    const double g = p[FT_NLINK_GRAVITY];
    double *th = G; /* absolute angles, until the gravity pass */
    double s = 0.0, om = 0.0, mu;
    int i, j, k, a, b;
    for (j = 0; j < n; ++j) {
        s += q[j];
        th[j] = s;
    }
    /* the tables w_ji cos(th_j - th_i) and w_ji om_i sin(th_j - th_i) */
    for (i = 0; i < n; ++i) {
        const double li = p[FT_NLINK_LENGTH(n, i)];
        om += dq[i];
        for (j = 0; j < n; ++j) {
            double w, dth;
            k = i > j ? i : j;
            mu = 0.0;
            for (a = k; a < n; ++a) mu += p[FT_NLINK_MASS(n, a)];
            w = p[FT_NLINK_LENGTH(n, j)] * li * mu;
            dth = th[j] - th[i];
            M[j * n + i] = w * cos(dth);
            C[j * n + i] = w * om * sin(dth);
        }
    }
    /* 2-D suffix sums, in place: first over rows, then over columns */
    for (j = n - 2; j >= 0; --j)
        for (i = 0; i < n; ++i) {
            M[j * n + i] += M[(j + 1) * n + i];
            C[j * n + i] += C[(j + 1) * n + i];
        }
    for (i = n - 2; i >= 0; --i)
        for (j = 0; j < n; ++j) {
            M[j * n + i] += M[j * n + i + 1];
            C[j * n + i] += C[j * n + i + 1];
        }
    /* rotor inertias; the two suffix-sum orders round differently: make M
     * exactly symmetric */
    for (a = 0; a < n; ++a) {
        M[a * n + a] += p[FT_NLINK_ROTOR(n, a)];
        for (b = a + 1; b < n; ++b) {
            const double m = 0.5 * (M[a * n + b] + M[b * n + a]);
            M[a * n + b] = m;
            M[b * n + a] = m;
        }
    }
    /* gravity: per-link terms g l_j mu_j cos th_j in place of the angles, then a
     * suffix sum */
    mu = 0.0;
    for (j = n - 1; j >= 0; --j) {
        mu += p[FT_NLINK_MASS(n, j)];
        G[j] = g * p[FT_NLINK_LENGTH(n, j)] * mu * cos(G[j]);
    }
    for (j = n - 2; j >= 0; --j) G[j] += G[j + 1];
}

/* ---- plant family FT_PLANT_NLINK ----------------------------------------------- */

/* acc = M^-1 (((tau + d) - G) - C dq) */
static int nlink_accel(const double *p, int n, const double *q, const double *dq, const double *tau,
                       const double *d, double *acc, double *ws) {
    double *M = FT_MCG_M(ws, n), *C = FT_MCG_C(ws, n), *G = FT_MCG_G(ws, n);
    double *rhs = FT_MCG_RHS(ws, n), *L = FT_MCG_L(ws, n);
    ft_nlink_mcg(p, q, dq, M, C, G);
    ft_mcg_forces(n, tau, d, dq, C, G, rhs);
    return ft_spd_solve(n, M, rhs, acc, L);
}

/* M0 and b0 = G0 + C0 dq */
static void nlink_bias(const double *p, int n, const double *q, const double *dq, double *M0, double *b0,
                       double *ws) {
    double *C0 = FT_MCG_C(ws, n), *G0 = FT_MCG_G(ws, n);
    ft_nlink_mcg(p, q, dq, M0, C0, G0);
    ft_mcg_bias(n, dq, C0, G0, b0);
}

static long nlink_param_size(int n, int as_model) {
    (void)as_model;
    return n >= 1 ? (long)FT_NLINK_PARAMS(n) : -1;
}

/* the row starts with its joint count */
static int nlink_check_params(const double *p, int n) { return p[FT_NLINK_N] == (double)n; }

const ft_plant_family ft_plant_nlink = {"nlink", FT_PLANT_NLINK, nlink_accel, nlink_bias, ft_mcg_work_size,
                                        nlink_param_size, nlink_check_params, ft_mcg_gravity_coriolis};
