/* The paper's two-link arm (Section 4, (25)): M, C, G (ft_twolink.h) and the
 * engine's plant family FT_PLANT_TWOLINK. M is the printed mass matrix with
 * J1, J2 on its diagonal, G the printed gravity (angles from the horizontal),
 * and C the Christoffel matrix [[h dq2, h (dq1 + dq2)], [-h dq1, 0]],
 * h = -m2 l1 l2 sin q2, which gives the printed Z's product: C dq = Z dq
 * (docs/paper-notes.md, "The plant"). */
#include <math.h>

#include "ft_engine.h"
#include "ft_mcg.h"
#include "ft_twolink.h"

/* the trigonometric functions of q the arm's M, C and G need */
typedef struct {
    double c2, s2, c1, c12; /* cos q2, sin q2, cos q1, cos(q1 + q2) */
} twolink_trig;

static void twolink_trig_of(const double *q, twolink_trig *T) {
    T->c2 = cos(q[1]);
    T->s2 = sin(q[1]);
    T->c1 = cos(q[0]);
    T->c12 = cos(q[0] + q[1]);
}

static void twolink_mcg_trig(const double *p, const twolink_trig *T, const double *dq, double *M, double *C,
                             double *G) {
    const double m1 = p[FT_TWOLINK_M1], m2 = p[FT_TWOLINK_M2];
    const double l1 = p[FT_TWOLINK_L1], l2 = p[FT_TWOLINK_L2];
    const double J1 = p[FT_TWOLINK_J1], J2 = p[FT_TWOLINK_J2];
    const double g = p[FT_TWOLINK_G];
    const double c2 = T->c2, s2 = T->s2;
    const double a = m2 * l1 * l2;
    double h, c1, c12;
    /* mass matrix */
    M[0] = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * a * c2 + J1;
    M[1] = m2 * l2 * l2 + a * c2;
    M[2] = M[1];
    M[3] = m2 * l2 * l2 + J2;
    /* Christoffel Coriolis matrix */
    h = -a * s2;
    C[0] = h * dq[1];
    C[1] = h * (dq[0] + dq[1]);
    C[2] = -h * dq[0];
    C[3] = 0.0;
    /* gravity */
    c1 = T->c1;
    c12 = T->c12;
    G[0] = (m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12;
    G[1] = m2 * g * l2 * c12;
}

void ft_twolink_mcg_row(const double *p, const double *q, const double *dq, double *M, double *C, double *G) {
    twolink_trig T;
    twolink_trig_of(q, &T);
    twolink_mcg_trig(p, &T, dq, M, C, G);
}

/* The family keeps, after the M, C, G scratch, the angles and trigonometric values of
 * the model's last evaluation: the true plant at the same q (every stage of a run
 * without measurement noise) takes them instead of evaluating cos and sin again
 * (the same values, so the same bits). Layout: flag, q1, q2, then twolink_trig. */
#define TWOLINK_MEMO(ws) ((ws) + ft_mcg_work_size(2))
#define TWOLINK_MEMO_SIZE 7

static size_t twolink_work_size(int n) {
    (void)n;
    return ft_mcg_work_size(2) + TWOLINK_MEMO_SIZE;
}

static void twolink_trig_store(const double *q, const twolink_trig *T, double *ws) {
    double *m = TWOLINK_MEMO(ws);
    m[0] = 1.0;
    m[1] = q[0];
    m[2] = q[1];
    m[3] = T->c2;
    m[4] = T->s2;
    m[5] = T->c1;
    m[6] = T->c12;
}

static void twolink_trig_take(const double *q, twolink_trig *T, const double *ws) {
    const double *m = TWOLINK_MEMO(ws);
    if (m[0] == 1.0 && m[1] == q[0] && m[2] == q[1]) {
        T->c2 = m[3];
        T->s2 = m[4];
        T->c1 = m[5];
        T->c12 = m[6];
    } else {
        twolink_trig_of(q, T);
    }
}

void ft_twolink_mcg(const ft_twolink_params *p, const double q[2], const double dq[2], double M[2][2],
                    double C[2][2], double G[2]) {
    const double row[FT_TWOLINK_PARAMS] = {p->m1, p->m2, p->l1, p->l2, p->J1, p->J2, p->g};
    double Mf[4], Cf[4];
    int i;
    ft_twolink_mcg_row(row, q, dq, Mf, Cf, G);
    for (i = 0; i < 4; ++i) {
        M[i / 2][i % 2] = Mf[i];
        C[i / 2][i % 2] = Cf[i];
    }
}

#if FT_NDOF == 2
void ft_twolink_input(const ft_twolink_params *p, ft_input *in) {
    double C[2][2];
    int i;
    ft_twolink_mcg(p, in->q, in->dq, in->M0, C, in->G0);
    for (i = 0; i < 2; ++i) {
        in->C0dq[i] = C[i][0] * in->dq[0] + C[i][1] * in->dq[1];
        in->C0[i][0] = C[i][0];
        in->C0[i][1] = C[i][1];
    }
    in->C0_given = 1;
}
#endif

/* ---- plant family FT_PLANT_TWOLINK (n = 2) -------------------------------------- */

/* acc = M^-1 (((tau + d) - G) - C dq); the arm has 2 joints (param_size refuses any
 * other n), which the loops below take as the constant they are */
static int twolink_accel(const double *p, int n, const double *q, const double *dq, const double *tau,
                         const double *d, double *acc, double *ws) {
    double *M = FT_MCG_M(ws, 2), *C = FT_MCG_C(ws, 2), *G = FT_MCG_G(ws, 2);
    double *rhs = FT_MCG_RHS(ws, 2), *L = FT_MCG_L(ws, 2);
    twolink_trig T;
    (void)n;
    twolink_trig_take(q, &T, ws);
    twolink_mcg_trig(p, &T, dq, M, C, G);
    ft_mcg_forces(2, tau, d, dq, C, G, rhs);
    return ft_spd_solve(2, M, rhs, acc, L);
}

/* M0 and b0 = G0 + C0 dq */
static void twolink_bias(const double *p, int n, const double *q, const double *dq, double *M0, double *b0,
                         double *ws) {
    double *C0 = FT_MCG_C(ws, 2), *G0 = FT_MCG_G(ws, 2);
    twolink_trig T;
    (void)n;
    twolink_trig_of(q, &T);
    twolink_trig_store(q, &T, ws);
    twolink_mcg_trig(p, &T, dq, M0, C0, G0);
    ft_mcg_bias(2, dq, C0, G0, b0);
}


/* the row has 7 values, and the arm 2 joints (the plant's row and the model's alike) */
static long twolink_param_size(int n, int as_model) {
    (void)as_model;
    return n == 2 ? (long)FT_TWOLINK_PARAMS : -1;
}

const ft_plant_family ft_plant_twolink = {"twolink", FT_PLANT_TWOLINK, twolink_accel, twolink_bias,
                                          twolink_work_size, twolink_param_size, NULL, ft_mcg_gravity_coriolis};
