/* The planar n-link arm with point masses (plant family FT_PLANT_NLINK).
 *
 * Parameter row p = [n, g, m_1..m_n, l_1..l_n, J_1..J_n]: point mass m_k at the
 * end of link k (length l_k), rotor inertia J_k on the diagonal of M, gravity g
 * along -y; angles relative, the first from the horizontal. */
#ifndef FIXEDTIME_FT_NLINK_H
#define FIXEDTIME_FT_NLINK_H

#ifdef __cplusplus
extern "C" {
#endif

/* positions in the parameter row */
#define FT_NLINK_N 0                         /* the number of links, as a double */
#define FT_NLINK_GRAVITY 1
#define FT_NLINK_MASS(n, k) (2 + (k))         /* m_k, k = 0..n-1 */
#define FT_NLINK_LENGTH(n, k) (2 + (n) + (k)) /* l_k */
#define FT_NLINK_ROTOR(n, k) (2 + 2 * (n) + (k)) /* J_k */
#define FT_NLINK_PARAMS(n) (2 + 3 * (n))

/* M(q) and the Christoffel matrix C(q, dq) (n x n, row-major) and G(q) (n),
 * n = p[0]. */
void ft_nlink_mcg(const double *p, const double *q, const double *dq, double *M, double *C, double *G);

#ifdef __cplusplus
}
#endif

#endif /* FIXEDTIME_FT_NLINK_H */
