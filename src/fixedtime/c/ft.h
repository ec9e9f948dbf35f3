/* fixedtime control laws in C99: the adaptive fixed-time nonsingular sliding-mode
 * controller (FTNSM) and its two baselines (ANFTSMC, computed torque).
 *
 * Dependencies: <math.h> and <string.h> (memcmp, memcpy of the step's gains key). No allocation, no global or static state: every
 * function works on the structs the caller passes, so any number of controllers
 * can run side by side and from any thread.
 *
 * The number of joints is fixed at compile time (FT_NDOF, default 2; build a
 * 7-joint arm with -DFT_NDOF=7). Every struct then has fixed-size arrays, can be
 * copied with '=' and filled by a const initialiser (the exported ft_export.h
 * is one), and the compiler unrolls the per-joint loops.
 *
 * One call per control period:
 *   1. fill an ft_input: measured q, dq; the reference q_d, dq_d, ddq_d at this
 *      tick; the nominal model's M0(q), C0(q, dq) dq and G0(q) from your own
 *      dynamics (ft_twolink_input does it for the paper's arm);
 *   2. ft_<controller>_step(&gains, &options, &loop, &input, &state, &output);
 *   3. send output.tau (saturated to loop.torque_limit) to the drives.
 * The step computes the command and the adaptive-state derivative from the
 * current state, saturates, then advances the state by forward Euler over
 * loop.period: the same sequence as fixedtime.RealTimeController and the
 * simulator's hold="zoh" mode. (The FTNSM with discretization = IMPLICIT chooses
 * the derivative so that this Euler step lands on the implicit-Euler estimate.)
 *
 * The option enums carry the option names of the Python package and their
 * values are the positions of the values in its option lists (the defaults are 0).
 */
#ifndef FIXEDTIME_FT_H
#define FIXEDTIME_FT_H

#ifndef FT_NDOF
#define FT_NDOF 2
#endif

#include "ft_laws.h" /* the laws' parameter blocks, whose sizes the state structs below hold */

#if FT_NDOF < 1
#error "FT_NDOF must be at least 1"
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---- return codes of the step functions -------------------------------------- */
#define FT_OK 0
#define FT_NONFINITE 3 /* command or state derivative not finite: state left unchanged */
#define FT_BAD_OPTION 4 /* an option value or combination the law refuses (the FTNSM: discretization
                         * not EXPLICIT/IMPLICIT, or IMPLICIT with uv = PRINTED): nothing computed,
                         * state and output left unchanged */

/* ---- options of the FTNSM ------------------------------------------------------ */
typedef enum { FT_J_COEFF_DERIVED = 0, FT_J_COEFF_PRINTED = 1 } ft_j_coeff;
typedef enum { FT_SBAR_SWITCH_IGNORE = 0, FT_SBAR_SWITCH_EXACT = 1, FT_SBAR_SWITCH_TOL = 2 } ft_sbar_switch;
typedef enum { FT_THETA_SWITCH_NORM = 0, FT_THETA_SWITCH_ELEMENT = 1 } ft_theta_switch;
typedef enum { FT_PHI_SWITCH_NORM = 0, FT_PHI_SWITCH_ELEMENT = 1 } ft_phi_switch;
typedef enum { FT_UV_LINEAR = 0, FT_UV_PRINTED = 1, FT_UV_CORLESS = 2 } ft_uv;
typedef enum { FT_SECOND_EXPONENT_VARPHI = 0, FT_SECOND_EXPONENT_PHI = 1 } ft_second_exponent;
typedef enum { FT_SURFACE_FTNSM = 0, FT_SURFACE_HUANG_JIA = 1, FT_SURFACE_NI = 2 } ft_surface;
/* how the sampled law evaluates the reaching term over the period h = loop.period:
 * EXPLICIT at the sample sigma_k (forward Euler); IMPLICIT solves
 * sigma_{k+1} = sigma_k - h R(sigma_{k+1}), uses (sigma_k - sigma_{k+1}) / h in the
 * command and advances h1_hat, h2_hat by implicit Euler (needs uv LINEAR or CORLESS) */
