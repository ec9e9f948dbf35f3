/* The fixedtime engine: plant families, control laws and the closed loop in C99.
 *
 * This header is the contract between the engine's files. Every plant family and
 * every control law is one C file that fills one table entry (ft_plant_family,
 * ft_law_family); ft_registry.c lists the entries, and the closed loop
 * (ft_loop.c), the real-time tick, the continuous-time integrator (ft_dopri.c),
 * the Python extension and the exported controller reach a family only through
 * its entry. Adding a law or a plant family is one more C file and one line in
 * ft_registry.c.
 *
 * Rules every file keeps:
 *   - <math.h>, <stddef.h>, <stdint.h> only;
 *   - no allocation, no global or static mutable state: every function works on
 *     the buffers its caller passes, so runs are thread-safe;
 *   - no abort(), no exit(): a failure is a return code;
 *   - the same order of floating-point operations as written, compiled without
 *     fused multiply-add (-ffp-contract=off), so that every build gives the
 *     same numbers.
 *
 * Data layout: vectors are double[n]; matrices are n x n, row-major
 * (M[i * n + j]). A family's parameters (p), a law's gains (g) and option codes
 * (o) are flat rows whose layout the family's C file documents (the Python class
 * of the family builds the same row). Laws read them through named fields
 * (each law's C file unpacks its row into a struct or names its offsets).
 */
#ifndef FIXEDTIME_FT_ENGINE_H
#define FIXEDTIME_FT_ENGINE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef int64_t ft_int;

/* ---- plant families -------------------------------------------------------------- */
/* codes: the Python plant classes' kernel codes */
#define FT_PLANT_TWOLINK 0     /* the paper's two-link arm (25): p = [m1, m2, l1, l2, J1, J2, g] */
#define FT_PLANT_NLINK 1       /* planar n-link arm: p = [n, g, m (n), l (n), J (n)] */
#define FT_PLANT_TREE 2        /* kinematic tree (CRBA + RNEA): layout in ft_tree.c */
#define FT_PLANT_TREE_SHARED 3 /* tree whose controller model is itself scaled by k = p[last] */

/* The true plant's acceleration acc = M(q)^-1 (tau + d - C(q, dq) dq - G(q)).
 * Returns 1, or 0 when M(q) is not positive definite (acc is then undefined). */
typedef int (*ft_accel_fn)(const double *p, int n, const double *q, const double *dq, const double *tau,
                           const double *d, double *acc, double *ws);
/* A nominal model's M0(q) (n x n) and b0 = C0(q, dq) dq + G0(q) (n). */
typedef void (*ft_bias_fn)(const double *p, int n, const double *q, const double *dq, double *M0, double *b0,
                           double *ws);

typedef struct ft_plant_family {
    const char *name;
    int code;
    ft_accel_fn accel;
    ft_bias_fn bias;
    /* doubles of scratch ws for accel and bias at n joints. The loop passes ONE
     * scratch buffer, of the larger of the plant's and the model's sizes, to both
     * the model's bias and the plant's accel of a stage (in that order): a family
     * may keep data in it from one to the other (the tree's memo). */
    size_t (*work_size)(int n);
    /* length of the parameter row at n joints, of the true plant (as_model 0) or
     * of the controller's model (as_model 1: the shared tree's model row has no k);
     * -1 when the family has no model with n joints (the two-link arm has 2) */
    long (*param_size)(int n, int as_model);
    /* 1 when the row p (of param_size(n) values) describes n joints (families whose
     * row starts with its joint count check it); NULL: nothing more to check */
    int (*check_params)(const double *p, int n);
} ft_plant_family;

/* ---- control laws ----------------------------------------------------------------- */
/* codes: the Python controller classes' kernel codes */
#define FT_LAW_CTC 0
#define FT_LAW_FTNSM 1
#define FT_LAW_ANFTSMC 2

/* What a law reads at one evaluation. */
typedef struct ft_law_in {
    int n;
    double h;                         /* control period of a sampled controller; 0: continuous */
    const double *q, *dq;             /* measured joint state (n each) */
    const double *q_d, *dq_d, *ddq_d; /* reference at this time (n each) */
    const double *M0;                 /* nominal M0(q), n x n */
    const double *b0;                 /* nominal C0(q, dq) dq + G0(q) */
    const double *xc;                 /* controller state (n_state) */
} ft_law_in;

/* tau (n) and the state derivative dxc (n_state) from the law's gains row g and
 * option codes o; W is 8 x n scratch (row-major, rows of n). Returns ||sigma||,
 * or -1 for a law without a sliding variable. */
typedef double (*ft_law_fn)(const double *g, const ft_int *o, const ft_law_in *in, double *tau, double *dxc,
                            double *W);

typedef struct ft_law_family {
    const char *name;
    int code;
    ft_law_fn eval;
    int (*n_state)(int n);
    long (*gains_size)(int n); /* length of the gains row at n joints */
    int n_options;             /* length of the option-code row */
    /* n_options counts: option k takes the codes 0 .. option_values[k] - 1 (NULL: not
     * checked); the law may read any other code as one of its values, so a caller that
     * takes codes from outside checks them against this */
    const int *option_values;
} ft_law_family;

#define FT_LAW_SCRATCH_ROWS 8

/* ---- the registry (ft_registry.c) ------------------------------------------------ */
const ft_plant_family *ft_plant_family_of(int code); /* NULL for an unknown code */
const ft_law_family *ft_law_family_of(int code);     /* NULL for an unknown code */

/* ---- shared numerics --------------------------------------------------------------- */
/* Solve A x = b for symmetric positive definite A (n x n, row-major); L is n x n
 * scratch (the Cholesky factor). Returns 0 when A is not positive definite or
 * not finite. n == 2 uses the closed form. (ft_linalg.c) */
int ft_spd_solve(int n, const double *A, const double *b, double *x, double *L);

/* Standard normal draw for (seed, sample k, joint j, stream): a pure function of
 * its arguments (counter-based), Box-Muller on a 32-bit integer hash. (ft_rng.c) */
double ft_gaussian(int64_t seed, int64_t k, int64_t j, int64_t stream);

#ifdef __cplusplus
}
#endif

#endif /* FIXEDTIME_FT_ENGINE_H */
