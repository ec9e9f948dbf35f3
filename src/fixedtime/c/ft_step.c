/* The exported controller's API (ft.h) over the engine's control laws.
 *
 * Each ft_<controller>_step is a thin layer: it packs the gains struct into the
 * law's gains row and the option enums into its option codes (the layouts of
 * ft_laws.h, the rows the Python controller classes build), fills an ft_law_in
 * from the ft_input, calls the law (ft_ftnsm.c, ft_anftsmc.c, ft_ctc.c), then
 * saturates the command, applies the anti-windup and advances the state by
 * forward Euler over loop.period: the sequence of the engine's sampled tick
 * (ft_tick in ft_loop.c, which fixedtime.RealTimeController and the simulator's
 * hold="zoh" run).
 *
 * b0 = C0 dq + G0 is formed as the engine's model families form it,
 * G0[i] + C0[i][0] dq[0] + C0[i][1] dq[1] + ..., when the input carries the matrix C0
 * (C0_given, as ft_twolink_input fills it): the step then equals the simulator's
 * sampled tick bit for bit. Otherwise it is G0[i] + C0dq[i]. */
#include "ft.h"
#include "ft_laws.h"
#include "ft_math.h"

/* b0 = G0 + C0 dq and the law's view of one tick */
static void ft_law_input(const ft_loop *loop, const ft_input *in, const double *xc, double b0[FT_NDOF],
                         ft_law_in *law) {
    int i, j;
    for (i = 0; i < FT_NDOF; ++i) {
        if (in->C0_given) {
            double s = in->G0[i];
            for (j = 0; j < FT_NDOF; ++j) s += in->C0[i][j] * in->dq[j];
            b0[i] = s;
        } else {
            b0[i] = in->G0[i] + in->C0dq[i];
        }
    }
    law->n = FT_NDOF;
    law->h = loop->period;
    law->q = in->q;
    law->dq = in->dq;
    law->q_d = in->q_d;
    law->dq_d = in->dq_d;
    law->ddq_d = in->ddq_d;
    law->M0 = &in->M0[0][0];
    law->b0 = b0;
    law->xc = xc;
}

/* Saturate the command into out->tau; zero dxc under FREEZE anti-windup while
 * saturated; returns 1 when the command, torque and dxc are all finite. */
static int ft_finish(const ft_loop *loop, ft_output *out, double *dxc, int nx) {
    int i, sat = 0, ok = 1;
    for (i = 0; i < FT_NDOF; ++i) {
        double c = out->command[i], L = loop->torque_limit[i];
        if (c > L) {
            out->tau[i] = L;
            sat = 1;
        } else if (c < -L) {
            out->tau[i] = -L;
            sat = 1;
        } else {
            out->tau[i] = c;
        }
    }
    out->saturated = sat;
    if (sat && loop->anti_windup == FT_ANTI_WINDUP_FREEZE)
        for (i = 0; i < nx; ++i) dxc[i] = 0.0;
    for (i = 0; i < FT_NDOF; ++i)
        if (!isfinite(out->tau[i]) || !isfinite(out->command[i])) ok = 0;
    for (i = 0; i < nx; ++i)
        if (!isfinite(dxc[i])) ok = 0;
    return ok;
}

/* ---- FTNSM ------------------------------------------------------------------------ */

#define FTNSM_ROW FT_FTNSM_ROW(FT_NDOF)

void ft_ftnsm_init(ft_ftnsm_state *state, const ft_ftnsm_options *options) {
    int i;
    state->h[0] = options->h0[0];
    state->h[1] = options->h0[1];
    state->ticks = 0;
    for (i = 0; i < FT_NDOF; ++i) {
        state->j1[i] = 0.0;
        state->j2[i] = 0.0;
        state->jkey_Delta[i] = 0.0; /* Delta > 0: the first step fills the cache */
    }
    state->jkey_r = 0.0;
    state->jkey_code = -1;
}

/* j1, j2 of (13) per joint for the reading j_coeff, the expressions of the FTNSM
 * gains row (ft_laws.h) in the same order (r = Theta3/Theta4):
 *   derived: (2 - r) Delta^(r-1), (r - 1) Delta^(r-2)
 *   printed: (2 Theta4 - Theta3/Theta4) Delta^(r-1), (Theta3 - Theta4/Theta4) Delta^(r-2).
 * They depend on the gains alone, so the state keeps them (two pow calls per joint
 * saved at every tick) and recomputes them when Delta, r or j_coeff change. */