typedef enum { FT_DISCRETIZATION_EXPLICIT = 0, FT_DISCRETIZATION_IMPLICIT = 1 } ft_discretization;
/* ---- option of the computed-torque controller ---------------------------------- */
typedef enum { FT_FORM_STANDARD = 0, FT_FORM_TORQUE_PD = 1 } ft_form;
/* ---- option of the ANFTSMC ------------------------------------------------------ */
typedef enum {
    FT_SIGN_CONVENTION_STANDARD = 0,
    FT_SIGN_CONVENTION_PRINTED = 1,
    FT_SIGN_CONVENTION_OUTSIDE = 2
} ft_sign_convention;
/* ---- loop setting ---------------------------------------------------------------- */
typedef enum { FT_ANTI_WINDUP_NONE = 0, FT_ANTI_WINDUP_FREEZE = 1 } ft_anti_windup;

/* ---- what every controller gets and returns per tick ----------------------------- */
typedef struct {
    double q[FT_NDOF];            /* measured joint positions [rad] */
    double dq[FT_NDOF];           /* measured joint velocities [rad/s] */
    double q_d[FT_NDOF];          /* reference position at this tick */
    double dq_d[FT_NDOF];         /* reference velocity */
    double ddq_d[FT_NDOF];        /* reference acceleration */
    double M0[FT_NDOF][FT_NDOF];  /* nominal mass matrix M0(q) */
    double C0dq[FT_NDOF];         /* nominal Coriolis/centrifugal torque C0(q, dq) dq */
    double G0[FT_NDOF];           /* nominal gravity torque G0(q) */
    /* optional (appended; zero-initialised inputs leave it off): the matrix C0(q, dq)
     * itself, with C0_given = 1. The step then forms C0 dq + G0 from it in the
     * simulator's order of operations, so that its torques equal fixedtime's
     * simulate(hold="zoh") and RealTimeController bit for bit; ft_twolink_input
     * fills it. With C0_given = 0 the step uses G0 + C0dq. */
    double C0[FT_NDOF][FT_NDOF];
    int C0_given;
} ft_input;

typedef struct {
    double period;                 /* control period [s]: forward-Euler step of the state */
    double torque_limit[FT_NDOF];  /* |tau_i| <= torque_limit[i] [N m]; HUGE_VAL for none */
    ft_anti_windup anti_windup;    /* FREEZE: no adaptation while any joint saturates */
} ft_loop;

typedef struct {
    double tau[FT_NDOF];      /* applied (saturated) torque [N m] */
    double command[FT_NDOF];  /* the controller's own, unsaturated command */
    double sigma_norm;        /* ||sigma|| of this tick (-1: the controller has none) */
    int saturated;            /* 1 if any joint was clipped */
} ft_output;

/* ---- FTNSM (paper eqs. (12)-(24)) ------------------------------------------------ */
typedef struct {
    double Lambda_a, Lambda_b, Lambda_c;  /* chi(z1) = 1 + 2 La atan(Lb |z1|^Lc) / pi */
    int Theta1, Theta2;                   /* odd, Theta1 > Theta2 */
    int Theta3, Theta4;                   /* odd, Theta4 > Theta3 */
    double a1[FT_NDOF], a2[FT_NDOF];      /* alpha_1i, alpha_2i */
    double Delta[FT_NDOF];                /* width of the quadratic branch [rad] */
    int phi1, phi2;                       /* odd, phi1 > phi2 */
    double varphi;                        /* 0 < varphi < 1 */
    double Psi, nu, mu;                   /* Omega(s) = 1 + Psi - Psi exp(-nu |s|^mu) */
    double alpha3, alpha4, alpha5;        /* reaching gains */
    double Gamma;                         /* boundary layer of u_v */
    double ell1, ell2, d1, d2;            /* adaptation rates and leakage */
    double sbar_tol;                      /* tolerance of sbar_switch = TOL */
} ft_ftnsm_gains;

