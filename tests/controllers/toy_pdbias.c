/* A toy control law that lives outside the package: PD plus the nominal bias, with
 * an optional integral of the position error,
 *
 *   tau = b0 - Kp e - Kd de - Ki z,   dz/dt = e      (e = q - q_d, de = dq - dq_d)
 *
 * b0 = C0(q, dq) dq + G0(q) from the controller's nominal model. Gains row g:
 * [Kp, Kd, Ki] (one value for every joint); option o[0] (integral): 0 "on",
 * 1 "off" (dz = 0 and no Ki term). State: z, n entries. */
#include "ft_engine.h"

static double toy_eval(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc,
                       double *W) {
    const double Kp = g[0], Kd = g[1], Ki = g[2];
    const int integral = o[0] == 0;
    int i;
    (void)W;
    for (i = 0; i < in->n; ++i) {
        const double e = in->q[i] - in->q_d[i], de = in->dq[i] - in->dq_d[i];
        double t = in->b0[i] - Kp * e - Kd * de;
        if (integral) t -= Ki * in->xc[i];
        tau[i] = t;
        dxc[i] = integral ? e : 0.0;
    }
    return -1.0; /* no sliding variable */
}

static int toy_n_state(int n) { return n; }

static long toy_gains_size(int n) {
    (void)n;
    return 3;
}

/* the one option (integral) takes the codes 0 and 1 */
static const int toy_option_values[1] = {2};

const ft_law_family ft_law_toy_pdbias = {"toy_pdbias", 1017, toy_eval, toy_n_state, toy_gains_size, 1,
                                         toy_option_values};