static void ftnsm_j_coefficients(const ft_ftnsm_gains *g, int jcode, ft_ftnsm_state *state) {
    const double T3 = (double)g->Theta3, T4 = (double)g->Theta4, r = T3 / T4;
    int i, same = state->jkey_code == jcode && state->jkey_r == r;
    for (i = 0; i < FT_NDOF && same; ++i) same = state->jkey_Delta[i] == g->Delta[i];
    if (same) return;
    for (i = 0; i < FT_NDOF; ++i) {
        const double D = g->Delta[i], p1 = pow(D, r - 1.0), p2 = pow(D, r - 2.0);
        if (jcode == FT_J_COEFF_DERIVED) {
            state->j1[i] = (2.0 - r) * p1;
            state->j2[i] = (r - 1.0) * p2;
        } else {
            state->j1[i] = (2.0 * T4 - T3 / T4) * p1;
            state->j2[i] = (T3 - T4 / T4) * p2;
        }
        state->jkey_Delta[i] = D;
    }
    state->jkey_r = r;
    state->jkey_code = jcode;
}

/* the gains row of ft_laws.h and the option codes o[0..7] */
static void ftnsm_pack(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, ft_ftnsm_state *state,
                       double row[FTNSM_ROW], ft_int codes[FT_FTNSM_NOPT]) {
    double *s = row + 3 * FT_NDOF, *jd = row + FT_FTNSM_J(FT_NDOF, 0), *jp = row + FT_FTNSM_J(FT_NDOF, 1);
    double *jsel = o->j_coeff == FT_J_COEFF_DERIVED ? jd : jp, *jother = jsel == jd ? jp : jd;
    int i;
    ftnsm_j_coefficients(g, (int)o->j_coeff, state);
    for (i = 0; i < FT_NDOF; ++i) {
        row[i] = g->a1[i];
        row[FT_NDOF + i] = g->a2[i];
        row[2 * FT_NDOF + i] = g->Delta[i];
        /* the law reads the pair of the selected reading only */
        jsel[i] = state->j1[i];
        jsel[FT_NDOF + i] = state->j2[i];
        jother[i] = 0.0;
        jother[FT_NDOF + i] = 0.0;
    }
    s[FT_FTNSM_LAMBDA_A] = g->Lambda_a;
    s[FT_FTNSM_LAMBDA_B] = g->Lambda_b;
    s[FT_FTNSM_LAMBDA_C] = g->Lambda_c;
    s[FT_FTNSM_THETA1] = (double)g->Theta1;
    s[FT_FTNSM_THETA2] = (double)g->Theta2;
    s[FT_FTNSM_THETA3] = (double)g->Theta3;
    s[FT_FTNSM_THETA4] = (double)g->Theta4;
    s[FT_FTNSM_PHI1] = (double)g->phi1;
    s[FT_FTNSM_PHI2] = (double)g->phi2;
    s[FT_FTNSM_VARPHI] = g->varphi;
    s[FT_FTNSM_PSI] = g->Psi;
    s[FT_FTNSM_NU] = g->nu;
    s[FT_FTNSM_MU] = g->mu;
    s[FT_FTNSM_ALPHA3] = g->alpha3;
    s[FT_FTNSM_ALPHA4] = g->alpha4;
    s[FT_FTNSM_ALPHA5] = g->alpha5;
    s[FT_FTNSM_GAMMA] = g->Gamma;
    s[FT_FTNSM_ELL1] = g->ell1;
    s[FT_FTNSM_ELL2] = g->ell2;
    s[FT_FTNSM_D1] = g->d1;
    s[FT_FTNSM_D2] = g->d2;
    s[FT_FTNSM_SBAR_TOL] = g->sbar_tol;
    codes[0] = o->j_coeff;
    codes[1] = o->sbar_switch;
    codes[2] = o->theta_switch;
    codes[3] = o->phi_switch;
    codes[4] = o->uv;
    codes[5] = o->second_exponent;
    codes[6] = o->surface;
    codes[7] = o->discretization;
}

