/* The engine's control laws: their family entries, their eval functions, the
 * layouts of their gains rows, and the pieces of the FTNSM that Python calls on
 * their own for analysis (the sliding variable, the implicit step).
 *
 * One C file per law (ft_ctc.c, ft_ftnsm.c, ft_anftsmc.c) defines its
 * ft_law_family entry and its eval function (an ft_law_fn, see ft_engine.h).
 * The gains rows are those the Python controller classes build
 * (kernel_spec(), gains_row(), kernel_gains()); each law's C file documents its
 * row and option codes o[] and reads them through named fields. */
#ifndef FIXEDTIME_FT_LAWS_H
#define FIXEDTIME_FT_LAWS_H

#include "ft_engine.h"

#ifdef __cplusplus
extern "C" {
#endif

extern const ft_law_family ft_law_ctc;     /* FT_LAW_CTC, no state */
extern const ft_law_family ft_law_ftnsm;   /* FT_LAW_FTNSM, state (h1_hat, h2_hat) */
extern const ft_law_family ft_law_anftsmc; /* FT_LAW_ANFTSMC, state (b0_hat, b1_hat, b2_hat) (n each) */

/* the eval functions of the three entries (ft_law_fn) */
double ft_ctc_law(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc, double *W);
double ft_ftnsm_law(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc, double *W);
double ft_anftsmc_law(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc,
                      double *W);

/* ---- the FTNSM gains row (fixedtime.controllers.ftnsm.kernel_gains) -----------------
 * [a1 (n), a2 (n), Delta (n), the 22 scalars below at 3n + FT_FTNSM_<name>,
 *  j1 derived (n), j2 derived (n), j1 printed (n), j2 printed (n)]
 * The scalars are in FTNSMGains.SCALARS order; the odd exponents are held as doubles.
 * j1, j2 of (13), for r = Theta3/Theta4 and D = Delta_i:
 *   derived: j1 = (2 - r) D^(r-1),              j2 = (r - 1) D^(r-2)
 *   printed: j1 = (2 Theta4 - Theta3/Theta4) D^(r-1), j2 = (Theta3 - Theta4/Theta4) D^(r-2)
 * The law reads only the pair that o[0] (j_coeff) selects. */
enum {
    FT_FTNSM_LAMBDA_A = 0,
    FT_FTNSM_LAMBDA_B,
    FT_FTNSM_LAMBDA_C,
    FT_FTNSM_THETA1,
    FT_FTNSM_THETA2,
    FT_FTNSM_THETA3,
    FT_FTNSM_THETA4,
    FT_FTNSM_PHI1,
    FT_FTNSM_PHI2,
    FT_FTNSM_VARPHI,
    FT_FTNSM_PSI,
    FT_FTNSM_NU,
    FT_FTNSM_MU,
    FT_FTNSM_ALPHA3,
    FT_FTNSM_ALPHA4,
    FT_FTNSM_ALPHA5,
    FT_FTNSM_GAMMA,
    FT_FTNSM_ELL1,
    FT_FTNSM_ELL2,
    FT_FTNSM_D1,
    FT_FTNSM_D2,
    FT_FTNSM_SBAR_TOL,
    FT_FTNSM_NSCALAR /* 22 */
};
/* length of the row at n joints */
#define FT_FTNSM_ROW(n) (7 * (n) + FT_FTNSM_NSCALAR)
/* offset of the (j1, j2) pair of reading jcode (0 derived, 1 printed) */
#define FT_FTNSM_J(n, jcode) (3 * (n) + FT_FTNSM_NSCALAR + 2 * (n) * (jcode))
/* option codes o[0..7], in AdaptiveFTNSM.OPTIONS order */
#define FT_FTNSM_NOPT 8

/* ---- the ANFTSMC gains row (ANFTSMCGains.as_array) -------------------------------
 * [alpha1 (n), alpha2 (n), k (n), xi (n), lambda0 (n), lambda1 (n), lambda2 (n),
 *  alpha, beta, epsilon]; o[0] = sign_convention */
#define FT_ANFTSMC_ROW(n) (7 * (n) + 3)

/* ---- the CTC gains row: [Kp (n), Kd (n)]; o[0] = form -------------------------- */
#define FT_CTC_ROW(n) (2 * (n))

/* ---- the FTNSM's pieces ------------------------------------------------------------
 * The sliding variable (12)-(14) and its parts: from z1 = W row 0 and z2 = W row 1,
 * sigma into row 2, S = a1 sig^Theta(z1) + a2 sigma_d(z1) into row 3 and S_dot into
 * row 4 (rows of n in the 8 x n scratch W); chi(z1) and chi_dot into *chi, *chi_dot. */
void ft_ftnsm_surface(int n, const double *g, const ft_int *o, double *W, double *chi, double *chi_dot);

/* sigma_{k+1} of the implicit reaching-law step of period h > 0 from sigma_k = W row 2
 * (||sigma_k|| = nsig, phi_norm the norm-switched phi exponent at sigma_k, K the
 * adaptive gain h1_hat + h2_hat G) into W row 6; returns ||sigma_{k+1}||. */
double ft_ftnsm_implicit_update(int n, const double *g, const ft_int *o, double h, double nsig, double phi_norm,
                                double K, double *W);

#ifdef __cplusplus
}
#endif

#endif /* FIXEDTIME_FT_LAWS_H */
