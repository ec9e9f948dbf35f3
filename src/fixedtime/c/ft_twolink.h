/* The paper's planar two-link arm, eq. (25), as a ready nominal model.
 * Angles from the horizontal; point masses at the link ends; rotor inertias J
 * on the diagonal of M; C is the Christoffel matrix
 *   C = [[h dq2, h (dq1 + dq2)], [-h dq1, 0]],  h = -m2 l1 l2 sin q2.
 *
 * Two forms of one definition: ft_twolink_mcg_row on the engine's flat
 * parameter row p = [m1, m2, l1, l2, J1, J2, g] (plant family FT_PLANT_TWOLINK,
 * the entry ft_plant_twolink), and ft_twolink_mcg on the struct of the exported
 * controllers, which calls it. */
#ifndef FIXEDTIME_FT_TWOLINK_H
#define FIXEDTIME_FT_TWOLINK_H

#include "ft.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double m1, m2;  /* link masses [kg] */
    double l1, l2;  /* link lengths [m] */
    double J1, J2;  /* rotor inertias [kg m^2] */
    double g;       /* gravity [m/s^2] */
} ft_twolink_params;

/* Section 4: the simulated ("true") arm and the controllers' nominal model */
#define FT_TWOLINK_PAPER_TRUE {0.6, 1.8, 1.0, 0.8, 6.0, 6.0, 9.81}
#define FT_TWOLINK_PAPER_NOMINAL {0.5, 1.5, 1.0, 0.8, 5.0, 5.0, 9.81}

/* positions in the flat parameter row */
enum { FT_TWOLINK_M1, FT_TWOLINK_M2, FT_TWOLINK_L1, FT_TWOLINK_L2, FT_TWOLINK_J1, FT_TWOLINK_J2, FT_TWOLINK_G,
       FT_TWOLINK_PARAMS };

/* M(q), C(q, dq) (2 x 2, row-major) and G(q) from the parameter row p */
void ft_twolink_mcg_row(const double *p, const double *q, const double *dq, double *M, double *C, double *G);

/* M(q), C(q, dq), G(q) */
void ft_twolink_mcg(const ft_twolink_params *p, const double q[2], const double dq[2], double M[2][2],
                    double C[2][2], double G[2]);

#if FT_NDOF == 2
/* Fill in->M0, in->C0dq, in->G0 (and in->C0 with C0_given = 1) from in->q, in->dq. */
void ft_twolink_input(const ft_twolink_params *p, ft_input *in);
#endif

#ifdef __cplusplus
}
#endif

#endif /* FIXEDTIME_FT_TWOLINK_H */
