/* ANFTSMC baseline, (28)-(30) with the sign_convention readings:
 *   sigma_i = z1 + alpha1 sig^alpha(z1) + alpha2 sig^beta(z2)
 *   eq_i    = |z2|^(2-beta) (1 + alpha1 alpha |z1|^(alpha-1)) sign(z2) / (alpha2 beta)
 *   rho_i   = b0_hat + b1_hat |q_i| + b2_hat dq_i^2 + xi
 *   STANDARD: tau = C0 dq + G0 + M0 (ddq_d - eq - k sigma - rho tanh(sigma/epsilon))
 *   PRINTED:  tau = C0 dq + G0 + M0 (ddq_d - eq) + k sigma + rho tanh(sigma/epsilon)
 *   OUTSIDE:  tau = C0 dq + G0 + M0 (ddq_d - eq) - k sigma - rho tanh(sigma/epsilon)
 *   d/dt b0_hat = lambda0 |z2|^(beta-1) |sigma|, b1_hat: x |q_i|, b2_hat: x dq_i^2 */
#include "ft_math.h"

void ft_anftsmc_init(ft_anftsmc_state *state, const ft_anftsmc_options *options) {
    int i;
    (void)options;
    for (i = 0; i < FT_NDOF; ++i) {
        state->b0_hat[i] = 0.0;
        state->b1_hat[i] = 0.0;
        state->b2_hat[i] = 0.0;
    }
    state->ticks = 0;
}

int ft_anftsmc_step(const ft_anftsmc_gains *g, const ft_anftsmc_options *o, const ft_loop *loop,
                    const ft_input *in, ft_anftsmc_state *state, ft_output *out) {
    double w[FT_NDOF], extra[FT_NDOF], dxc[3 * FT_NDOF], ns = 0.0;
    const double alpha = g->alpha, beta = g->beta, eps = g->epsilon;
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        const double a1 = g->alpha1[i], a2 = g->alpha2[i], k = g->k[i], xi = g->xi[i];
        const double z1 = in->q[i] - in->q_d[i], z2 = in->dq[i] - in->dq_d[i];
        const double sig = z1 + a1 * ft_sigpow(z1, alpha) + a2 * ft_sigpow(z2, beta);
        const double eq = ft_abspow(z2, 2.0 - beta) * (1.0 + a1 * alpha * ft_abspow(z1, alpha - 1.0)) * ft_sign(z2) /
                          (a2 * beta);
        const double rho = state->b0_hat[i] + state->b1_hat[i] * fabs(in->q[i]) +
                           state->b2_hat[i] * in->dq[i] * in->dq[i] + xi;
        const double robust = k * sig + rho * tanh(sig / eps);
        double w2;
        ns += sig * sig;
        if (o->sign_convention == FT_SIGN_CONVENTION_STANDARD) {
            w[i] = in->ddq_d[i] - eq - robust;
            extra[i] = 0.0;
        } else if (o->sign_convention == FT_SIGN_CONVENTION_PRINTED) {
            w[i] = in->ddq_d[i] - eq;
            extra[i] = robust;
        } else {
            w[i] = in->ddq_d[i] - eq;
            extra[i] = -robust;
        }
        w2 = ft_abspow(z2, beta - 1.0) * fabs(sig);
        dxc[i] = g->lambda0[i] * w2;
        dxc[FT_NDOF + i] = g->lambda1[i] * w2 * fabs(in->q[i]);
        dxc[2 * FT_NDOF + i] = g->lambda2[i] * w2 * in->dq[i] * in->dq[i];
    }
    ft_model_torque(in, w, extra, out->command);
    out->sigma_norm = sqrt(ns);
    if (!ft_finish(loop, out, dxc, 3 * FT_NDOF)) return FT_NONFINITE;
    for (i = 0; i < FT_NDOF; ++i) {
        state->b0_hat[i] += loop->period * dxc[i];
        state->b1_hat[i] += loop->period * dxc[FT_NDOF + i];
        state->b2_hat[i] += loop->period * dxc[2 * FT_NDOF + i];
    }
    state->ticks += 1;
    return FT_OK;
}
