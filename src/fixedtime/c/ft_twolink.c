#include <math.h>

#include "ft_twolink.h"

void ft_twolink_mcg(const ft_twolink_params *p, const double q[2], const double dq[2], double M[2][2],
                    double C[2][2], double G[2]) {
    const double m1 = p->m1, m2 = p->m2, l1 = p->l1, l2 = p->l2, g = p->g;
    const double c2 = cos(q[1]), s2 = sin(q[1]);
    const double a = m2 * l1 * l2;
    const double h = -a * s2;
    const double c1 = cos(q[0]), c12 = cos(q[0] + q[1]);
    M[0][0] = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * a * c2 + p->J1;
    M[0][1] = m2 * l2 * l2 + a * c2;
    M[1][0] = M[0][1];
    M[1][1] = m2 * l2 * l2 + p->J2;
    C[0][0] = h * dq[1];
    C[0][1] = h * (dq[0] + dq[1]);
    C[1][0] = -h * dq[0];
    C[1][1] = 0.0;
    G[0] = (m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12;
    G[1] = m2 * g * l2 * c12;
}

#if FT_NDOF == 2
void ft_twolink_input(const ft_twolink_params *p, ft_input *in) {
    double C[2][2];
    int i;
    ft_twolink_mcg(p, in->q, in->dq, in->M0, C, in->G0);
    for (i = 0; i < 2; ++i) in->C0dq[i] = C[i][0] * in->dq[0] + C[i][1] * in->dq[1];
}
#endif
