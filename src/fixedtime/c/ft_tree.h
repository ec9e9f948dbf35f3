/* Rigid-body dynamics of a fixed-base kinematic tree (plant families
 * FT_PLANT_TREE and FT_PLANT_TREE_SHARED).
 *
 * Any tree of one-coordinate joints (revolute, prismatic): joint i hangs from
 * joint parent[i] (-1 for the fixed base, always parent[i] < i), its frame is
 * placement[i] * X_J(q_i) in its parent's frame, and the body it carries has a
 * mass, a centre of mass and a rotational inertia (fixed child links merged
 * in). Everything is in joint-local frames, spatial vectors linear part first.
 *
 * Parameter row (the layout fixedtime.plants.tree.tree_params builds):
 *
 *     [n, gx, gy, gz,  then per joint FT_TREE_STRIDE = 28 values:
 *      parent, type (0 revolute, 1 prismatic), R (3 x 3 placement rotation,
 *      row-major), t (placement translation, 3), axis (unit, joint frame, 3),
 *      mass, h = mass * centre of mass (joint frame, 3),
 *      I_o = rotational inertia about the joint-frame origin
 *            (xx, xy, xz, yy, yz, zz),
 *      armature]
 *
 * Family FT_PLANT_TREE_SHARED appends one value k: the plant whose controller
 * model is the same tree with every inertial parameter scaled by k.
 *
 * Scratch ws: ft_tree_work_size(n) doubles for the functions below (43 per
 * joint, then the memo of the last model evaluation: flag, q, dq, M0, b0); the
 * families' entries take ft_tree_work_size(n) + 2 n^2 + n (M, rhs and the
 * Cholesky factor after it). */
#ifndef FIXEDTIME_FT_TREE_H
#define FIXEDTIME_FT_TREE_H

#include <stddef.h>

#include "ft_engine.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FT_TREE_HEADER 4  /* n, gravity (3) */
#define FT_TREE_STRIDE 28 /* values per joint */
/* positions in a joint's 28 values */
#define FT_TREE_PARENT 0
#define FT_TREE_TYPE 1 /* 0 revolute, 1 prismatic */
#define FT_TREE_ROT 2  /* R, 9 values row-major */
#define FT_TREE_POS 11 /* t, 3 */
#define FT_TREE_AXIS 14
#define FT_TREE_MASS 17
#define FT_TREE_H 18  /* mass * centre of mass, 3 */
#define FT_TREE_IO 21 /* xx, xy, xz, yy, yz, zz */
#define FT_TREE_ARMATURE 27

/* doubles of the parameter row of n joints (FT_PLANT_TREE) */
size_t ft_tree_param_size(int n);
/* 1 when p (of ft_tree_param_size(n) values) is a tree row of n joints: p[0] = n,
 * every parent an integer in [-1, i), every type 0 or 1 (what keeps the
 * recursions inside their buffers); 0 otherwise */
int ft_tree_check_params(const double *p, int n);
/* doubles of scratch of the functions below (the memo included) */
size_t ft_tree_work_size(int n);

/* M(q) by the composite-rigid-body algorithm, armature on the diagonal */
void ft_tree_mass(const double *p, const double *q, double *M, double *ws);
/* b = C(q, dq) dq + G(q) by recursive Newton-Euler at zero acceleration */
void ft_tree_bias(const double *p, const double *q, const double *dq, double *b, double *ws);
/* both, from one kinematics pass */
void ft_tree_mb(const double *p, const double *q, const double *dq, double *M, double *b, double *ws);
/* ddq = M^-1 (tau - b) into out; 0 when M is not positive definite. M, b, L
 * (n x n, n, n x n) are scratch. */
int ft_tree_forward(const double *p, const double *q, const double *dq, const double *tau, double *out, double *M,
                    double *b, double *L, double *ws);
/* ft_tree_forward at every row of Q, DQ, TAU (rows x n, row-major), the last
 * result left in out; returns the sum of the first joint's accelerations (a
 * benchmark of the forward dynamics free of call overhead). */
double ft_tree_forward_many(const double *p, ft_int rows, const double *Q, const double *DQ, const double *TAU,
                            double *out, double *M, double *b, double *L, double *ws);

/* The memo: keep a model evaluation (q, dq, M0, b0) in ws; take M = M0 / k,
 * b = b0 / k from it when it holds an evaluation at exactly (q, dq) (returns 1;
 * else 0 and M, b untouched). */
void ft_tree_memo_store(int n, const double *q, const double *dq, const double *M0, const double *b0, double *ws);
int ft_tree_memo_take(int n, const double *q, const double *dq, double k, double *M, double *b, const double *ws);

/* The Coriolis matrix C(q, dq) (n x n, row-major): the matrix of the
 * Christoffel symbols of M (C dq the Coriolis and centrifugal torques,
 * dM/dt - 2 C skew-symmetric). scratch: ft_tree_coriolis_work_size(n) doubles =
 * 60 n + 30 (per joint: world rotation 9, world position 3, world joint axis S
 * 6, body velocity 6, spatial inertia 36; then 5 spatial vectors). */
size_t ft_tree_coriolis_work_size(int n);
void ft_tree_coriolis(const double *p, const double *q, const double *dq, double *C, double *scratch);

#ifdef __cplusplus
}
#endif

#endif /* FIXEDTIME_FT_TREE_H */
