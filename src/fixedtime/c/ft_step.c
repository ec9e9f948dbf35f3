/* The exported controller's API (ft.h) over the engine's control laws.
 *
 * Each ft_<controller>_step is a thin layer over the law's family entry
 * (ft_ftnsm.c, ft_anftsmc.c, ft_ctc.c): when the gains or options differ from
 * those its state was prepared with (or at the first step after init), it packs
 * them into the law's gains row and option codes and prepares the law's
 * parameters into the state, once; then every step fills an ft_law_in from the
 * ft_input, calls the law, saturates the command, applies the anti-windup and
 * advances the state by forward Euler over loop.period: the sequence of the
 * engine's real-time tick (ft_tick in ft_loop.c) and of fixedtime.RealTimeController.
 *
 * b0 = C0 dq + G0 is formed as the engine's model families form it,
 * G0[i] + C0[i][0] dq[0] + C0[i][1] dq[1] + ..., when the input carries the matrix C0
 * (C0_given, as ft_twolink_input fills it): the step then equals the simulator's
 * sampled tick bit for bit. Otherwise it is G0[i] + C0dq[i]. */
#include <string.h> /* memcmp, memcpy: the one header beyond <math.h> of the exported step */

#include "ft.h"
#include "ft_laws.h"
#include "ft_math.h"

/* whether the (gains, options) pair differs in any byte from the key the state was
 * prepared with; if so the key takes it (memcpy copies the padding too, so that an
 * unchanged struct compares equal at the next step). libc's memcmp: a byte loop here
 * cost about 60 ns a step. */
static int ft_changed(const void *g, void *key_g, size_t ng, const void *o, void *key_o, size_t no, int *prepared) {
    if (*prepared && memcmp(g, key_g, ng) == 0 && memcmp(o, key_o, no) == 0) return 0;
    memcpy(key_g, g, ng);
    memcpy(key_o, o, no);
    *prepared = 1;
    return 1;
}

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
    law->t = 0.0; /* the exported laws read the reference row, not the time */
    law->h = loop->period;
    law->q = in->q;
    law->dq = in->dq;
    law->q_d = in->q_d;
    law->dq_d = in->dq_d;
    law->ddq_d = in->ddq_d;
    law->M0 = &in->M0[0][0];
    law->b0 = b0;
    law->G0 = in->G0;
    law->C0 = in->C0_given ? &in->C0[0][0] : NULL;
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

void ft_ftnsm_init(ft_ftnsm_state *state, const ft_ftnsm_options *options) {
    state->h[0] = options->h0[0];
    state->h[1] = options->h0[1];
    state->ticks = 0;
    state->prepared = 0; /* the first step prepares the parameters */
}

/* the gains row of ft_laws.h and the option codes o[0..7], prepared into P */
static void ftnsm_prepare_from(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, double *P) {
    double row[FT_FTNSM_ROW(FT_NDOF)], *s = row + 3 * FT_NDOF;
    ft_int codes[FT_FTNSM_NOPT];
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        row[i] = g->a1[i];
        row[FT_NDOF + i] = g->a2[i];
        row[2 * FT_NDOF + i] = g->Delta[i];
    }
    s[FT_FTNSM_Lambda_a] = g->Lambda_a;
    s[FT_FTNSM_Lambda_b] = g->Lambda_b;
    s[FT_FTNSM_Lambda_c] = g->Lambda_c;
    s[FT_FTNSM_Theta1] = (double)g->Theta1;
    s[FT_FTNSM_Theta2] = (double)g->Theta2;
    s[FT_FTNSM_Theta3] = (double)g->Theta3;
    s[FT_FTNSM_Theta4] = (double)g->Theta4;
    s[FT_FTNSM_phi1] = (double)g->phi1;
    s[FT_FTNSM_phi2] = (double)g->phi2;
    s[FT_FTNSM_varphi] = g->varphi;
    s[FT_FTNSM_Psi] = g->Psi;
    s[FT_FTNSM_nu] = g->nu;
    s[FT_FTNSM_mu] = g->mu;
    s[FT_FTNSM_alpha3] = g->alpha3;
    s[FT_FTNSM_alpha4] = g->alpha4;
    s[FT_FTNSM_alpha5] = g->alpha5;
    s[FT_FTNSM_Gamma] = g->Gamma;
    s[FT_FTNSM_ell1] = g->ell1;
    s[FT_FTNSM_ell2] = g->ell2;
    s[FT_FTNSM_d1] = g->d1;
    s[FT_FTNSM_d2] = g->d2;
    s[FT_FTNSM_sbar_tol] = g->sbar_tol;
    codes[0] = o->j_coeff;
    codes[1] = o->sbar_switch;
    codes[2] = o->theta_switch;
    codes[3] = o->phi_switch;
    codes[4] = o->uv;
    codes[5] = o->second_exponent;
    codes[6] = o->surface;
    codes[7] = o->discretization;
    (void)ft_law_ftnsm.prepare(FT_NDOF, row, codes, P);
}

