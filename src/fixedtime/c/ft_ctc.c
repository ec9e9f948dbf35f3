/* Computed-torque control on the nominal model (the paper's first baseline),
 * e = q - q_d, de = dq - dq_d, b0 = C0 dq + G0, in the two readings of o[0] (form):
 *   0 standard:  tau = b0 + M0 (ddq_d - Kd de - Kp e)   (Kp [1/s^2], Kd [1/s])
 *   1 torque_pd: tau = b0 + M0 ddq_d - (Kp e + Kd de)   (Kp [N m/rad], Kd [N m s/rad])
 * The paper cites the baseline with Kp = 200, Kd = 20 but prints no law; these are
 * its two readings (docs/paper-notes.md, "The baselines"). Gains row g (CTCGains):
 * [Kp (n), Kd (n)]. No state; the scratch W holds the acceleration command. */
#include "ft_laws.h"
#include "ft_math.h"

enum { FORM_STANDARD = 0, FORM_TORQUE_PD = 1 };

/* P: the struct, then Kp, Kd (ft_laws.h) */
static int ctc_prepare(int n, const double *g, const ft_int *o, double *P) {
    ft_ctc_params *c = (ft_ctc_params *)P;
    double *Kp = P + FT_PARAMS_HEAD(ft_ctc_params);
    int i;
    c->n = n;
    c->form = o[0];
    for (i = 0; i < 2 * n; ++i) Kp[i] = g[i];
    return 1;
}

/* the law for n joints; ctc_eval calls it with n the constant 2 for the paper's arm */
static FT_INLINE double ctc_law(const int n, const double *P, const ft_law_in *in, double *tau, double *W) {
    const ft_int form = ((const ft_ctc_params *)P)->form;
    const double *Kp = P + FT_PARAMS_HEAD(ft_ctc_params), *Kd = Kp + n;
    double *u_acc = W;
    int i, j;
    for (i = 0; i < n; ++i) {
        const double e = in->q[i] - in->q_d[i], de = in->dq[i] - in->dq_d[i];
        if (form == FORM_STANDARD)
            u_acc[i] = in->ddq_d[i] - Kd[i] * de - Kp[i] * e;
        else
            u_acc[i] = in->ddq_d[i];
    }
    for (i = 0; i < n; ++i) {
        double t = in->b0[i];
        for (j = 0; j < n; ++j) t += in->M0[i * n + j] * u_acc[j];
        if (form == FORM_TORQUE_PD) t -= Kp[i] * (in->q[i] - in->q_d[i]) + Kd[i] * (in->dq[i] - in->dq_d[i]);
        tau[i] = t;
    }
    return -1.0;
}

static double ctc_eval(const double *P, const ft_law_in *in, double *tau, double *dxc, double *W) {
    (void)dxc;
    return in->n == 2 ? ctc_law(2, P, in, tau, W) : ctc_law(in->n, P, in, tau, W);
}

static int ctc_n_state(int n) {
    (void)n;
    return 0;
}

static long ctc_gains_size(int n) { return FT_CTC_ROW(n); }
static long ctc_params_size(int n) { return FT_CTC_PARAMS(n); }
static long ctc_work_size(int n) { return n; } /* the acceleration command */

/* the values of o[0]: form 2 */
static const int ctc_option_values[1] = {2};
static const char *const ctc_gain_names[] = {"Kp[n]", "Kd[n]", NULL};

const ft_law_family ft_law_ctc = {"ctc", FT_LAW_CTC, ctc_eval, ctc_n_state, ctc_gains_size, 1, ctc_option_values,
                                  ctc_params_size, ctc_prepare, ctc_work_size, 0, ctc_gain_names};
