/* Computed-torque control on the nominal model (the paper's first baseline),
 * e = q - q_d, de = dq - dq_d, b0 = C0 dq + G0, in the two readings of o[0] (form):
 *   0 standard:  tau = b0 + M0 (ddq_d - Kd de - Kp e)   (Kp [1/s^2], Kd [1/s])
 *   1 torque_pd: tau = b0 + M0 ddq_d - (Kp e + Kd de)   (Kp [N m/rad], Kd [N m s/rad])
 * The paper cites the baseline with Kp = 200, Kd = 20 but prints no law; these are
 * its two readings (docs/paper-notes.md, "The baselines"). Gains row g (CTCGains):
 * [Kp (n), Kd (n)].
 * No state; scratch row 5 of W holds the acceleration command. */
#include "ft_laws.h"
#include "ft_math.h"

enum { FORM_STANDARD = 0, FORM_TORQUE_PD = 1 };

/* the law for n joints; ft_ctc_law calls it with n the constant 2 for the paper's arm */
static FT_INLINE double ctc_law(const int n, const double *g, const ft_int *o, const ft_law_in *in, double *tau,
                                double *dxc, double *W) {
    const ft_int form = o[0];
    const double *Kp = g, *Kd = g + n;
    double *u_acc = W + 5 * n;
    int i, j;
    (void)dxc;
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

double ft_ctc_law(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc, double *W) {
    return in->n == 2 ? ctc_law(2, g, o, in, tau, dxc, W) : ctc_law(in->n, g, o, in, tau, dxc, W);
}

static int ctc_n_state(int n) {
    (void)n;
    return 0;
}

static long ctc_gains_size(int n) { return FT_CTC_ROW(n); }

/* the values of o[0]: form 2 */
static const int ctc_option_values[1] = {2};

const ft_law_family ft_law_ctc = {"ctc", FT_LAW_CTC, ft_ctc_law, ctc_n_state, ctc_gains_size, 1, ctc_option_values};