int ft_ftnsm_step(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, const ft_loop *loop, const ft_input *in,
                  ft_ftnsm_state *state, ft_output *out) {
    double b0[FT_NDOF], W[FT_FTNSM_WORK_ROWS * FT_NDOF], dxc[2];
    ft_law_in law;
    /* what the Python law refuses, before anything is touched: a discretization
     * outside the enum, and the implicit law with the non-monotone printed u_v */
    if (FT_UNLIKELY(o->discretization != FT_DISCRETIZATION_EXPLICIT) &&
        (o->discretization != FT_DISCRETIZATION_IMPLICIT || o->uv == FT_UV_PRINTED))
        return FT_BAD_OPTION;
    if (FT_UNLIKELY(ft_changed(g, &state->key_gains, sizeof *g, o, &state->key_options, sizeof *o, &state->prepared)))
        ftnsm_prepare_from(g, o, state->params);
    ft_law_input(loop, in, state->h, b0, &law);
    /* a zero period gives the explicit law, the implicit law's h -> 0 limit (as in Python) */
    out->sigma_norm = ft_law_ftnsm.eval(state->params, &law, out->command, dxc, W);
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
    state->prepared = 0;
}

static void anftsmc_prepare_from(const ft_anftsmc_gains *g, const ft_anftsmc_options *o, double *P) {
    double row[FT_ANFTSMC_ROW(FT_NDOF)];
    const ft_int codes[1] = {o->sign_convention};
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        row[i] = g->alpha1[i];
        row[FT_NDOF + i] = g->alpha2[i];
        row[2 * FT_NDOF + i] = g->k[i];
        row[3 * FT_NDOF + i] = g->xi[i];
        row[4 * FT_NDOF + i] = g->lambda0[i];
        row[5 * FT_NDOF + i] = g->lambda1[i];
        row[6 * FT_NDOF + i] = g->lambda2[i];
    }
    row[7 * FT_NDOF] = g->alpha;
    row[7 * FT_NDOF + 1] = g->beta;
    row[7 * FT_NDOF + 2] = g->epsilon;
    (void)ft_law_anftsmc.prepare(FT_NDOF, row, codes, P);
}

int ft_anftsmc_step(const ft_anftsmc_gains *g, const ft_anftsmc_options *o, const ft_loop *loop,
                    const ft_input *in, ft_anftsmc_state *state, ft_output *out) {
    double xc[3 * FT_NDOF], dxc[3 * FT_NDOF], b0[FT_NDOF], W[2 * FT_NDOF];
    ft_law_in law;
    int i;
    if (FT_UNLIKELY(ft_changed(g, &state->key_gains, sizeof *g, o, &state->key_options, sizeof *o, &state->prepared)))
        anftsmc_prepare_from(g, o, state->params);
    for (i = 0; i < FT_NDOF; ++i) {
        xc[i] = state->b0_hat[i];
        xc[FT_NDOF + i] = state->b1_hat[i];
        xc[2 * FT_NDOF + i] = state->b2_hat[i];
    }
    ft_law_input(loop, in, xc, b0, &law);
    out->sigma_norm = ft_law_anftsmc.eval(state->params, &law, out->command, dxc, W);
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
    state->prepared = 0;
}

static void ctc_prepare_from(const ft_ctc_gains *g, const ft_ctc_options *o, double *P) {
    double row[FT_CTC_ROW(FT_NDOF)];
    const ft_int codes[1] = {o->form};
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        row[i] = g->Kp[i];
        row[FT_NDOF + i] = g->Kd[i];
    }
    (void)ft_law_ctc.prepare(FT_NDOF, row, codes, P);
}

int ft_ctc_step(const ft_ctc_gains *g, const ft_ctc_options *o, const ft_loop *loop, const ft_input *in,
                ft_ctc_state *state, ft_output *out) {
    double b0[FT_NDOF], W[FT_NDOF], no_state[1] = {0.0};
    ft_law_in law;
    if (FT_UNLIKELY(ft_changed(g, &state->key_gains, sizeof *g, o, &state->key_options, sizeof *o, &state->prepared)))
        ctc_prepare_from(g, o, state->params);
    ft_law_input(loop, in, no_state, b0, &law);
    out->sigma_norm = ft_law_ctc.eval(state->params, &law, out->command, no_state, W);
    if (!ft_finish(loop, out, no_state, 0)) return FT_NONFINITE;
    state->ticks += 1;
    return FT_OK;
}
