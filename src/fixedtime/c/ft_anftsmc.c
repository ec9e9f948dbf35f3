/* The ANFTSMC baseline (Boukattaya et al. 2018, as printed in the paper's
 * (28)-(30)) on the nominal model. Per joint i, z1 = q_i - q_d,i, z2 = dq_i - dq_d,i:
 *   sigma_i = z1 + alpha1 sig^alpha(z1) + alpha2 sig^beta(z2)                       (28)
 *   eq_i    = |z2|^(2-beta) (1 + alpha1 alpha |z1|^(alpha-1)) sign(z2) / (alpha2 beta)
 *   rho_i   = b0_hat + b1_hat |q_i| + b2_hat dq_i^2 + xi
 *   robust  = k sigma_i + rho_i tanh(sigma_i / epsilon)                            (29)
 * with the three readings of the printed parentheses (o[0], sign_convention):
 *   0 standard: tau = b0 + M0 (ddq_d - eq - robust)
 *   1 printed:  tau = b0 + M0 (ddq_d - eq) + robust   (positive feedback: it diverges)
 *   2 outside:  tau = b0 + M0 (ddq_d - eq) - robust
 * b0 = C0 dq + G0, and the adaptation
 *   d/dt b0_hat = lambda0 |z2|^(beta-1) |sigma|, b1_hat: x |q_i|, b2_hat: x dq_i^2  (30)
 *
 * The index i of (29)-(30) is read per joint (one set of estimates per joint,
 * starting at 0); sign(z2) in eq_i is kept, |z2|^(2-beta) sign(z2) being
 * continuous (docs/paper-notes.md, "The baselines"). Gains row g (ANFTSMCGains.as_array): [alpha1 (n), alpha2 (n), k (n), xi (n),
 * lambda0 (n), lambda1 (n), lambda2 (n), alpha, beta, epsilon]. State xc =
 * [b0_hat (n), b1_hat (n), b2_hat (n)]. Scratch rows of W: 5 the acceleration
 * command, 6 the torque added outside M0. */
#include "ft_laws.h"
#include "ft_math.h"

enum { SIGN_STANDARD = 0, SIGN_PRINTED = 1 };

/* the gains row under the paper's names */
typedef struct {
    const double *alpha1, *alpha2, *k, *xi, *lambda0, *lambda1, *lambda2; /* n each */
    double alpha, beta, epsilon;
} anftsmc_gains;

static FT_INLINE void anftsmc_unpack(int n, const double *g, anftsmc_gains *G) {
    G->alpha1 = g;
    G->alpha2 = g + n;
    G->k = g + 2 * n;
    G->xi = g + 3 * n;
    G->lambda0 = g + 4 * n;
    G->lambda1 = g + 5 * n;
    G->lambda2 = g + 6 * n;
    G->alpha = g[7 * n];
    G->beta = g[7 * n + 1];
    G->epsilon = g[7 * n + 2];
}

/* the law for n joints; ft_anftsmc_law calls it with n the constant 2 for the paper's arm */
static FT_INLINE double anftsmc_law(const int n, const double *g, const ft_int *o, const ft_law_in *in, double *tau,
                                    double *dxc, double *W) {
    const ft_int convention = o[0];
    const double *b0_hat = in->xc, *b1_hat = in->xc + n, *b2_hat = in->xc + 2 * n;
    double *u_acc = W + 5 * n, *u_out = W + 6 * n;
    anftsmc_gains G;
    double ns = 0.0, alpha, beta, eps;
    int i, j;

    anftsmc_unpack(n, g, &G);
    alpha = G.alpha;
    beta = G.beta;
    eps = G.epsilon;
    for (i = 0; i < n; ++i) {
        const double a1 = G.alpha1[i], a2 = G.alpha2[i];
        const double z1 = in->q[i] - in->q_d[i], z2 = in->dq[i] - in->dq_d[i];
        const double sigma = z1 + a1 * ft_sigpow(z1, alpha) + a2 * ft_sigpow(z2, beta); /* (28) */
        const double eq = ft_abspow(z2, 2.0 - beta) * (1.0 + a1 * alpha * ft_abspow(z1, alpha - 1.0)) * ft_sign(z2) /
                          (a2 * beta);
        const double rho = b0_hat[i] + b1_hat[i] * fabs(in->q[i]) + b2_hat[i] * in->dq[i] * in->dq[i] + G.xi[i];
        const double robust = G.k[i] * sigma + rho * tanh(sigma / eps); /* (29), tanh for sign */
        double w2;
        ns += sigma * sigma;
        if (convention == SIGN_STANDARD) {
            u_acc[i] = in->ddq_d[i] - eq - robust;
            u_out[i] = 0.0;
        } else if (convention == SIGN_PRINTED) {
            u_acc[i] = in->ddq_d[i] - eq;
            u_out[i] = robust;
        } else { /* outside */
            u_acc[i] = in->ddq_d[i] - eq;
            u_out[i] = -robust;
        }
        w2 = ft_abspow(z2, beta - 1.0) * fabs(sigma); /* (30) */
        dxc[i] = G.lambda0[i] * w2;
        dxc[n + i] = G.lambda1[i] * w2 * fabs(in->q[i]);
        dxc[2 * n + i] = G.lambda2[i] * w2 * in->dq[i] * in->dq[i];
    }
    for (i = 0; i < n; ++i) {
        double t = in->b0[i] + u_out[i];
        for (j = 0; j < n; ++j) t += in->M0[i * n + j] * u_acc[j];
        tau[i] = t;
    }
    return sqrt(ns);
}

double ft_anftsmc_law(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc, double *W) {
    return in->n == 2 ? anftsmc_law(2, g, o, in, tau, dxc, W) : anftsmc_law(in->n, g, o, in, tau, dxc, W);
}

static int anftsmc_n_state(int n) { return 3 * n; }

static long anftsmc_gains_size(int n) { return FT_ANFTSMC_ROW(n); }

/* the values of o[0]: sign_convention 3 */
static const int anftsmc_option_values[1] = {3};

const ft_law_family ft_law_anftsmc = {"anftsmc", FT_LAW_ANFTSMC, ft_anftsmc_law, anftsmc_n_state, anftsmc_gains_size, 1,
                                       anftsmc_option_values};