int ft_ftnsm_step(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, const ft_loop *loop, const ft_input *in,
                  ft_ftnsm_state *state, ft_output *out) {
    double row[FTNSM_ROW], b0[FT_NDOF], W[FT_LAW_SCRATCH_ROWS * FT_NDOF], dxc[2];
    ft_int codes[FT_FTNSM_NOPT];
    ft_law_in law;
    /* what AdaptiveFTNSM refuses, before anything is touched: a discretization
     * outside the enum, and the implicit law with the non-monotone printed u_v */
    if (FT_UNLIKELY(o->discretization != FT_DISCRETIZATION_EXPLICIT) &&
        (o->discretization != FT_DISCRETIZATION_IMPLICIT || o->uv == FT_UV_PRINTED))
        return FT_BAD_OPTION;
    ftnsm_pack(g, o, state, row, codes);
    ft_law_input(loop, in, state->h, b0, &law);
    /* a zero period gives the explicit law, the implicit law's h -> 0 limit (as ft_ftnsm_law does) */
    out->sigma_norm = ft_ftnsm_law(row, codes, &law, out->command, dxc, W);
    if (!ft_finish(loop, out, dxc, 2)) return FT_NONFINITE;
    state->h[0] += loop->period * dxc[0];
    state->h[1] += loop->period * dxc[1];
    state->ticks += 1;
    return FT_OK;
}

/* ---- ANFTSMC -------------------------------------------------------------------------- */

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
    double row[FT_ANFTSMC_ROW(FT_NDOF)], xc[3 * FT_NDOF], dxc[3 * FT_NDOF], b0[FT_NDOF];
    double W[FT_LAW_SCRATCH_ROWS * FT_NDOF];
    const ft_int codes[1] = {o->sign_convention};
    ft_law_in law;
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        row[i] = g->alpha1[i];
        row[FT_NDOF + i] = g->alpha2[i];
        row[2 * FT_NDOF + i] = g->k[i];
        row[3 * FT_NDOF + i] = g->xi[i];
        row[4 * FT_NDOF + i] = g->lambda0[i];
        row[5 * FT_NDOF + i] = g->lambda1[i];
        row[6 * FT_NDOF + i] = g->lambda2[i];
        xc[i] = state->b0_hat[i];
        xc[FT_NDOF + i] = state->b1_hat[i];
        xc[2 * FT_NDOF + i] = state->b2_hat[i];
    }
    row[7 * FT_NDOF] = g->alpha;
    row[7 * FT_NDOF + 1] = g->beta;
    row[7 * FT_NDOF + 2] = g->epsilon;
    ft_law_input(loop, in, xc, b0, &law);
    out->sigma_norm = ft_anftsmc_law(row, codes, &law, out->command, dxc, W);
    if (!ft_finish(loop, out, dxc, 3 * FT_NDOF)) return FT_NONFINITE;
    for (i = 0; i < FT_NDOF; ++i) {
        state->b0_hat[i] += loop->period * dxc[i];
        state->b1_hat[i] += loop->period * dxc[FT_NDOF + i];
        state->b2_hat[i] += loop->period * dxc[2 * FT_NDOF + i];
    }
    state->ticks += 1;
    return FT_OK;
}

/* ---- computed torque -------------------------------------------------------------------- */

void ft_ctc_init(ft_ctc_state *state, const ft_ctc_options *options) {
    (void)options;
    state->ticks = 0;
}

int ft_ctc_step(const ft_ctc_gains *g, const ft_ctc_options *o, const ft_loop *loop, const ft_input *in,
                ft_ctc_state *state, ft_output *out) {
    double row[FT_CTC_ROW(FT_NDOF)], b0[FT_NDOF], W[FT_LAW_SCRATCH_ROWS * FT_NDOF], no_state[1] = {0.0};
    const ft_int codes[1] = {o->form};
    ft_law_in law;
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        row[i] = g->Kp[i];
        row[FT_NDOF + i] = g->Kd[i];
    }
    ft_law_input(loop, in, no_state, b0, &law);
    out->sigma_norm = ft_ctc_law(row, codes, &law, out->command, no_state, W);
    if (!ft_finish(loop, out, no_state, 0)) return FT_NONFINITE;
    state->ticks += 1;
    return FT_OK;
}