typedef struct {
    ft_j_coeff j_coeff;
    ft_sbar_switch sbar_switch;
    ft_theta_switch theta_switch;
    ft_phi_switch phi_switch;
    ft_uv uv;
    ft_second_exponent second_exponent;
    ft_surface surface;
    double h0[2];  /* initial (h1_hat, h2_hat) */
    ft_discretization discretization; /* appended last: initialisers without it get EXPLICIT */
} ft_ftnsm_options;

typedef struct {
    double h[2];          /* adaptive gains h1_hat, h2_hat */
    unsigned long ticks;  /* completed steps */
    /* the law's parameters (ft_laws.h), prepared from the gains and options of the
     * last step: a step whose gains or options differ in any byte prepares them
     * again (the first step after init always does), any other step reads them */
    ft_ftnsm_gains key_gains;
    ft_ftnsm_options key_options;
    int prepared;
    double params[FT_FTNSM_PARAMS(FT_NDOF)];
} ft_ftnsm_state;

void ft_ftnsm_init(ft_ftnsm_state *state, const ft_ftnsm_options *options);
int ft_ftnsm_step(const ft_ftnsm_gains *gains, const ft_ftnsm_options *options, const ft_loop *loop,
                  const ft_input *in, ft_ftnsm_state *state, ft_output *out);

/* ---- ANFTSMC (paper eqs. (28)-(30)) ---------------------------------------------- */
typedef struct {
    double alpha, beta;                         /* exponents, 1 < beta < 2, alpha > beta */
    double alpha1[FT_NDOF], alpha2[FT_NDOF];    /* surface gains */
    double k[FT_NDOF];                          /* linear reaching gain */
    double xi[FT_NDOF];                         /* constant robust term */
    double lambda0[FT_NDOF], lambda1[FT_NDOF], lambda2[FT_NDOF];  /* adaptation rates */
    double epsilon;                             /* tanh boundary layer */
} ft_anftsmc_gains;

typedef struct {
    ft_sign_convention sign_convention;
} ft_anftsmc_options;

typedef struct {
    double b0_hat[FT_NDOF], b1_hat[FT_NDOF], b2_hat[FT_NDOF];
    unsigned long ticks;
    /* the prepared parameters, as in ft_ftnsm_state */
    ft_anftsmc_gains key_gains;
    ft_anftsmc_options key_options;
    int prepared;
    double params[FT_ANFTSMC_PARAMS(FT_NDOF)];
} ft_anftsmc_state;

void ft_anftsmc_init(ft_anftsmc_state *state, const ft_anftsmc_options *options);
int ft_anftsmc_step(const ft_anftsmc_gains *gains, const ft_anftsmc_options *options, const ft_loop *loop,
                    const ft_input *in, ft_anftsmc_state *state, ft_output *out);

/* ---- computed torque ---------------------------------------------------------------- */
typedef struct {
    double Kp[FT_NDOF], Kd[FT_NDOF];
} ft_ctc_gains;

typedef struct {
    ft_form form;
} ft_ctc_options;

typedef struct {
    unsigned long ticks;  /* the law has no adaptive state */
    /* the prepared parameters, as in ft_ftnsm_state */
    ft_ctc_gains key_gains;
    ft_ctc_options key_options;
    int prepared;
    double params[FT_CTC_PARAMS(FT_NDOF)];
} ft_ctc_state;

void ft_ctc_init(ft_ctc_state *state, const ft_ctc_options *options);
int ft_ctc_step(const ft_ctc_gains *gains, const ft_ctc_options *options, const ft_loop *loop,
                const ft_input *in, ft_ctc_state *state, ft_output *out);

#ifdef __cplusplus
}
#endif

#endif /* FIXEDTIME_FT_H */
