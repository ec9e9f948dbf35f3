/* Computed torque on the nominal model, e = q - q_d, de = dq - dq_d:
 *   STANDARD:  tau = M0 (ddq_d - Kd de - Kp e) + C0 dq + G0   (Kp [1/s^2], Kd [1/s])
 *   TORQUE_PD: tau = M0 ddq_d + C0 dq + G0 - Kp e - Kd de      (Kp [N m/rad], Kd [N m s/rad]) */
#include "ft_math.h"

void ft_ctc_init(ft_ctc_state *state, const ft_ctc_options *options) {
    (void)options;
    state->ticks = 0;
}

int ft_ctc_step(const ft_ctc_gains *g, const ft_ctc_options *o, const ft_loop *loop, const ft_input *in,
                ft_ctc_state *state, ft_output *out) {
    double w[FT_NDOF];
    int i;
    for (i = 0; i < FT_NDOF; ++i) {
        const double e = in->q[i] - in->q_d[i], de = in->dq[i] - in->dq_d[i];
        if (o->form == FT_FORM_STANDARD)
            w[i] = in->ddq_d[i] - g->Kd[i] * de - g->Kp[i] * e;
        else
            w[i] = in->ddq_d[i];
    }
    ft_model_torque(in, w, 0, out->command);
    if (o->form != FT_FORM_STANDARD)
        for (i = 0; i < FT_NDOF; ++i)
            out->command[i] -= g->Kp[i] * (in->q[i] - in->q_d[i]) + g->Kd[i] * (in->dq[i] - in->dq_d[i]);
    out->sigma_norm = -1.0;
    if (!ft_finish(loop, out, 0, 0)) return FT_NONFINITE;
    state->ticks += 1;
    return FT_OK;
}
